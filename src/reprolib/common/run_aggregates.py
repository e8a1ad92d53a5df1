"""rliable-style aggregates over R3's training runs (Agarwal et al. 2021, "Deep RL at the edge of the
statistical precipice"): interquartile mean and stratified-bootstrap percentile confidence intervals.

Conventions (rliable's definitions, followed exactly)
-----------------------------------------------------
- Scores are a ``(n_runs, n_tasks)`` matrix; a 1-D array is one task (its runs).
- IQM = ``scipy.stats.trim_mean(scores.ravel(), proportiontocut=0.25)`` over all runs x tasks
  (rliable ``metrics.aggregate_iqm``). trim_mean cuts ``int(0.25 * n)`` values from each end, so
  with fewer than 4 values nothing is cut and the IQM is the plain mean.
- Stratified bootstrap (rliable ``StratifiedBootstrap``, ``task_bootstrap=False``): each replicate
  resamples, independently for each task (column), ``n_runs`` run indices with replacement.
- CI is the percentile interval (``method='percentile'``): the ``(1-c)/2`` and ``(1+c)/2`` quantiles
  of the replicates' statistic (numpy's linear interpolation); the point is the statistic of the data.
- Every random draw comes from ``numpy.random.default_rng(seed)``: the same seed gives identical output.

Why hand-written
----------------
rliable 1.2.0 requires ``arch<8``; arch 7.x does not import with pandas 3
(``deprecate_kwarg() missing 1 required positional argument``), and arch 8 removed the
``random_state`` argument that rliable passes to its StratifiedBootstrap, so a seeded bootstrap
through rliable is impossible here.
"""
from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

AGGREGATE_KEYS = ("n_runs", "n_healthy", "iqm_all", "iqm_all_low", "iqm_all_high", "iqm_healthy",
                  "iqm_healthy_low", "iqm_healthy_high", "success_rate", "success_low", "success_high",
                  "mean_all", "mean_healthy")

def _check_scores(scores, name: str = "scores") -> np.ndarray:
    x = np.asarray(scores, dtype=float)
    if x.ndim not in (1, 2):
        raise ValueError(f"{name} must be 1-D (runs) or 2-D (runs x tasks), got shape {x.shape}")
    if x.size == 0:
        raise ValueError(f"{name} is empty")
    if np.isnan(x).any():
        raise ValueError(f"{name} contains {int(np.isnan(x).sum())} NaN values")
    return x


def iqm(scores) -> float:
    """Interquartile mean over all runs x tasks (25 % trimmed from each end; < 4 values: plain mean)."""
    import scipy.stats  # here, not at the top: ~0.5 s that the executor's workers, which never call it, skip

    return float(scipy.stats.trim_mean(_check_scores(scores).ravel(), proportiontocut=0.25))


def stratified_bootstrap_ci(scores, statistic: Callable[[np.ndarray], float], reps: int = 2000,
                            confidence: float = 0.95, seed: int = 0) -> tuple[float, float, float]:
    """(point, low, high): ``statistic`` of the data and its stratified-bootstrap percentile CI.

    ``scores`` is 1-D (one task: runs) or 2-D (runs x tasks, runs resampled within each column);
    ``statistic`` maps an array of the same shape to a float. A single run gives low == high == point.
    """
    x = _check_scores(scores)
    if int(reps) != reps or reps < 1:
        raise ValueError(f"reps must be an integer >= 1, got {reps}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in the open interval (0, 1), got {confidence}")
    point = float(statistic(x))
    m = x.reshape(x.shape[0], -1)
    n_runs, n_tasks = m.shape
    idx = np.random.default_rng(seed).integers(0, n_runs, size=(int(reps), n_runs, n_tasks))
    cols = np.arange(n_tasks)
    stats = np.array([float(statistic(m[i, cols].reshape(x.shape))) for i in idx])
    low, high = np.percentile(stats, [100 * (1 - confidence) / 2, 100 * (1 + confidence) / 2])
    return point, float(low), float(high)


def _check_mask(values, name: str, n: int) -> np.ndarray:
    x = np.asarray(values)
    if x.shape != (n,) or x.dtype.kind != "b":
        raise ValueError(f"{name} must be a boolean array of shape ({n},), got {x.dtype} {x.shape}")
    return x


def aggregate(scores_all, healthy_mask, success, reps: int = 2000, seed: int = 0) -> dict:
    """IQM (all and healthy runs), success rate and means of one group, with 95 % bootstrap CIs.

    All inputs are 1-D over runs; ``healthy_mask`` and ``success`` are boolean. Healthy keys are NaN
    when no run is healthy. Every bootstrap uses ``seed``.
    """
    scores = _check_scores(scores_all, "scores_all")
    if scores.ndim != 1:
        raise ValueError(f"scores_all must be 1-D over runs, got shape {scores.shape}")
    healthy = _check_mask(healthy_mask, "healthy_mask", scores.size)
    ok = _check_mask(success, "success", scores.size).astype(float)
    out = {"n_runs": int(scores.size), "n_healthy": int(healthy.sum())}
    for key, sub in (("iqm_all", scores), ("iqm_healthy", scores[healthy])):
        point, low, high = (stratified_bootstrap_ci(sub, iqm, reps, seed=seed) if sub.size
                            else (np.nan, np.nan, np.nan))
        out.update({key: point, f"{key}_low": low, f"{key}_high": high})
    out["success_rate"], out["success_low"], out["success_high"] = stratified_bootstrap_ci(
        ok, np.mean, reps, seed=seed)
    out["mean_all"] = float(scores.mean())
    out["mean_healthy"] = float(scores[healthy].mean()) if healthy.any() else np.nan
    return out


def aggregate_table(runs: pd.DataFrame, by: list[str], score: str, healthy: str, success: str,
                    reps: int = 2000, seed: int = 0) -> pd.DataFrame:
    """One row per group of ``by`` (first-appearance order): the ``by`` columns, then :func:`aggregate`'s keys.

    ``healthy`` and ``success`` must be boolean columns; each group uses the same ``seed``.
    """
    by = list(by)
    missing = [c for c in [*by, score, healthy, success] if c not in runs.columns]
    if missing:
        raise ValueError(f"runs is missing columns {missing}")
    for c in (healthy, success):
        if not pd.api.types.is_bool_dtype(runs[c]):
            raise ValueError(f"column {c!r} must be boolean, got {runs[c].dtype}")
    rows = []
    for key, g in runs.groupby(by, sort=False, dropna=False):
        rows.append({**dict(zip(by, key)), **aggregate(
            g[score].to_numpy(dtype=float), g[healthy].to_numpy(dtype=bool),
            g[success].to_numpy(dtype=bool), reps=reps, seed=seed)})
    return pd.DataFrame(rows, columns=[*by, *AGGREGATE_KEYS])
