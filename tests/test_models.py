"""Scalers, the one-step and the trajectory-based model of R1: shapes, overfitting, seeding, divergence."""
import dataclasses

import numpy as np
import pytest
import torch

from reprolib.envs.cartpole import dynamics, linearize, rollout, sample_initial_states
from reprolib.models.normalize import MinMaxScaler, Standardizer, make_scaler, scaler_from_dict
from reprolib.models.one_step import (OneStepConfig, check_dataset, rollout_closed_loop, rollout_open_loop,
                                      train_one_step)
from reprolib.common.torch_training import TrainingDiverged
from reprolib.models.trajectory import (TrajectoryConfig, predict, predict_ensemble, train_ensemble,
                                        train_trajectory)
from reprolib.models.trajectory import training_samples
from reprolib.policies.lqr import lqr_gain

K_OPT = lqr_gain(*linearize())[0]


def lqr_dataset(n: int, T: int, seed: int) -> dict:
    """Cartpole under LQR gains K* scaled element-wise by U(0.5, 1.5); s_0 ~ U(-0.05, 0.05)^4."""
    rng = np.random.default_rng(seed)
    theta = K_OPT * rng.uniform(0.5, 1.5, size=(n, 4))
    s0 = sample_initial_states(rng, n, 0.05)
    states, actions = rollout(s0, lambda s: -np.einsum("ni,ni->n", s, theta), T)
    return {"theta": theta, "initial_states": s0.copy(), "states": states, "actions": actions}


TINY = lqr_dataset(3, 12, seed=0)
FAST_OS = OneStepConfig(hidden=(32, 32), epochs=3, batch_size=16)
FAST_TR = TrajectoryConfig(hidden=(32, 32), epochs=3, batch_size=16)


class Oracle:
    """Exact ``s_{t+1} - s_t`` of the simulator (float64), a stand-in for a perfect one-step model."""

    def predict_delta(self, states, actions):
        s = states.numpy()
        return torch.from_numpy(dynamics(s, actions.numpy()) - s)


def weights(model):
    return [p.detach().clone() for p in model.net.parameters()]


# --- scalers -------------------------------------------------------------------------------------

@pytest.mark.parametrize("scaler", [Standardizer(), MinMaxScaler((-1.0, 1.0)), MinMaxScaler((0.0, 1.0))])
def test_scalers_fit_invert_and_round_trip(scaler):
    rng = np.random.default_rng(0)
    x = rng.normal(size=(6, 7, 3)) * [1.0, 100.0, 0.01] + [0.0, 5.0, -3.0]
    scaler.fit(x)
    z = scaler.transform(x)
    if isinstance(scaler, Standardizer):
        np.testing.assert_allclose(z.reshape(-1, 3).mean(0), 0, atol=1e-12)
        np.testing.assert_allclose(z.reshape(-1, 3).std(0), 1)
    else:
        np.testing.assert_allclose(z.reshape(-1, 3).min(0), scaler.feature_range[0], atol=1e-12)
        np.testing.assert_allclose(z.reshape(-1, 3).max(0), scaler.feature_range[1], atol=1e-12)
    np.testing.assert_allclose(scaler.inverse(z), x)
    zt = scaler.transform(torch.as_tensor(x, dtype=torch.float32))
    assert zt.dtype == torch.float32 and torch.allclose(zt, torch.as_tensor(z, dtype=torch.float32), atol=1e-4)
    again = scaler_from_dict(dict(scaler.to_dict()))
    np.testing.assert_array_equal(again.transform(x), z)


def test_scalers_guard_zero_range_and_reject_bad_input():
    x = np.array([[1.0, 3.0], [2.0, 3.0]])
    for scaler in (Standardizer().fit(x), MinMaxScaler((-1.0, 1.0)).fit(x)):
        z = scaler.transform(x)
        assert np.isfinite(z).all() and np.all(z[:, 1] == z[0, 1])
        np.testing.assert_allclose(scaler.inverse(z), x)
    with pytest.raises(ValueError, match="non-finite"):
        Standardizer().fit([[1.0], [np.nan]])
    with pytest.raises(ValueError, match="hi > lo"):
        MinMaxScaler((1.0, 1.0))
    with pytest.raises(ValueError, match="allowed: standard, minmax"):
        make_scaler("robust")
    with pytest.raises(RuntimeError, match="not fitted"):
        Standardizer().transform(x)


def test_check_dataset_names_the_problem():
    with pytest.raises(ValueError, match="actions must be"):
        check_dataset({**TINY, "actions": TINY["actions"][:, :-1]}, ("states", "actions"))
    bad = {**TINY, "states": TINY["states"].copy()}
    bad["states"][0, 3, 1] = np.inf
    with pytest.raises(ValueError, match="non-finite"):
        check_dataset(bad, ("states", "actions"))
    with pytest.raises(ValueError, match="initial_states differs"):
        check_dataset({**TINY, "initial_states": TINY["initial_states"] + 1}, ("states", "initial_states"))
    with pytest.raises(KeyError, match="theta"):
        check_dataset({"states": TINY["states"]}, ("states", "theta"))


# --- one-step model --------------------------------------------------------------------------------

def test_one_step_rollouts_shapes():
    model = train_one_step(TINY, FAST_OS, seed=0)
    s0, T = TINY["initial_states"], TINY["actions"].shape[1]
    open_ = rollout_open_loop(model, s0, TINY["actions"])
    assert open_.shape == (3, T + 1, 4) and np.array_equal(open_[:, 0], s0)
    closed, forces = rollout_closed_loop(model, s0, lambda s: -s @ K_OPT, 7)
    assert closed.shape == (3, 8, 4) and forces.shape == (3, 7)
    np.testing.assert_allclose(forces[:, 0], -s0 @ K_OPT)
    assert len(model.train_losses) == FAST_OS.epochs


def test_one_step_overfits_a_tiny_dataset():
    data = lqr_dataset(2, 10, seed=1)
    cfg = OneStepConfig(hidden=(64, 64), epochs=400, batch_size=20, lr=3e-3)
    model = train_one_step(data, cfg, seed=0)
    assert model.train_losses[-1] < 1e-3 * model.train_losses[0]
    assert model.train_losses[-1] < 2e-4


def test_one_step_same_seed_same_weights_and_global_rng_untouched():
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    threads = torch.get_num_threads()
    a = train_one_step(TINY, FAST_OS, seed=5)
    assert torch.equal(torch.rand(3), expected) and torch.get_num_threads() == threads
    b, c = train_one_step(TINY, FAST_OS, seed=5), train_one_step(TINY, FAST_OS, seed=6)
    assert all(torch.equal(p, q) for p, q in zip(weights(a), weights(b)))
    assert not all(torch.equal(p, q) for p, q in zip(weights(a), weights(c)))
    np.testing.assert_array_equal(rollout_open_loop(a, TINY["initial_states"], TINY["actions"]),
                                  rollout_open_loop(b, TINY["initial_states"], TINY["actions"]))


def test_one_step_absurd_learning_rate_raises_training_diverged():
    with pytest.raises(TrainingDiverged, match=r"epoch \d+, step \d+"):
        train_one_step(TINY, dataclasses.replace(FAST_OS, lr=1e30, epochs=50), seed=0)


def test_oracle_delta_reproduces_the_data():
    data = lqr_dataset(4, 60, seed=2)
    pred = rollout_open_loop(Oracle(), data["initial_states"], data["actions"])
    np.testing.assert_allclose(pred, data["states"], rtol=1e-12, atol=1e-14)
    theta = data["theta"]
    states, forces = rollout_closed_loop(Oracle(), data["initial_states"],
                                         lambda s: -np.einsum("ni,ni->n", s, theta), 60)
    np.testing.assert_allclose(states, data["states"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(forces, data["actions"], rtol=1e-12, atol=1e-14)


def test_diverging_rollouts_keep_inf_and_nan_without_crashing():
    model = train_one_step(TINY, FAST_OS, seed=0)
    with torch.no_grad():
        for p in model.net.parameters():
            p.mul_(50.0)  # a badly wrong model: the fed-back state explodes
    s0 = TINY["initial_states"]
    pred = rollout_open_loop(model, s0, np.zeros((3, 300)))
    assert pred.shape == (3, 301, 4) and not np.isfinite(pred[:, -1]).all()
    states, forces = rollout_closed_loop(model, s0, lambda s: -s @ K_OPT, 300)
    assert not np.isfinite(states[:, -1]).all() and not np.isfinite(forces[:, -1]).all()


# --- trajectory-based model --------------------------------------------------------------------------

def test_training_samples_default_and_all_pairs():
    states, theta = TINY["states"], TINY["theta"]
    n, T = states.shape[0], states.shape[1] - 1
    s_i, dt, th, s_j = training_samples(states, theta, FAST_TR, np.random.default_rng(0))
    assert s_i.shape == (n * T, 4) and np.array_equal(s_i, np.repeat(states[:, 0], T, axis=0))
    np.testing.assert_array_equal(dt, np.tile(np.arange(1, T + 1), n))
    np.testing.assert_array_equal(s_j, states[:, 1:].reshape(-1, 4))
    full = dataclasses.replace(FAST_TR, all_pairs=True, pair_fraction=1.0)
    s_i, dt, th, s_j = training_samples(states, theta, full, np.random.default_rng(0))
    assert s_i.shape == (n * T * (T + 1) // 2, 4) and dt.min() == 1 and dt.max() == T
    k = 17  # any sample: target is the state dt steps after the input state on the same trajectory
    traj, i = np.argwhere((states == s_i[k]).all(-1))[0]
    np.testing.assert_array_equal(s_j[k], states[traj, i + int(dt[k])])
    np.testing.assert_array_equal(th[k], theta[traj])
    big = lqr_dataset(20, 40, seed=3)
    thin = dataclasses.replace(FAST_TR, all_pairs=True, pair_fraction=0.05)
    a = training_samples(big["states"], big["theta"], thin, np.random.default_rng(9))
    b = training_samples(big["states"], big["theta"], thin, np.random.default_rng(9))
    assert all(np.array_equal(u, v) for u, v in zip(a, b))
    assert a[0].shape[0] == pytest.approx(0.05 * 20 * 40 * 41 / 2, rel=0.15)


def test_trajectory_predict_shapes_and_zero_theta():
    model = train_trajectory(TINY, FAST_TR, seed=0)
    s0, theta = TINY["initial_states"], TINY["theta"]
    pred = predict(model, s0, theta, 20)  # a horizon other than the training one
    assert pred.shape == (3, 21, 4) and np.array_equal(pred[:, 0], s0)
    no_policy = predict(model, s0, theta, 20, zero_theta=True)
    np.testing.assert_array_equal(no_policy, predict(model, s0, np.zeros_like(theta), 20))
    assert not np.allclose(no_policy, pred)
    with pytest.raises(ValueError, match="theta must be"):
        predict(model, s0, theta[:, :3], 20)


@pytest.mark.parametrize("all_pairs", [False, True], ids=["s0-only", "all-pairs"])
def test_trajectory_model_overfits_a_tiny_dataset(all_pairs):
    data = lqr_dataset(2, 10, seed=1)
    cfg = TrajectoryConfig(hidden=(64, 64), epochs=600, batch_size=20, lr=3e-3, all_pairs=all_pairs,
                           pair_fraction=0.5)
    model = train_trajectory(data, cfg, seed=0)
    assert model.train_losses[-1] < 1e-3 * model.train_losses[0]
    if not all_pairs:  # the training targets are the trajectories themselves
        pred = predict(model, data["initial_states"], data["theta"], 10)
        scale = data["states"][:, 1:].reshape(-1, 4).std(0)
        rms = np.sqrt(np.mean(((pred - data["states"]) / scale) ** 2))
        assert rms < 0.02


def test_trajectory_same_seed_same_weights_and_divergence():
    cfg = dataclasses.replace(FAST_TR, all_pairs=True, pair_fraction=0.3)
    a, b, c = (train_trajectory(TINY, cfg, seed=s) for s in (4, 4, 5))
    assert all(torch.equal(p, q) for p, q in zip(weights(a), weights(b)))
    assert not all(torch.equal(p, q) for p, q in zip(weights(a), weights(c)))
    np.testing.assert_array_equal(predict(a, TINY["initial_states"], TINY["theta"], 12),
                                  predict(b, TINY["initial_states"], TINY["theta"], 12))
    with pytest.raises(TrainingDiverged, match=r"epoch \d+, step \d+"):
        train_trajectory(TINY, dataclasses.replace(FAST_TR, lr=1e30, epochs=50), seed=0)


def test_trajectory_predict_keeps_non_finite_inputs():
    model = train_trajectory(TINY, FAST_TR, seed=0)
    s0 = TINY["initial_states"].copy()
    s0[1, 0] = np.inf
    pred = predict(model, s0, TINY["theta"], 5)
    assert np.isfinite(pred[[0, 2]]).all() and not np.isfinite(pred[1, 1:]).all()


def test_ensemble_mean_and_spread():
    members = train_ensemble(TINY, FAST_TR, seeds=(0, 1, 2))
    s0, theta = TINY["initial_states"], TINY["theta"]
    mean, std = predict_ensemble(members, s0, theta, 12)
    each = np.stack([predict(m, s0, theta, 12) for m in members])
    np.testing.assert_allclose(mean, each.mean(0))
    np.testing.assert_allclose(std, each.std(0))
    assert np.all(std[:, 0] == 0) and np.all(std[:, 1:] > 0)
    boot = train_ensemble(TINY, FAST_TR, seeds=(0, 1), bootstrap=True)
    assert not np.array_equal(predict(boot[0], s0, theta, 12), each[0])
    with pytest.raises(ValueError, match="distinct"):
        train_ensemble(TINY, FAST_TR, seeds=(1, 1))
