"""R1's prediction-accuracy metrics (section 5.2.2, eq. 21) and seed-level summaries.

Conventions
-----------
- Trajectories are ``(n, T+1, S)`` with s_0 in slot 0 (any state dimension S >= 1, taken from the data
  and the scaler: 4 on the cartpole, 21 on the reacher); errors and MSEs cover t = 1..T, shape ``(T,)``.
- States are min-max normalised to [0, 1] per state dimension with the TRAINING set's min and max
  (:func:`fit_minmax`); the same scaler normalises prediction and ground truth of any split, so test
  states may fall outside [0, 1].
- Eq. 21: ``MSE_t = (1/N) sum_i ||s_gt,i,t - s_pred,i,t||^2``: the squared norm SUMS the S normalised
  dimensions, the mean runs over the N trajectories only.
- A non-finite prediction (inf or NaN, e.g. a diverged one-step rollout) is an infinitely wrong
  prediction: its error is +inf, so means and sums become inf instead of NaN. Non-finite ground
  truth is an error.
- Whether R1's tables give the mean or the sum of ``MSE_t`` over the 250 steps is not stated
  (section 6.2 speaks of "MSEs summed across the 250 time steps"); :func:`summarise` returns both.
"""
from __future__ import annotations

import numpy as np

from ..models.normalize import MinMaxScaler

#: The cartpole's state dimension (kept for the cartpole studies' per-dimension readings); the metrics
#: below take S from the data and the scaler.
STATE_DIM = 4


def fit_minmax(train_states) -> MinMaxScaler:
    """[0, 1] min-max scaler per state dimension over all training trajectories and steps ``(..., S)``."""
    return MinMaxScaler((0.0, 1.0)).fit(train_states)


def _check_pair(pred, truth, scaler) -> tuple[np.ndarray, np.ndarray]:
    pred, truth = np.asarray(pred, dtype=float), np.asarray(truth, dtype=float)
    S = getattr(scaler, "n_features", None)
    if truth.ndim != 3 or truth.shape[1] < 2 or truth.shape[2] < 1 or (S is not None and truth.shape[2] != S):
        raise ValueError(f"truth must be (n, T+1 >= 2, {'S >= 1' if S is None else f'S={S}'} as the scaler), "
                         f"got {truth.shape}")
    if pred.shape != truth.shape:
        raise ValueError(f"pred {pred.shape} and truth {truth.shape} must have the same shape")
    if not np.isfinite(truth).all():
        raise ValueError(f"truth has {int((~np.isfinite(truth)).sum())} non-finite values")
    return pred, truth


def per_dimension_errors(pred, truth, scaler: MinMaxScaler) -> np.ndarray:
    """``(scaler(truth_t) - scaler(pred_t))^2`` per trajectory, t = 1..T and state dimension: ``(n, T, S)``
    (a non-finite prediction gives +inf in the dimensions it spoils)."""
    pred, truth = _check_pair(pred, truth, scaler)
    with np.errstate(all="ignore"):
        err = (scaler.transform(truth[:, 1:]) - scaler.transform(pred[:, 1:])) ** 2
    return np.where(np.isfinite(err), err, np.inf)


def per_trajectory_errors(pred, truth, scaler: MinMaxScaler) -> np.ndarray:
    """``||scaler(truth_t) - scaler(pred_t)||^2`` for each trajectory and t = 1..T: ``(n, T)``."""
    return per_dimension_errors(pred, truth, scaler).sum(axis=-1)


def per_step_mse(pred, truth, scaler: MinMaxScaler) -> np.ndarray:
    """Eq. 21: mean over trajectories of the squared normalised error, ``(T,)`` for t = 1..T."""
    return per_trajectory_errors(pred, truth, scaler).mean(axis=0)


def zeros_baseline(truth, scaler: MinMaxScaler) -> np.ndarray:
    """Eq. 21 for R1's "naive prediction of all 0s", ``(T,)``.

    The prediction is the RAW zero state (on the cartpole the upright equilibrium: "nothing moves"),
    normalised with the training scaler like any prediction -- not zeros in normalised space, which would mean
    predicting every dimension's training minimum.
    """
    truth = np.asarray(truth, dtype=float)
    return per_step_mse(np.zeros_like(truth), truth, scaler)


def _percentile(x: np.ndarray, p: float) -> np.ndarray:
    """Linear-interpolation percentile over axis 0 (NumPy's default) that is +inf-safe."""
    xs = np.sort(x, axis=0)
    h = (xs.shape[0] - 1) * p / 100.0
    lo, frac = int(np.floor(h)), h - np.floor(h)
    a, b = xs[lo], xs[min(lo + 1, xs.shape[0] - 1)]
    if frac == 0:
        return a.copy()
    with np.errstate(invalid="ignore"):
        v = a + frac * (b - a)
    v = np.where(np.isinf(b), b, np.where(np.isinf(a), a, v))    # one infinite end wins
    return np.where(np.isinf(a) & np.isinf(b) & (a != b), np.nan, np.where(a == b, a, v))


def percentile_band(errors, q: float = 66.0) -> tuple[np.ndarray, np.ndarray]:
    """Central ``q`` % band of per-trajectory errors at each step: ``(lower, upper)``, each ``(T,)``.

    R1's "66th percentile of errors amongst all trajectories" is read as the central 66 % of the
    trajectories: percentiles ``50 - q/2`` and ``50 + q/2`` (the 17th and 83rd for q = 66) of the
    ``(n, T)`` errors of :func:`per_trajectory_errors` over n, linearly interpolated as
    ``np.percentile``; +inf errors stay +inf.
    """
    e = np.asarray(errors, dtype=float)
    if e.ndim != 2 or e.shape[0] < 1:
        raise ValueError(f"errors must be (n >= 1, T), got {e.shape}")
    if np.isnan(e).any():
        raise ValueError("errors contain NaN; per_trajectory_errors maps non-finite errors to +inf")
    if not 0 < q <= 100:
        raise ValueError(f"q must be in (0, 100], got {q}")
    return _percentile(e, 50 - q / 2), _percentile(e, 50 + q / 2)


def summarise(mse_t) -> dict[str, float]:
    """``{"mean": ..., "sum": ...}`` of a per-step MSE ``(T,)`` over its T steps (inf propagates)."""
    m = np.asarray(mse_t, dtype=float)
    if m.ndim != 1 or m.size == 0:
        raise ValueError(f"mse_t must be a non-empty (T,) vector, got shape {m.shape}")
    return {"mean": float(m.mean()), "sum": float(m.sum())}


def bootstrap_ci(values, n_boot: int = 10_000, seed: int = 0, level: float = 0.95) -> tuple[float, float]:
    """Percentile-bootstrap ``level`` CI of the mean of ``values`` (e.g. one summary per seed).

    Resamples ``values`` with replacement ``n_boot`` times (``np.random.default_rng(seed)``) and
    takes the ``(1 -/+ level) / 2`` percentiles of the resampled means -- scipy.stats.bootstrap's
    ``method="percentile"``, written out so that +inf values give an honest +inf bound instead of NaN.
    """
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size < 2:
        raise ValueError(f"bootstrap_ci needs >= 2 values, got {v.size}")
    if np.isnan(v).any():
        raise ValueError("values contain NaN")
    if n_boot < 1 or not 0 < level < 1:
        raise ValueError(f"need n_boot >= 1 and 0 < level < 1, got n_boot={n_boot}, level={level}")
    rng = np.random.default_rng(seed)
    means = v[rng.integers(0, v.size, size=(n_boot, v.size))].mean(axis=1)
    alpha = (1 - level) / 2
    return float(_percentile(means[:, None], 100 * alpha)[0]), float(_percentile(means[:, None], 100 * (1 - alpha))[0])
