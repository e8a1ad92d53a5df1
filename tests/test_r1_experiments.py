"""R1 experiment machinery: resumable dataset generation, timing kept out of the result tables, Figure 9's table."""
import numpy as np
import pytest

from reprolib.experiments import r1_cartpole_models, r1_cartpole_more_data, r1_cartpole_trajectories
from reprolib.policies import trajectories
from reprolib.policies.trajectories import save_dataset
SEARCH = trajectories.search_policies  # the unpatched search


class Interrupted(Exception):
    pass


def generate(root, monkeypatch, fail_at_depth=None):
    """r1/40's datasets at toy scale under ``root``; every other trajectory counts as stable (two rounds
    per dataset, no 100 s re-rolls); the search raises at its first call for ``fail_at_depth``."""
    calls = []

    def search_or_fail(depth, seeds, **kwargs):
        if depth == fail_at_depth:
            raise Interrupted(f"simulated interruption at depth {depth}")
        calls.append(depth)
        return SEARCH(depth, seeds, **kwargs)

    monkeypatch.setattr(trajectories, "search_policies", search_or_fail)
    monkeypatch.setattr(r1_cartpole_trajectories, "long_run_stable", lambda ds: np.arange(len(ds["theta"])) % 2 == 0)
    params = r1_cartpole_more_data.CartpoleMoreDataParams(n_train=2, n_test=2, popsize=4, max_iter=2, n_workers=1,
                                                          output_root=str(root))
    _, table, timing = r1_cartpole_more_data.generate_all(params, lambda rel, ds: save_dataset(root / rel, ds))
    return calls, table, timing


def test_interrupted_generation_resumes_byte_identically_and_cleans_up(tmp_path, monkeypatch):
    data_dir = r1_cartpole_more_data.DATA_DIR
    _, table, timing = generate(tmp_path / "fresh", monkeypatch)
    with pytest.raises(Interrupted):
        generate(tmp_path / "resumed", monkeypatch, fail_at_depth=3)
    partial = tmp_path / "resumed" / "data/.partial/trajectories_more"
    assert partial.is_dir() and not (tmp_path / "resumed" / data_dir / ".partial").exists()
    calls, resumed_table, _ = generate(tmp_path / "resumed", monkeypatch)
    assert calls == [3] * 4 + [5] * 4  # two rounds x two splits each; depths 0 and 1 from the cache
    fresh = sorted((tmp_path / "fresh" / data_dir).iterdir())
    assert [p.name for p in fresh] == sorted(f"{n}_{s}.npz" for n in r1_cartpole_more_data.NN_CLASSES
                                             for s in ("train", "test"))
    assert not partial.exists()
    for path in fresh:
        assert (tmp_path / "resumed" / data_dir / path.name).read_bytes() == path.read_bytes(), path.name
    assert resumed_table.equals(table) and "generation_s" not in table
    assert list(timing.columns) == ["dataset", "split", "generation_s"]
    assert (table["n_drawn"] == 4).all()  # two rounds of 2 draws each


def test_mse_per_step_table_has_figure_9s_curves():
    T = r1_cartpole_models.HORIZON
    run = lambda v: {"mse_t": np.full(T, float(v)), "band": None}
    study = {"curves": {("trajectory", f"nn_d{d}", "test"): [run(d), run(d + 2)] for d in (0, 1, 3, 5)},
             "baselines": {(f"nn_d{d}", "test"): np.full(T, 10.0 + d) for d in (0, 1, 3, 5)}}
    table = r1_cartpole_models.mse_per_step_table(study)
    assert list(table.columns) == ["t_s"] + [f"mse_depth_{d}" for d in (0, 1, 3, 5)] + \
        [f"zeros_baseline_depth_{d}" for d in (0, 1, 3, 5)]
    np.testing.assert_allclose(table.t_s.iloc[[0, -1]], [0.02, 5.0])
    assert (table.mse_depth_3 == 4.0).all() and (table.zeros_baseline_depth_5 == 15.0).all()  # mean over seeds


def test_figure_line_and_band_come_from_the_same_seeds_and_the_band_holds_the_line():
    rng = np.random.default_rng(0)
    T = r1_cartpole_models.HORIZON
    curves = rng.lognormal(size=(3, T)) * np.geomspace(1e-3, 1e3, T)  # 3 seeds, heavy tailed, growing
    curves[2, -1] = np.inf  # a diverged step stays +inf
    # the per-trajectory band of the first seed is what the figures used to shade; it must not matter now
    runs = [{"mse_t": c, "band": (np.zeros(T), np.zeros(T))} for c in curves]
    mean_t, (low, high), n = r1_cartpole_models.seed_curve_band(runs)
    assert n == 3
    np.testing.assert_array_equal(mean_t, curves.mean(axis=0))
    np.testing.assert_array_equal(mean_t, r1_cartpole_models.curve_band(runs)[0])  # the r1_mse_per_step curve
    np.testing.assert_array_equal(low, curves.min(axis=0))
    np.testing.assert_array_equal(high, curves.max(axis=0))
    assert (low <= mean_t).all() and (mean_t <= high).all()
    assert mean_t[-1] == high[-1] == np.inf
    one, (lo1, hi1), n1 = r1_cartpole_models.seed_curve_band(runs[:1])
    assert n1 == 1 and (lo1 == one).all() and (hi1 == one).all()  # one seed: zero-width band
    with pytest.raises(ValueError, match="no runs"):
        r1_cartpole_models.seed_curve_band([])


def test_captions_state_the_band_and_that_three_seeds_give_a_min_max():
    assert "mean over 3 model seeds" in r1_cartpole_models.band_caption(3)
    assert "band: min-max over the seeds" in r1_cartpole_models.band_caption(3)
    assert "no band (one seed)" in r1_cartpole_models.band_caption(1)
    assert "3 seeds give a min-max, not a CI" in r1_cartpole_models.ci_caption(3)
    assert "2 seeds give a min-max, not a CI" in r1_cartpole_models.ci_caption(2)
    assert "min-max" not in r1_cartpole_models.ci_caption(5) and "over 5 seeds" in r1_cartpole_models.ci_caption(5)
    assert "no interval" in r1_cartpole_models.ci_caption(1)
    # what the caption says: summary()'s 95 % bootstrap over 3 seeds' sums is their min and max
    runs = [{"mse_t": np.full(r1_cartpole_models.HORIZON, v)} for v in (0.01, 0.02, 0.05)]
    s = r1_cartpole_models.summary(runs, n_boot=10_000, seed=0)
    sums = [r["mse_t"].sum() for r in runs]
    assert s["ci_low"] == pytest.approx(min(sums)) and s["ci_high"] == pytest.approx(max(sums))
