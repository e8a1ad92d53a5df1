"""Trajectory datasets: seeding, worker independence, save/load schema, stability criterion."""
import numpy as np
import pytest

from reprolib.envs.cartpole import CartPoleParams, linearize, rollout
from reprolib.policies.lqr import lqr_gain
from reprolib.policies.nn import n_params
from reprolib.policies.cmaes import trajectory_cost
from reprolib.policies import trajectories
from reprolib.policies.trajectories import (chunk_file, dataset_policy, generate_lqr_dataset, generate_nn_dataset,
                                            is_asymptotically_stable, load_dataset, long_run_stable, run_seeds,
                                            save_dataset, validate_dataset)

TINY = dict(horizon=30, popsize=6, max_iter=3, progress=False)
SEARCH = trajectories.search_policies  # the unpatched search


@pytest.fixture(scope="module")
def nn_ds():
    return generate_nn_dataset(1, 4, seed=11, n_workers=1, chunk_size=2, **TINY)


def assert_same(a, b):
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_run_seeds_are_deterministic_and_distinct():
    assert run_seeds(5, 4) == run_seeds(5, 4)
    assert len(set(run_seeds(5, 100))) == 100
    assert run_seeds(5, 3) == run_seeds(5, 4)[:3]
    with pytest.raises(ValueError, match="seed=-2"):
        run_seeds(-2, 3)


def test_nn_dataset_schema_and_consistency(nn_ds):
    assert nn_ds["theta"].shape == (4, n_params(1))
    assert nn_ds["states"].shape == (4, 31, 4) and nn_ds["actions"].shape == (4, 30)
    assert (nn_ds["policy"], nn_ds["depth"], nn_ds["seed"]) == ("nn", 1, 11)
    assert len({tuple(s) for s in nn_ds["initial_states"]}) == 4  # each run its own start
    states, actions = rollout(nn_ds["initial_states"], dataset_policy(nn_ds), 30)
    np.testing.assert_allclose(states, nn_ds["states"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(nn_ds["cost"], trajectory_cost(states, actions, "lqr_cost"))


def test_nn_dataset_independent_of_workers_and_chunks(nn_ds, tmp_path):
    assert_same(nn_ds, generate_nn_dataset(1, 4, seed=11, n_workers=2, chunk_size=2, cache_dir=tmp_path, **TINY))
    assert len(list(tmp_path.glob("*.npz"))) == 2   # each worker saved its chunk
    assert_same(nn_ds, generate_nn_dataset(1, 4, seed=11, n_workers=1, chunk_size=3, **TINY))
    other = generate_nn_dataset(1, 4, seed=12, n_workers=1, chunk_size=2, **TINY)
    assert not np.array_equal(other["initial_states"], nn_ds["initial_states"])


class Interrupted(Exception):
    pass


def counting_search(monkeypatch, fail_at=None):
    """Patch the CMA-ES search to count its calls (one per chunk) and raise at call ``fail_at``."""
    calls = []

    def search_or_fail(depth, seeds, **kwargs):
        calls.append(depth)
        if len(calls) == fail_at:
            raise Interrupted("simulated interruption")
        return SEARCH(depth, seeds, **kwargs)

    monkeypatch.setattr(trajectories, "search_policies", search_or_fail)
    return calls


def test_nn_dataset_resumed_from_its_chunk_cache_is_byte_identical(tmp_path, monkeypatch):
    fresh = save_dataset(tmp_path / "fresh.npz", generate_nn_dataset(1, 5, seed=11, n_workers=1, chunk_size=2, **TINY))
    cache = tmp_path / "cache"
    counting_search(monkeypatch, fail_at=2)          # interrupted in chunk 1 of 3 (2 + 2 + 1 runs)
    with pytest.raises(Interrupted):
        generate_nn_dataset(1, 5, seed=11, n_workers=1, chunk_size=2, cache_dir=cache, **TINY)
    assert len(list(cache.iterdir())) == 1          # chunk 0 saved, no temporary left
    calls = counting_search(monkeypatch)
    resumed = generate_nn_dataset(1, 5, seed=11, n_workers=1, chunk_size=2, cache_dir=cache, **TINY)
    assert len(calls) == 2                           # chunk 0 reused, chunks 1 and 2 searched
    assert save_dataset(tmp_path / "resumed.npz", resumed).read_bytes() == fresh.read_bytes()
    args = (1, run_seeds(11, 2), 30, CartPoleParams(), {"popsize": 6, "max_iter": 3})
    assert chunk_file(cache, 11, 0, args) != chunk_file(cache, 11, 0, args[:-1] + ({"popsize": 6, "max_iter": 4},))


def test_lqr_dataset_gains_and_seeding():
    ds = generate_lqr_dataset(50, seed=2, horizon=40)
    K = lqr_gain(*linearize())[0]
    factors = ds["theta"] / K
    assert ds["theta"].shape == (50, 4) and ds["states"].shape == (50, 41, 4)
    assert factors.min() >= 0.5 and factors.max() < 1.5 and (ds["policy"], ds["depth"]) == ("lqr", -1)
    np.testing.assert_allclose(ds["actions"][:, 0], -np.einsum("ni,ni->n", ds["initial_states"], ds["theta"]))
    assert_same(ds, generate_lqr_dataset(50, seed=2, horizon=40))
    assert not np.array_equal(ds["theta"], generate_lqr_dataset(50, seed=3, horizon=40)["theta"])
    exact = generate_lqr_dataset(20, seed=0, low=1.0, high=1.0)
    np.testing.assert_allclose(exact["theta"], np.tile(K, (20, 1)))
    assert is_asymptotically_stable(exact["states"]).all() and long_run_stable(exact).all()
    weak = generate_lqr_dataset(5, seed=0, low=0.2, high=0.2)  # pole gain 6 N/rad < (M+m)g: falls
    assert not long_run_stable(weak).any()


def test_save_load_round_trip(tmp_path, nn_ds):
    for ds, name in ((nn_ds, "nn.npz"), (generate_lqr_dataset(3, seed=1, horizon=10), "lqr.npz")):
        path = save_dataset(tmp_path / name, ds)
        back = load_dataset(path)
        assert_same(ds, back)
        assert type(back["policy"]) is str and type(back["depth"]) is int and type(back["seed"]) is int
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lqr.npz", "nn.npz"]  # no temporary left


def test_load_rejects_truncated_and_corrupt_files(tmp_path, nn_ds):
    path = save_dataset(tmp_path / "d.npz", nn_ds)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"d\.npz.*truncated or corrupt"):
        load_dataset(path)
    path.write_bytes(b"not a zip file at all")
    with pytest.raises(ValueError, match=r"d\.npz"):
        load_dataset(path)


def _write_raw(path, ds, **changes):
    raw = {k: np.asarray(v) for k, v in {**ds, **changes}.items() if v is not None}
    np.savez(path, **raw)
    return path


def test_load_rejects_off_schema_files(tmp_path, nn_ds):
    bad_shape = _write_raw(tmp_path / "shape.npz", nn_ds, theta=nn_ds["theta"][:, :-1])
    with pytest.raises(ValueError, match=r"shape\.npz: theta has shape \(4, 60\), expected \(4, 61\)"):
        load_dataset(bad_shape)
    short = _write_raw(tmp_path / "states.npz", nn_ds, states=nn_ds["states"][:, :-1])
    with pytest.raises(ValueError, match=r"states has shape \(4, 30, 4\), expected \(4, 31, 4\)"):
        load_dataset(short)
    missing = _write_raw(tmp_path / "missing.npz", nn_ds, actions=None)
    with pytest.raises(ValueError, match=r"missing\.npz: missing key\(s\) actions"):
        load_dataset(missing)
    dtype = _write_raw(tmp_path / "dtype.npz", nn_ds, cost=nn_ds["cost"].astype(np.float32))
    with pytest.raises(ValueError, match="cost has dtype float32, expected float64"):
        load_dataset(dtype)
    policy = _write_raw(tmp_path / "policy.npz", nn_ds, policy="pid")
    with pytest.raises(ValueError, match="policy 'pid' not one of nn, nn_anchor, lqr"):
        load_dataset(policy)
    with pytest.raises(ValueError, match=r"must end in \.npz"):
        save_dataset(tmp_path / "d.npy", nn_ds)
    with pytest.raises(ValueError, match="unexpected key"):
        save_dataset(tmp_path / "extra.npz", {**nn_ds, "note": np.zeros(1)})
    assert not (tmp_path / "extra.npz").exists()


def test_stability_criterion():
    t = np.arange(251)[:, None] * 0.02
    decay = np.exp(-t) * np.array([0.1, -0.1, 0.05, -0.05])
    ring = np.sin(5 * t) * np.array([0.1, 0.5, 0.05, 0.25])
    offset = decay + np.array([0.3, 0, 0, 0])
    falls = decay.copy()
    falls[200:, 2] = 0.5                                    # |theta| > 24 deg
    drift = decay + t * np.array([0.1, 0, 0, 0]) + np.array([0, 0.1, 0, 0])  # cart keeps rolling
    blown = decay.copy()
    blown[-1] = np.nan
    states = np.stack([decay, ring, offset, falls, drift, blown])
    assert is_asymptotically_stable(states).tolist() == [True, False, True, False, False, False]
    assert is_asymptotically_stable(states, about="origin").tolist() == [True, False, False, False, False, False]
    with pytest.raises(ValueError, match="unknown about 'centre'; allowed: rest, origin"):
        is_asymptotically_stable(states, about="centre")
    validate_dataset(generate_lqr_dataset(2, seed=0, horizon=5))


def test_generate_counts_stable_runs_among_all_draws():
    """share_stable_drawn is stable / drawn over every round, recounted here independently."""
    from reprolib.experiments import r1_cartpole_trajectories as experiment
    from reprolib.policies.trajectories import long_run_stable, run_seeds

    params = experiment.CartpoleTrajectoriesParams(n_train=30, n_test=30)
    ds, _, draws = experiment.generate(params, "lqr", "train")
    seed = experiment.class_seed(params.seed, "lqr", "train")
    rounds, count, recount, missing = 0, 30, 0, 30
    while missing > 0:
        round_ds = generate_lqr_dataset(count, run_seeds(seed, rounds + 1)[rounds])
        stable = int(long_run_stable(round_ds).sum())
        recount += stable
        missing -= stable
        rounds += 1
        count = missing + missing // 2 + 1
    assert draws.stable == recount >= len(ds["theta"]) == 30
    row = experiment.dataset_row("lqr", "train", ds, draws)
    assert row["share_stable_drawn"] == pytest.approx(draws.stable / draws.drawn)


def test_anchor_nn_dataset_replays_with_its_own_policy_class():
    from reprolib.envs.cartpole import rollout
    from reprolib.policies.trajectories import dataset_policy, generate_nn_dataset, validate_dataset
    ds = generate_nn_dataset(0, 2, seed=4, n_workers=1, horizon=30, progress=False, objective="lqr_cost",
                             policy="nn_anchor", cma_options={"maxfevals": 40})
    assert ds["policy"] == "nn_anchor"
    validate_dataset(ds)
    states, forces = rollout(ds["initial_states"], dataset_policy(ds), 30)
    np.testing.assert_array_equal(states, ds["states"])
    assert np.abs(forces).max() <= 10.0
