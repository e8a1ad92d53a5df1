"""rliable-style IQM and stratified bootstrap: hand examples, determinism, stratification, error paths."""
import numpy as np
import pandas as pd
import pytest
import scipy.stats

from reprolib.common.run_aggregates import (
    AGGREGATE_KEYS, aggregate, aggregate_table, iqm, stratified_bootstrap_ci,
)


def test_iqm_is_mean_of_middle_half():
    x = np.array([100.0, 1, 7, 3, 5, -50, 4, 6])  # sorted: -50 1 3 4 5 6 7 100; middle half 3 4 5 6
    assert iqm(x) == pytest.approx(4.5)
    assert iqm(x) == pytest.approx(scipy.stats.trim_mean(x, 0.25))
    m = np.arange(12.0).reshape(4, 3) ** 2  # 2-D: over all runs x tasks
    assert iqm(m) == pytest.approx(scipy.stats.trim_mean(m.ravel(), 0.25))


def test_iqm_of_three_values_is_plain_mean():
    assert iqm([1.0, 2.0, 30.0]) == pytest.approx(11.0)


def test_bootstrap_deterministic_per_seed():
    x = np.array([0.1, 0.5, 0.9, 2.0, 3.5, 0.0])
    a = stratified_bootstrap_ci(x, np.mean, reps=300, seed=3)
    assert a == stratified_bootstrap_ci(x, np.mean, reps=300, seed=3)
    b = stratified_bootstrap_ci(x, np.mean, reps=300, seed=4)
    assert a[0] == b[0] and a[1:] != b[1:]


def test_ci_contains_point_and_within_data_range():
    x = np.random.default_rng(1).normal(size=20)
    point, low, high = stratified_bootstrap_ci(x, np.mean, reps=500)
    assert point == pytest.approx(x.mean())
    assert x.min() <= low < point < high <= x.max()
    p50 = stratified_bootstrap_ci(x, np.mean, reps=500, confidence=0.5)
    assert low < p50[1] and p50[2] < high  # narrower interval for lower confidence


def test_single_run_gives_degenerate_ci():
    assert stratified_bootstrap_ci([4.2], np.mean, reps=50) == (4.2, 4.2, 4.2)


def test_stratification_keeps_constant_task_constant():
    m = np.column_stack([np.arange(6.0), np.full(6, 7.0), np.arange(6.0) ** 2])
    shapes = []

    def col1_mean(a):
        shapes.append(a.shape)
        return float(a[:, 1].mean())

    assert stratified_bootstrap_ci(m, col1_mean, reps=200) == (7.0, 7.0, 7.0)
    assert set(shapes) == {(6, 3)}
    # Columns 0 and 2 hold the same runs: resampling whole rows would keep them equal in every replicate;
    # independent per-column resampling does not.
    twin = np.column_stack([np.arange(6.0), np.arange(6.0)])
    point, low, high = stratified_bootstrap_ci(twin, lambda a: float(a[:, 0].mean() - a[:, 1].mean()), reps=200)
    assert point == 0.0 and low < 0.0 < high


def test_aggregate_no_healthy_runs_gives_nan():
    out = aggregate([1.0, 2.0, 3.0], np.zeros(3, bool), np.zeros(3, bool), reps=50)
    assert tuple(out) == AGGREGATE_KEYS
    assert out["n_runs"] == 3 and out["n_healthy"] == 0
    for k in ("iqm_healthy", "iqm_healthy_low", "iqm_healthy_high", "mean_healthy"):
        assert np.isnan(out[k])
    assert out["iqm_all"] == pytest.approx(2.0) and out["success_rate"] == 0.0


def test_aggregate_success_rate_and_healthy_subset():
    out = aggregate([10.0, -500.0, 12.0, 14.0], np.array([True, False, True, True]),
                    np.array([True, False, True, True]), reps=400)
    assert out["success_rate"] == 0.75
    assert 0.0 <= out["success_low"] < 0.75 < out["success_high"] <= 1.0
    assert out["iqm_healthy"] == pytest.approx(12.0) and out["mean_healthy"] == pytest.approx(12.0)
    assert out["mean_all"] == pytest.approx(-116.0)


def _runs():
    return pd.DataFrame({
        "task": ["b", "a", "b", "a", "c", "b"],
        "score": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        "healthy": [True, True, False, True, True, True],
        "success": [True, False, False, True, True, True],
    })


def test_aggregate_table_first_appearance_order_and_seed_independence():
    runs = _runs()
    t = aggregate_table(runs, ["task"], "score", "healthy", "success", reps=100, seed=5)
    assert list(t.columns) == ["task", *AGGREGATE_KEYS]
    assert list(t["task"]) == ["b", "a", "c"] and list(t["n_runs"]) == [3, 2, 1]
    assert list(t["n_healthy"]) == [2, 2, 1]
    alone = aggregate_table(runs[runs.task == "a"], ["task"], "score", "healthy", "success", reps=100, seed=5)
    pd.testing.assert_series_equal(alone.iloc[0], t.iloc[1], check_names=False)


def test_error_paths():
    with pytest.raises(ValueError, match="NaN"):
        iqm([1.0, np.nan, 2.0])
    with pytest.raises(ValueError, match="empty"):
        iqm([])
    with pytest.raises(ValueError, match=r"open interval \(0, 1\)"):
        stratified_bootstrap_ci([1.0, 2.0], np.mean, confidence=1.0)
    with pytest.raises(ValueError, match="reps must be"):
        stratified_bootstrap_ci([1.0, 2.0], np.mean, reps=0)
    with pytest.raises(ValueError, match="boolean"):
        aggregate([1.0, 2.0], [1, 0], [True, False])
    with pytest.raises(ValueError, match=r"missing columns \['seed', 'ok'\]"):
        aggregate_table(_runs(), ["task", "seed"], "score", "healthy", "ok")
