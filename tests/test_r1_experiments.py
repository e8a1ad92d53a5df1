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
