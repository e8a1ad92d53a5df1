"""R1 eq. 21 metrics against hand-computed values; percentile band, zeros baseline, inf handling, bootstrap."""
import warnings

import numpy as np
import pytest
import scipy.stats

from reprolib.analysis.prediction_metrics import (
    bootstrap_ci, fit_minmax, per_dimension_errors, per_step_mse, per_trajectory_errors, percentile_band, summarise,
    zeros_baseline,
)

# Training set whose min is 0 and max is 2 in every dimension: the [0, 1] scaler is x / 2.
TRAIN = np.array([[[0.0, 0, 0, 0], [2, 2, 2, 2]]])
# 2 trajectories, s_0..s_3. Slot 0 of pred deliberately differs: eq. 21 covers t = 1..T only.
TRUTH = np.array([
    [[0.0, 0, 0, 0], [2, 0, 0, 0], [0, 2, 0, 0], [0, 0, 0, 0]],
    [[0.0, 0, 0, 0], [1, 1, 0, 0], [2, 2, 2, 2], [0, 0, 0, 2]],
])
PRED = np.array([
    [[9.0, 9, 9, 9], [0, 0, 0, 0], [0, 2, 0, 0], [1, 1, 1, 1]],
    [[9.0, 9, 9, 9], [1, 1, 0, 0], [0, 2, 2, 2], [0, 0, 0, 0]],
])
# normalised differences (x / 2), squared norm over the 4 dims:
# trajectory 0: t=1 (1,0,0,0) -> 1;  t=2 0 -> 0;        t=3 (.5,.5,.5,.5) -> 1
# trajectory 1: t=1 0 -> 0;          t=2 (1,0,0,0) -> 1; t=3 (0,0,0,1) -> 1
HAND_ERRORS = np.array([[1.0, 0.0, 1.0], [0.0, 1.0, 1.0]])
HAND_MSE = np.array([0.5, 0.5, 1.0])


def test_fit_minmax_is_per_dimension_over_the_training_set():
    rng = np.random.default_rng(0)
    train = rng.normal(size=(5, 11, 4)) * np.array([1, 10, 0.1, 3])
    sc = fit_minmax(train)
    z = sc.transform(train).reshape(-1, 4)
    np.testing.assert_allclose(z.min(0), 0, atol=1e-15)
    np.testing.assert_allclose(z.max(0), 1)
    const = train.copy()
    const[..., 3] = 0.7  # zero range: guarded, maps to 0 instead of NaN
    np.testing.assert_array_equal(fit_minmax(const).transform(const)[..., 3], 0.0)
    np.testing.assert_allclose(fit_minmax(TRAIN).transform(TRUTH), TRUTH / 2)


def test_eq21_matches_hand_computed_example():
    sc = fit_minmax(TRAIN)
    np.testing.assert_allclose(per_trajectory_errors(PRED, TRUTH, sc), HAND_ERRORS)
    np.testing.assert_allclose(per_step_mse(PRED, TRUTH, sc), HAND_MSE)
    s = summarise(per_step_mse(PRED, TRUTH, sc))
    assert s["sum"] == pytest.approx(2.0) and s["mean"] == pytest.approx(2.0 / 3.0)


def test_zeros_baseline_predicts_raw_zeros_normalised_with_the_train_scaler():
    # scaler x / 2: ||truth / 2||^2 -> traj 0: 1, 1, 0; traj 1: .5, 4, 1
    np.testing.assert_allclose(zeros_baseline(TRUTH, fit_minmax(TRAIN)), [0.75, 2.5, 0.5])
    # train range [-2, 2]: raw 0 maps to 0.5, so the error is ||truth / 4||^2, not ||(truth + 2) / 4||^2
    sc = fit_minmax(np.array([[-2.0] * 4, [2.0] * 4]))
    expected = np.mean(np.sum((TRUTH[:, 1:] / 4) ** 2, axis=-1), axis=0)
    np.testing.assert_allclose(zeros_baseline(TRUTH, sc), expected)


def test_percentile_band_is_the_central_q_percent():
    e = np.arange(7.0).reshape(7, 1)  # virtual indices 6 * .17 = 1.02 and 6 * .83 = 4.98
    lo, hi = percentile_band(e, q=66)
    np.testing.assert_allclose([lo[0], hi[0]], [1.02, 4.98])
    rng = np.random.default_rng(3)
    e = rng.exponential(size=(100, 9))
    lo, hi = percentile_band(e, q=50)
    np.testing.assert_allclose(lo, np.percentile(e, 25, axis=0))
    np.testing.assert_allclose(hi, np.percentile(e, 75, axis=0))
    assert np.all(lo <= np.median(e, axis=0)) and np.all(np.median(e, axis=0) <= hi)
    with pytest.raises(ValueError, match="q must be"):
        percentile_band(e, q=0)


def test_non_finite_predictions_are_infinitely_wrong():
    sc = fit_minmax(TRAIN)
    pred = PRED.copy()
    pred[0, 2, 1] = np.nan    # t = 2
    pred[1, 3, 0] = np.inf    # t = 3
    pred[1, 1, 2] = 1e200     # t = 1: overflows when squared
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        err = per_trajectory_errors(pred, TRUTH, sc)
        mse = per_step_mse(pred, TRUTH, sc)
    assert np.isposinf(err[0, 1]) and np.isposinf(err[1, 2]) and np.isposinf(err[1, 0])
    assert err[0, 0] == 1.0 and err[0, 2] == 1.0 and err[1, 1] == 1.0
    assert np.isposinf(mse).all()
    assert np.isposinf(summarise(mse)["mean"]) and np.isposinf(summarise(mse)["sum"])
    lo, hi = percentile_band(np.array([[1.0], [2.0], [np.inf]]), q=66)
    assert np.isfinite(lo[0]) and np.isposinf(hi[0])
    assert np.isposinf(percentile_band(np.full((3, 2), np.inf))[0]).all()


def test_per_dimension_errors_split_eq21_and_mark_only_the_spoiled_dimension():
    sc = fit_minmax(TRAIN)
    per_dim = per_dimension_errors(PRED, TRUTH, sc)
    assert per_dim.shape == (2, 3, 4)
    np.testing.assert_allclose(per_dim[0, 2], [0.25, 0.25, 0.25, 0.25])   # trajectory 0, t = 3: (.5, .5, .5, .5)^2
    np.testing.assert_allclose(per_dim[1, 2], [0, 0, 0, 1])
    np.testing.assert_allclose(per_dim.sum(axis=-1), HAND_ERRORS)
    pred = PRED.copy()
    pred[0, 2, 1] = np.nan
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        spoiled = per_dimension_errors(pred, TRUTH, sc)
    assert np.isposinf(spoiled[0, 1, 1]) and np.isfinite(np.delete(spoiled[0, 1], 1)).all()


def test_metric_input_errors():
    sc = fit_minmax(TRAIN)
    with pytest.raises(ValueError, match="same shape"):
        per_step_mse(PRED[:, :3], TRUTH, sc)
    bad = TRUTH.copy()
    bad[0, 1, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        per_step_mse(PRED, bad, sc)
    with pytest.raises(ValueError, match="truth must be"):
        per_step_mse(PRED[..., :3], TRUTH[..., :3], sc)


def test_bootstrap_ci_contains_the_mean_is_seeded_and_agrees_with_scipy():
    values = np.array([0.011, 0.014, 0.009, 0.02, 0.012, 0.013])
    lo, hi = bootstrap_ci(values, n_boot=20_000, seed=1)
    assert lo < values.mean() < hi
    assert bootstrap_ci(values, n_boot=20_000, seed=1) == (lo, hi)
    assert bootstrap_ci(values, n_boot=20_000, seed=2) != (lo, hi)
    ref = scipy.stats.bootstrap((values,), np.mean, method="percentile", n_resamples=20_000,
                                rng=np.random.default_rng(5)).confidence_interval
    assert lo == pytest.approx(ref.low, rel=0.02) and hi == pytest.approx(ref.high, rel=0.02)
    lo90, hi90 = bootstrap_ci(values, n_boot=20_000, seed=1, level=0.9)
    assert lo <= lo90 and hi90 <= hi
    lo_inf, hi_inf = bootstrap_ci(np.array([1.0, 2.0, np.inf]), n_boot=2000, seed=0)
    assert np.isfinite(lo_inf) and np.isposinf(hi_inf)
    with pytest.raises(ValueError, match=">= 2 values"):
        bootstrap_ci([1.0])
