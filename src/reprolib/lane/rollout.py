"""Open- and closed-loop evaluation of the lane surrogates (R2 figures 3.1 / 3.2), metrics and timing.

- :func:`open_loop`: one prediction from the true history of every window: the ``m`` predicted poses
  ``(S, N, m, 3)`` (last true pose plus the cumulated predicted deltas), to compare with ``windows.future``.
- :func:`closed_loop`: from true initial histories ``(B, N, n, 3)``, the model's *first* predicted delta
  is added to the last pose and fed back, for all robots of all ``B`` scenes at once, ``n_steps`` times;
  poses are accumulated in float64 (the model computes in its own dtype). Returns ``(B, n_steps+1, N, 3)``,
  slot 0 being the last initial pose. Nothing is clipped: a diverging model yields inf/NaN poses.
- Metrics on poses ``(..., 3)`` (m, m, rad): :func:`ade` mean Euclidean position error, :func:`fde` the
  same at the last step of ``time_axis``, :func:`heading_error` mean ``|wrap(theta - theta_true)|``,
  :func:`lane_accuracy` the share of robot-steps whose lane (``Track.frenet`` + ``Track.lane_of``) is
  the true lane (non-finite poses count as wrong).
- :func:`time_closed_loop`: a closed loop with its wall seconds and the GNN graph-building seconds.
- :func:`reference`: true histories, poses and lanes of runs, laid out like :func:`closed_loop`'s output.
- :class:`OracleSurrogate`: the true deltas of one run behind the :class:`Surrogate` interface (tests).

Pose layouts: closed loop ``(B, T, N, 3)`` (time on axis 1); windows / open loop ``(S, N, m, 3)``
(time on axis 2): pass ``time_axis=2`` to :func:`fde` for those.
"""
from __future__ import annotations

import math
import time
from typing import Mapping, Sequence

import numba
import numpy as np
import torch

from .surrogates import Surrogate
from .track import Track, wrap_angle, wrap_scalar
from .windows import Scaler, Windows, pose_features, run_poses


def _as_past(model: Surrogate, initial_history) -> torch.Tensor:
    past = torch.as_tensor(np.asarray(initial_history, dtype=np.float64))
    if past.ndim != 4 or past.shape[2] != model.n_past or past.shape[3] != 3:
        raise ValueError(f"initial_history must be raw poses (B, N, n_past={model.n_past}, 3), got {tuple(past.shape)}")
    return past


def open_loop(model: Surrogate, windows: Windows, batch_size: int = 1024) -> np.ndarray:
    """Predicted future poses ``(S, N, m, 3)`` (m, m, rad wrapped) of every window from its true history."""
    if not isinstance(windows, Windows):
        raise TypeError(f"windows must be reprolib.lane.windows.Windows, got {type(windows).__name__}")
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    past = _as_past(model, windows.past)
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            d = torch.cat([model.predict_deltas(past[s:s + batch_size])
                           for s in range(0, len(past), batch_size)]).numpy()
    finally:
        model.train(was_training)
    poses = windows.past[:, :, -1:, :] + np.cumsum(d, axis=2)
    poses[..., 2] = wrap_angle(poses[..., 2])
    return poses


def closed_loop(model: Surrogate, initial_history, n_steps: int) -> np.ndarray:
    """Feed the model's first predicted delta back ``n_steps`` times (module docstring); raw initial
    poses ``(B, N, n, 3)`` in, poses ``(B, n_steps+1, N, 3)`` (float64) out.

    The same arithmetic as ``shift_history(past, model.predict_deltas(past)[:, :, 0])`` per step, written
    lean because this loop IS the surrogate's simulation time (Table 6.1): the scaled feature history is
    kept and shifted in place (only the new pose is featurised and scaled, by the compiled
    :func:`_feed_back`), and only ``model.forward`` runs in torch, under ``inference_mode``."""
    if not (isinstance(n_steps, (int, np.integer)) and n_steps >= 0):
        raise ValueError(f"n_steps must be an integer >= 0, got {n_steps!r}")
    past = _as_past(model, initial_history).numpy()
    B, N = past.shape[:2]
    sc = model.scaler
    in_lo, in_span = np.asarray(sc.in_lo), sc.in_span
    out_lo, out_span = np.asarray(sc.out_lo), sc.out_span
    dtype = torch.empty((), dtype=model.dtype).numpy().dtype
    hist = np.ascontiguousarray(((pose_features(past) - in_lo) / in_span).astype(dtype))   # (B, N, n, 4)
    hist_t = torch.from_numpy(hist)                       # shares memory with hist
    pose = past[:, :, -1].copy()                          # (B, N, 3) float64
    out = np.empty((B, int(n_steps) + 1, N, 3))
    out[:, 0] = pose
    was_training = model.training
    model.eval()
    try:
        with torch.inference_mode():
            for t in range(int(n_steps)):
                y = model(hist_t)[:, :, 0].numpy()        # scaled first delta (B, N, 3)
                _feed_back(y, pose, out[:, t + 1], hist, in_lo, in_span, out_lo, out_span)
    finally:
        model.train(was_training)
    return out


# Compiled because NumPy's ~10 small array ops per step cost a third of a closed loop's time (R2 Table 6.1's
# simulation time); no library has this update. The arithmetic is NumPy's, operation for operation (no fastmath).
@numba.njit(cache=True)
def _feed_back(y, pose, out, hist, in_lo, in_span, out_lo, out_span):  # pragma: no cover (compiled)
    """One feedback step in place, bit for bit the NumPy ``pose += y * out_span + out_lo`` (theta wrapped to
    [-pi, pi)), ``out[:] = pose``, the scaled history ``(B, N, n, 4)`` shifted by one step with the scaled features
    ``[x, y, cos theta, sin theta]`` of the new pose appended (cast to the history's dtype)."""
    B, N, n = hist.shape[0], hist.shape[1], hist.shape[2]
    for b in range(B):
        for r in range(N):
            for c in range(3):
                pose[b, r, c] += y[b, r, c] * out_span[c] + out_lo[c]
            theta = wrap_scalar(pose[b, r, 2])
            pose[b, r, 2] = theta
            for c in range(3):
                out[b, r, c] = pose[b, r, c]
            for j in range(n - 1):
                for c in range(4):
                    hist[b, r, j, c] = hist[b, r, j + 1, c]
            feat = (pose[b, r, 0], pose[b, r, 1], math.cos(theta), math.sin(theta))
            for c in range(4):
                hist[b, r, n - 1, c] = (feat[c] - in_lo[c]) / in_span[c]


def time_closed_loop(model: Surrogate, initial_history, n_steps: int) -> tuple[np.ndarray, dict]:
    """:func:`closed_loop` plus ``{"seconds": wall s, "graph_seconds": s building GNN graphs (0 for the
    others), "model_seconds": the rest, "steps": n_steps, "scenes": B}``; resets the graph timer."""
    model.reset_graph_timer()
    t0 = time.perf_counter()
    poses = closed_loop(model, initial_history, n_steps)
    seconds = time.perf_counter() - t0
    graph = float(model.graph_seconds)
    return poses, {"seconds": seconds, "graph_seconds": graph, "model_seconds": seconds - graph,
                   "steps": int(n_steps), "scenes": int(poses.shape[0])}


def reference(runs: Mapping | Sequence[Mapping], starts, n_past: int, n_steps: int) -> dict:
    """True data of scenes starting at step ``starts[b]`` (the last history step) of ``runs[b]`` (or of one
    run for all): ``history (B, N, n, 3)`` raw poses, ``poses (B, n_steps+1, N, 3)`` and
    ``lane (B, n_steps+1, N)`` (the run's ``lane``) of steps ``start .. start+n_steps``."""
    starts = np.atleast_1d(np.asarray(starts))
    if not np.issubdtype(starts.dtype, np.integer) or starts.ndim != 1:
        raise ValueError(f"starts must be integers, got {starts!r}")
    runs = [runs] * len(starts) if isinstance(runs, Mapping) else list(runs)
    if len(runs) != len(starts):
        raise ValueError(f"got {len(runs)} runs for {len(starts)} starts")
    hist, poses, lanes = [], [], []
    for run, s in zip(runs, starts):
        p = run_poses(run)
        if s < n_past - 1 or s + n_steps >= len(p):
            raise ValueError(f"start {s} needs steps {s - n_past + 1}..{s + n_steps}, the run has 0..{len(p) - 1}")
        hist.append(p[s - n_past + 1:s + 1].transpose(1, 0, 2))
        poses.append(p[s:s + n_steps + 1])
        lanes.append(np.asarray(run["lane"])[s:s + n_steps + 1].astype(np.int64))
    return {"history": np.stack(hist), "poses": np.stack(poses), "lane": np.stack(lanes)}


# -- metrics -----------------------------------------------------------------------------------------
def _pair(pred, true):
    pred, true = np.asarray(pred, dtype=np.float64), np.asarray(true, dtype=np.float64)
    if pred.shape != true.shape or pred.shape[-1] not in (2, 3):
        raise ValueError(f"pred and true must be equal shapes (..., 3) or (..., 2), got {pred.shape}, {true.shape}")
    return pred, true


def ade(pred, true) -> float:
    """Average displacement error (m): mean ``|xy_pred - xy_true|`` over every leading index."""
    pred, true = _pair(pred, true)
    return float(np.mean(np.hypot(pred[..., 0] - true[..., 0], pred[..., 1] - true[..., 1])))


def fde(pred, true, time_axis: int = 1) -> float:
    """Final displacement error (m): :func:`ade` at the last index of ``time_axis``."""
    pred, true = _pair(pred, true)
    if not -pred.ndim + 1 <= time_axis < pred.ndim - 1:
        raise ValueError(f"time_axis must be a pose axis in 0..{pred.ndim - 2}, got {time_axis}")
    return ade(np.take(pred, -1, axis=time_axis), np.take(true, -1, axis=time_axis))


def heading_error(pred, true) -> float:
    """Mean absolute wrapped heading error (rad)."""
    pred, true = _pair(pred, true)
    if pred.shape[-1] != 3:
        raise ValueError(f"heading_error needs poses (..., 3), got {pred.shape}")
    return float(np.mean(np.abs(wrap_angle(pred[..., 2] - true[..., 2]))))


def predicted_lanes(poses, track: Track) -> np.ndarray:
    """Lane of each pose ``(..., 2 or 3)`` (``Track.frenet`` + ``lane_of``); -1 where it is not finite."""
    poses = np.asarray(poses, dtype=np.float64)
    ok = np.isfinite(poses[..., 0]) & np.isfinite(poses[..., 1])
    x, y = np.where(ok, poses[..., 0], 0.0), np.where(ok, poses[..., 1], 0.0)
    _, d = track.frenet(x, y)
    return np.where(ok, track.lane_of(d), -1)


def lane_accuracy(pred, true_lane, track: Track) -> float:
    """Share of robot-steps whose predicted lane equals ``true_lane`` (int array of ``pred``'s leading shape)."""
    lanes = predicted_lanes(pred, track)
    true_lane = np.asarray(true_lane)
    if true_lane.shape != lanes.shape:
        raise ValueError(f"true_lane must have shape {lanes.shape}, got {true_lane.shape}")
    return float(np.mean(lanes == true_lane))


# -- oracle ------------------------------------------------------------------------------------------
class OracleSurrogate(Surrogate):
    """The true deltas of one ``run`` behind the surrogate interface (float64, no weights).

    ``forward`` finds, for every scene, the step ``t`` whose positions of all robots equal the scene's
    last history positions (largest robot distance below ``tol`` m, else ValueError) and returns the
    run's scaled deltas ``t+1 .. t+m``. Memory ``B * T * N``; meant for tests and sanity checks.
    """

    def __init__(self, run: Mapping, n_past: int, n_future: int, *, scaler: Scaler, tol: float = 1e-6):
        poses = run_poses(run)
        super().__init__(n_past, n_future, poses.shape[1], scaler, dtype=torch.float64)
        self.tol = float(tol)
        self.register_buffer("positions", torch.as_tensor(poses[..., :2]))                # (T, N, 2)
        d = poses[1:] - poses[:-1]
        d[..., 2] = wrap_angle(d[..., 2])
        self.register_buffer("deltas", torch.as_tensor(d))                                 # (T-1, N, 3)

    def forward(self, history):
        B, N = self.check_history(history)
        T = self.positions.shape[0]
        if N != self.positions.shape[1]:
            raise ValueError(f"the oracle's run has {self.positions.shape[1]} robots, got {N}")
        pos = self.last_positions(history.to(torch.float64))                                # (B, N, 2)
        dist = (pos[:, None] - self.positions[None]).norm(dim=-1).amax(dim=-1)               # (B, T)
        best, t = dist.min(dim=1)
        if not bool((best <= self.tol).all()):
            raise ValueError(f"oracle: {int((best > self.tol).sum())} scene(s) match no step of its run "
                             f"within {self.tol} m (closest {float(best.max()):.3g} m)")
        if int(t.max()) + self.n_future > T - 1:
            raise ValueError(f"oracle: step {int(t.max())} has fewer than m={self.n_future} future steps in its run")
        idx = t[:, None] + torch.arange(self.n_future)                                      # (B, m)
        return self.scaler.transform_targets(self.deltas[idx].transpose(1, 2))              # (B, N, m, 3)
