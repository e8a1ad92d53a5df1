"""R1's two dynamics models and metrics on reacher-shaped data: states (n, T+1, 21), actions (n, T, 5),
theta (n, 15) (PID) or (n, 116) (NN). The same classes as the cartpole study; S and A come from the data."""
import dataclasses

import numpy as np
import pytest
import torch

from reprolib.analysis.prediction_metrics import (
    fit_minmax,
    per_step_mse,
    per_trajectory_errors,
    percentile_band,
    zeros_baseline,
)
from reprolib.models.one_step import (
    OneStepConfig,
    check_dataset,
    rollout_closed_loop,
    rollout_open_loop,
    train_one_step,
)
from reprolib.models.trajectory import (
    TrajectoryConfig,
    predict,
    predict_ensemble,
    scaled_zero_theta,
    train_ensemble,
    train_trajectory,
    training_samples,
)

S, A, P = 21, 5, 15
_rng = np.random.default_rng(42)
DRIFT = np.eye(S) - 0.02 * np.diag(_rng.uniform(0.5, 1.5, S))   # a stable toy linear system
GAIN = 0.1 * _rng.normal(size=(A, S))


def step(s, a):
    """Exact toy dynamics ``s_{t+1} = s_t DRIFT + a GAIN`` for ``s (N, S)``, ``a (N, A)``."""
    return s @ DRIFT + a @ GAIN


def pid_like_policy(theta):
    """``(N, S) -> (N, A)``: action k is ``tanh(-theta[3k:3k+3] . s[3k:3k+3])`` (15 gains on 15 state entries)."""
    g = np.asarray(theta)[:, :15].reshape(-1, A, 3)
    return lambda s: np.tanh(-np.einsum("nkm,nkm->nk", g, s[:, :15].reshape(-1, A, 3)))


def reacher_dataset(n: int, T: int, seed: int, p: int = P) -> dict:
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0.5, 1.5, size=(n, p))
    policy = pid_like_policy(theta)
    states, actions = np.empty((n, T + 1, S)), np.empty((n, T, A))
    states[:, 0] = rng.uniform(-1, 1, size=(n, S))
    for t in range(T):
        actions[:, t] = policy(states[:, t])
        states[:, t + 1] = step(states[:, t], actions[:, t])
    return {"theta": theta, "initial_states": states[:, 0].copy(), "states": states, "actions": actions}


class VectorOracle:
    """Exact deltas of the toy system (no ``state_dim`` / ``action_shape``: a bare DeltaModel)."""

    def predict_delta(self, states, actions):
        s = states.numpy()
        return torch.from_numpy(step(s, actions.numpy()) - s)


DATA = reacher_dataset(4, 8, seed=0)
N, T = 4, 8
FAST_OS = OneStepConfig(hidden=(16, 16), epochs=2, batch_size=8)
FAST_TR = TrajectoryConfig(hidden=(16, 16), epochs=2, batch_size=8)


def weights(model):
    return [p.detach().clone() for p in model.net.parameters()]


def test_check_dataset_takes_vector_actions_and_names_wrong_shapes():
    out = check_dataset(DATA, ("states", "actions", "theta", "initial_states"))
    assert out["states"].shape == (N, T + 1, S) and out["actions"].shape == (N, T, A) and out["theta"].shape == (N, P)
    with pytest.raises(ValueError, match=r"actions must be \(4, 8\) or \(4, 8, A >= 1\) to match states "
                                         r"\(4, 9, 21\), got \(4, 7, 5\)"):
        check_dataset({**DATA, "actions": DATA["actions"][:, :-1]}, ("states", "actions"))
    with pytest.raises(ValueError, match=r"to match states \(4, 10, 21\), got \(4, 8, 5\)"):   # T+1 != actions' T + 1
        check_dataset({**DATA, "states": np.concatenate([DATA["states"], DATA["states"][:, -1:]], axis=1)},
                      ("states", "actions"))
    with pytest.raises(ValueError, match=r"got \(4, 8, 0\)"):
        check_dataset({**DATA, "actions": np.zeros((N, T, 0))}, ("states", "actions"))
    with pytest.raises(ValueError, match=r"initial_states must be \(4, 21\).*got \(4, 20\)"):
        check_dataset({**DATA, "initial_states": DATA["initial_states"][:, :20]}, ("states", "initial_states"))
    with pytest.raises(ValueError, match=r"theta must be \(n=4, P >= 1\), got \(3, 15\)"):
        check_dataset({**DATA, "theta": DATA["theta"][:3]}, ("states", "theta"))


def test_one_step_trains_on_vector_actions_and_rolls_out():
    model = train_one_step(DATA, FAST_OS, seed=0)
    assert (model.state_dim, model.action_dim, model.action_shape) == (S, A, (A,))
    first, last = model.net.layers[0], model.net.layers[-1]
    assert first.in_features == S + A and last.out_features == S       # input [s_t (21), a_t (5)], delta (21)
    assert len(model.train_losses) == FAST_OS.epochs and np.isfinite(model.train_losses).all()
    s0 = DATA["initial_states"]
    open_ = rollout_open_loop(model, s0, DATA["actions"])
    assert open_.shape == (N, T + 1, S) and np.isfinite(open_).all() and np.array_equal(open_[:, 0], s0)
    policy = pid_like_policy(DATA["theta"])
    closed, actions = rollout_closed_loop(model, s0, policy, 11)
    assert closed.shape == (N, 12, S) and actions.shape == (N, 11, A)
    assert np.isfinite(closed).all() and np.isfinite(actions).all()
    np.testing.assert_array_equal(actions[:, 0], policy(s0))
    empty_states, empty_actions = rollout_closed_loop(model, s0, policy, 0)
    assert empty_states.shape == (N, 1, S) and empty_actions.shape == (N, 0, A)


def test_one_step_same_seed_same_predictions():
    a, b, c = (train_one_step(DATA, FAST_OS, seed=s) for s in (3, 3, 4))
    assert all(torch.equal(p, q) for p, q in zip(weights(a), weights(b)))
    assert not all(torch.equal(p, q) for p, q in zip(weights(a), weights(c)))
    s0, policy = DATA["initial_states"], pid_like_policy(DATA["theta"])
    np.testing.assert_array_equal(rollout_open_loop(a, s0, DATA["actions"]), rollout_open_loop(b, s0, DATA["actions"]))
    for u, v in zip(rollout_closed_loop(a, s0, policy, 6), rollout_closed_loop(b, s0, policy, 6)):
        np.testing.assert_array_equal(u, v)


def test_one_step_refuses_mismatched_shapes():
    model = train_one_step(DATA, FAST_OS, seed=0)
    s0 = DATA["initial_states"]
    with pytest.raises(ValueError, match=r"policy must map states \(4, 21\) to actions \(4, 5\), got \(4, 3\)"):
        rollout_closed_loop(model, s0, lambda s: np.zeros((s.shape[0], 3)), 5)
    with pytest.raises(ValueError, match=r"to actions \(4, 5\), got \(4,\)"):
        rollout_closed_loop(model, s0, lambda s: np.zeros(s.shape[0]), 5)
    with pytest.raises(ValueError, match=r"actions must be \(4, T, 5\) to match s0 \(4, 21\), got \(4, 8, 3\)"):
        rollout_open_loop(model, s0, DATA["actions"][..., :3])
    with pytest.raises(ValueError, match=r"actions must be \(4, T, 5\).*got \(4, 8\)"):
        rollout_open_loop(model, s0, DATA["actions"][..., 0])
    with pytest.raises(ValueError, match=r"s0 must be \(N, 21\), got \(4, 4\)"):
        rollout_open_loop(model, s0[:, :4], DATA["actions"])
    with pytest.raises(ValueError, match=r"predict_delta needs states \(4, 21\) and actions \(4, 5\)"):
        model.predict_delta(torch.as_tensor(s0), torch.zeros(4, 3, dtype=torch.float64))


def test_bare_delta_model_with_vector_actions_reproduces_the_data():
    pred = rollout_open_loop(VectorOracle(), DATA["initial_states"], DATA["actions"])
    np.testing.assert_allclose(pred, DATA["states"], rtol=1e-12, atol=1e-14)
    states, actions = rollout_closed_loop(VectorOracle(), DATA["initial_states"], pid_like_policy(DATA["theta"]), T)
    np.testing.assert_allclose(states, DATA["states"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(actions, DATA["actions"], rtol=1e-12, atol=1e-14)
    flip = iter([(N, A), (N, 3)])      # a policy whose action shape changes between steps
    with pytest.raises(ValueError, match=r"to actions \(4, 5\), got \(4, 3\) at step 1"):
        rollout_closed_loop(VectorOracle(), DATA["initial_states"], lambda s: np.zeros(next(flip)), 3)


@pytest.mark.parametrize("p", [P, 116], ids=["pid-15", "nn-116"])
@pytest.mark.parametrize("all_pairs", [False, True], ids=["s0-only", "all-pairs"])
def test_trajectory_model_trains_and_predicts_reacher_shapes(p, all_pairs):
    data = reacher_dataset(N, T, seed=1, p=p)
    cfg = dataclasses.replace(FAST_TR, all_pairs=all_pairs, pair_fraction=0.5)
    model = train_trajectory(data, cfg, seed=0)
    assert model.state_dim == S and model.n_theta == p
    assert model.net.layers[0].in_features == S + 1 + p and model.net.layers[-1].out_features == S
    s_i, dt, th, s_j = training_samples(data["states"], data["theta"], cfg, np.random.default_rng(0))
    assert s_i.shape[1:] == (S,) and s_j.shape[1:] == (S,) and th.shape[1:] == (p,) and dt.ndim == 1
    s0, theta = data["initial_states"], data["theta"]
    pred = predict(model, s0, theta, 13)
    assert pred.shape == (N, 14, S) and np.isfinite(pred).all() and np.array_equal(pred[:, 0], s0)
    for zero_in in ("raw", "scaled"):
        no_policy = predict(model, s0, theta, 13, zero_theta=True, zero_in=zero_in)
        assert no_policy.shape == (N, 14, S) and np.isfinite(no_policy).all()
    assert scaled_zero_theta(model).shape == (p,)


def test_trajectory_same_seed_same_predictions_and_ensemble():
    cfg = dataclasses.replace(FAST_TR, all_pairs=True, pair_fraction=0.5)
    a, b, c = (train_trajectory(DATA, cfg, seed=s) for s in (2, 2, 3))
    s0, theta = DATA["initial_states"], DATA["theta"]
    np.testing.assert_array_equal(predict(a, s0, theta, T), predict(b, s0, theta, T))
    assert not np.array_equal(predict(a, s0, theta, T), predict(c, s0, theta, T))
    members = train_ensemble(DATA, FAST_TR, seeds=(0, 1))
    mean, std = predict_ensemble(members, s0, theta, T)
    assert mean.shape == std.shape == (N, T + 1, S) and np.isfinite(mean).all() and np.all(std[:, 0] == 0)


def test_trajectory_refuses_mismatched_shapes():
    model = train_trajectory(DATA, FAST_TR, seed=0)
    with pytest.raises(ValueError, match=r"s0 must be \(n, S=21\), got \(4, 4\)"):
        predict(model, DATA["initial_states"][:, :4], DATA["theta"], 5)
    with pytest.raises(ValueError, match=r"theta must be \(n=4, P=15\), got \(4, 3\)"):
        predict(model, DATA["initial_states"], DATA["theta"][:, :3], 5)


def test_metrics_on_reacher_states():
    scaler = fit_minmax(DATA["states"])
    assert scaler.n_features == S
    model = train_trajectory(DATA, FAST_TR, seed=0)
    pred = predict(model, DATA["initial_states"], DATA["theta"], T)
    mse = per_step_mse(pred, DATA["states"], scaler)
    errors = per_trajectory_errors(pred, DATA["states"], scaler)
    assert mse.shape == (T,) and errors.shape == (N, T) and np.isfinite(mse).all()
    np.testing.assert_allclose(mse, errors.mean(0))
    assert zeros_baseline(DATA["states"], scaler).shape == (T,)
    low, high = percentile_band(errors)
    assert low.shape == high.shape == (T,) and np.all(low <= high)
    with pytest.raises(ValueError, match=r"truth must be \(n, T\+1 >= 2, S=21 as the scaler\), got \(4, 9, 20\)"):
        per_step_mse(pred[..., :20], DATA["states"][..., :20], scaler)
