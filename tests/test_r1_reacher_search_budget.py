"""The lowered-search-budget variant of the R1 reacher data (notebook r1/62): pairing with r1/60, the comparison
and timing tables, the partial cache. (The notebook itself runs with quick parameters in test_quick_pipeline.)"""
import json

import numpy as np
import pandas as pd
import pytest

from reprolib.experiments import r1_reacher_search_budget as budget
from reprolib.experiments import r1_reacher_trajectories as trajectories
from reprolib.pipeline import ParameterError, validate_params

PRIMARY_PARAMS = {"seed": 0, "n_train": 100, "n_test": 100, "popsize": 32, "max_iter": 100}


def _params(**kw):
    return budget.ReacherSearchBudgetParams(**{"n_train": 100, "n_test": 100, "max_iter": 50, **kw})


def _table(shares, drawn, cost):
    """A datasets table of the eight NN datasets (r1/60's columns) with the given per-dataset values."""
    keys = [(n, s) for n in budget.NN_CLASSES for s in trajectories.SPLITS]
    return pd.DataFrame({"dataset": [k[0] for k in keys], "split": [k[1] for k in keys], "n_drawn": drawn,
                         "share_stable_drawn": shares, "share_stable_all_joints_drawn": [0.0] * 8,
                         "median_cost": cost, "median_final_distance_m": [0.1] * 8})


def test_the_draws_must_be_paired_with_r1_60():
    budget.check_paired(_params(), PRIMARY_PARAMS)
    with pytest.raises(ValueError, match="seed=1 must equal r1/60's 0"):
        budget.check_paired(_params(seed=1), PRIMARY_PARAMS)
    with pytest.raises(ValueError, match="n_test=50 must equal r1/60's 100"):
        budget.check_paired(_params(n_test=50), PRIMARY_PARAMS)


def test_the_budget_must_be_lower_than_r1_60s():
    with pytest.raises(ValueError, match=r"32 x 100 = 3200 rollouts must be below r1/60's 32 x 100 = 3200"):
        budget.check_paired(_params(max_iter=100), PRIMARY_PARAMS)
    with pytest.raises(ParameterError, match="popsize"):
        validate_params(budget.ReacherSearchBudgetParams, {"popsize": 1})


def test_a_missing_r1_60_run_names_the_notebook_to_run_first(tmp_path):
    with pytest.raises(FileNotFoundError, match="run notebooks/r1/60_reacher_trajectories.ipynb"):
        budget.primary_run(tmp_path)


def test_primary_run_reads_r1_60s_parameters_from_its_provenance(tmp_path):
    tables = tmp_path / "reports" / "tables"
    tables.mkdir(parents=True)
    _table([0.5] * 8, [200] * 8, [100.0] * 8).to_csv(tables / "r1_reacher_trajectory_datasets.csv", index=False)
    with pytest.raises(FileNotFoundError, match="prov.json is missing"):
        budget.primary_run(tmp_path)
    (tables / "r1_reacher_trajectory_datasets.csv.prov.json").write_text(json.dumps({"parameters": PRIMARY_PARAMS}))
    table, params = budget.primary_run(tmp_path)
    assert params == PRIMARY_PARAMS and len(table) == 8


def test_budget_table_pools_stable_draws_over_all_draws():
    primary = _table([0.5] * 8, [200] * 8, [100.0] * 8)
    # lowered: half the datasets need twice the draws at a quarter share
    lowered = _table([0.5, 0.25] * 4, [200, 400] * 4, [120.0, 140.0] * 4)
    table = budget.budget_table(primary, PRIMARY_PARAMS, lowered, _params())
    pooled = table[table.dataset == "R1 NN data"].iloc[0]
    assert pooled.n_drawn_primary == 1600 and pooled.n_drawn_lowered == 2400
    # stable draws: 4 x 100 + 4 x 100 = 800 of 2400
    assert pooled.share_stable_drawn_lowered == pytest.approx(800 / 2400)
    assert pooled.share_stable_ratio == pytest.approx((800 / 2400) / 0.5)
    assert pooled.median_cost_lowered == pytest.approx(130.0)
    assert (table.rollouts_primary == 3200).all() and (table.rollouts_lowered == 1600).all()
    row = table[(table.dataset == "nn_d0") & (table.split == "test")].iloc[0]
    assert row.share_stable_drawn_lowered == 0.25 and row.share_stable_ratio == 0.5
    m = budget.metrics(table)
    assert m["share_stable_ratio_r1_nn_data"] == pytest.approx(pooled.share_stable_ratio)
    assert m["share_stable_lowered_nn_d0"] == pytest.approx(200 / 600)
    assert m["median_cost_ratio_r1_nn_data"] == pytest.approx(1.3)


def test_budget_table_needs_r1_60s_rows_of_every_class():
    primary = _table([0.5] * 8, [200] * 8, [100.0] * 8)
    with pytest.raises(ValueError, match="no rows for"):
        budget.budget_table(primary[primary.dataset != "nn_d5"], PRIMARY_PARAMS, primary, _params())


def test_timing_table_sums_the_nn_datasets_and_sets_the_wall_clock_against_the_goal():
    rows = [(n, s) for n in ("pid", *budget.NN_CLASSES) for s in trajectories.SPLITS]
    lowered = pd.DataFrame({"dataset": [r[0] for r in rows], "split": [r[1] for r in rows],
                            "search_s": [1000.0] * 2 + [90.0] * 8, "pybullet_s": [50.0] * 10})
    t = budget.budget_timing_table(lowered, 600.0, _params())
    # PID is not R1's NN data
    assert list(t.dataset) == [*(n for n in budget.NN_CLASSES for _ in (0, 1)), "R1 NN data"]
    total = t.iloc[-1]
    assert total.total_s == 8 * 140.0 and total.wall_s == 600.0 and total.goal_s == 1200 and total.goal_met
    assert (t.popsize_x_generations == "32 x 50").all() and (t.goal_met.iloc[:-1] == "").all()
    assert (t.wall_s.iloc[:-1] == "").all()
    # the goal reads the batch's wall clock, not the summed one-worker seconds
    slow = budget.budget_timing_table(lowered, 1200.5, _params())
    assert slow.iloc[-1].total_s == 8 * 140.0 and not slow.iloc[-1].goal_met


def test_lowered_datasets_share_r1_60s_seeds_and_clean_their_partial_files(tmp_path, monkeypatch):
    seen = []

    def fake_generate(rt_params, name, split, n_workers=None, progress=True):
        assert n_workers == 1        # a whole dataset per task
        seen.append((rt_params.popsize, rt_params.max_iter, trajectories.class_seed(rt_params.seed, name, split)))
        path = trajectories.partial_file(rt_params, name, split)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(b"x")
        path.with_suffix(".json").write_text("{}")
        n = rt_params.n_train if split == "train" else rt_params.n_test
        ds = {"states": np.zeros((n, 3, 21)), "q": np.zeros((n, 3, 5)), "theta": np.zeros((n, 146)),
              "cost": np.ones(n)}
        return ds, {"n_drawn": 2 * n, "n_stable": n, "n_stable_all_joints": 0, "search_s": 1.0, "pybullet_s": 0.5}

    monkeypatch.setattr(trajectories, "generate", fake_generate)
    monkeypatch.setenv("REPROLIB_EXECUTOR", "serial")     # the datasets' tasks in this process, where the fake is
    saved = []
    params = budget.ReacherSearchBudgetParams(n_train=2, n_test=1, max_iter=2, output_root=str(tmp_path))
    data, table, timing, wall_s = budget.generate_lowered(params, lambda rel, ds: saved.append(rel))
    assert wall_s >= 0
    assert saved == [f"{budget.DATA_DIR}/{n}_{s}.npz" for n in budget.NN_CLASSES for s in trajectories.SPLITS]
    assert [s[2] for s in seen] == [trajectories.class_seed(0, n, s) for n in budget.NN_CLASSES
                                    for s in trajectories.SPLITS]
    assert {s[:2] for s in seen} == {(32, 2)}
    assert list(table.share_stable_drawn) == [0.5] * 8 and list(timing.search_s) == [1.0] * 8
    assert not any((tmp_path / trajectories.PARTIAL).iterdir())
