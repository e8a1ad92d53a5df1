"""Closed-loop metrics that separate a surrogate's two failures: along-track phase drift (a robot a little too fast
or slow, still in its lane) and leaving the lane. ADE / FDE, lane accuracy and heading error stay in
:mod:`reprolib.lane.rollout`.

All lengths in m, speeds in m/s, on world poses ``(..., 3)`` (``x, y, theta``; ``(..., 2)`` where the heading is
not used) placed on the :class:`~reprolib.lane.track.Track` with its track coordinates ``(s, d)``
(``Track.frenet``: ``s`` the reference-line arc length, ``d`` the lateral offset, positive to the left):

- :func:`lateral_offset`: signed ``d`` minus the centre ``d_k`` of the nearest lane ``k`` (m, + left); beyond the
  outer lanes it keeps growing (the nearest lane is clipped to the existing ones).
- :func:`off_track`: ``|d|`` beyond the track's outer edges (``n_lanes * lane_width / 2`` from the reference
  line; 0.3 m for the default track) or the pose not finite.
- :func:`lateral_error`: ``d_pred - d_true`` (m, + left of the truth): the sideways part of the position error.
- :func:`phase_error`: the signed arc length (m) along the centre line of the *true* pose's lane from the true
  pose's foot to the prediction's (+: the prediction is ahead in the driving direction), wrapped to
  ``[-L/2, L/2)`` of that line's length ``L``: the along-track part of the position error.
- :func:`speeds`: per-step speed ``|xy_t - xy_{t-1}| / dt`` (m/s) along a time axis.
- :func:`near_collision_pairs`: per scene and step, the pairs of robots (axis -2) whose positions are closer
  than ``diameter`` (default :data:`ROBOT_DIAMETER`, twice the simulator's bounding-circle radius
  ``ROBOT_RADIUS``, 0.152 m: two bounding circles overlap).
- Lane keeping (the predicted lane equals the simulator's at the same time) is
  :func:`reprolib.lane.rollout.lane_accuracy`.
- :func:`closed_loop_metrics`: all of them summarised over a closed loop ``(B, T, N, 3)``.

Non-finite poses give NaN in the element-wise functions (the summaries then turn NaN or inf, as ADE does),
count as off the track, and take part in no near-collision.
"""
from __future__ import annotations

import numpy as np

from .simulator import ROBOT_RADIUS
from .track import Track

ROBOT_DIAMETER = 2.0 * ROBOT_RADIUS     # m, diameter of a robot's bounding circle about its axle midpoint


def _poses(poses, name: str = "poses") -> np.ndarray:
    poses = np.asarray(poses, dtype=np.float64)
    if poses.ndim < 1 or poses.shape[-1] not in (2, 3):
        raise ValueError(f"{name} must be poses (..., 3) or positions (..., 2), got shape {poses.shape}")
    return poses


def _pair(pred, true) -> tuple[np.ndarray, np.ndarray]:
    pred, true = _poses(pred, "pred"), _poses(true, "true")
    if pred.shape != true.shape:
        raise ValueError(f"pred and true must have one shape (..., 3) or (..., 2), got {pred.shape}, {true.shape}")
    return pred, true


def _frenet(poses, track: Track) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(s, d, finite)`` of poses; ``s, d`` NaN where the position is not finite."""
    ok = np.isfinite(poses[..., 0]) & np.isfinite(poses[..., 1])
    s, d = track.frenet(np.where(ok, poses[..., 0], 0.0), np.where(ok, poses[..., 1], 0.0))
    return np.where(ok, s, np.nan), np.where(ok, d, np.nan), ok


def lateral_offset(poses, track: Track) -> np.ndarray:
    """Signed offset (m, + left) of every pose from the centre line of its nearest lane, ``(...)``; NaN where not finite."""
    _, d, ok = _frenet(_poses(poses), track)
    centre = track.lane_offsets[track.lane_of(np.where(ok, d, 0.0))]
    return d - centre


def off_track(poses, track: Track) -> np.ndarray:
    """True where a pose lies beyond the track's outer edges (``|d| > n_lanes * lane_width / 2``) or is not finite."""
    _, d, ok = _frenet(_poses(poses), track)
    edge = 0.5 * track.n_lanes * track.lane_width
    return ~ok | (np.abs(np.where(ok, d, 0.0)) > edge)


def lateral_error(pred, true, track: Track) -> np.ndarray:
    """``d_pred - d_true`` (m, + left of the truth) of every pose pair, ``(...)``."""
    pred, true = _pair(pred, true)
    return _frenet(pred, track)[1] - _frenet(true, track)[1]


def phase_error(pred, true, track: Track) -> np.ndarray:
    """Signed along-track error (m, + ahead) of every pose pair, ``(...)``, along the centre line of the true pose's
    nearest lane, wrapped to half that line's length (module docstring)."""
    pred, true = _pair(pred, true)
    s_p, _, _ = _frenet(pred, track)
    s_t, d_t, ok_t = _frenet(true, track)
    d_k = track.lane_offsets[track.lane_of(np.where(ok_t, d_t, 0.0))]
    length = track.lane_length(d_k)
    with np.errstate(invalid="ignore"):
        diff = track.lane_arclength(s_p, d_k) - track.lane_arclength(s_t, d_k)
        return np.mod(diff + 0.5 * length, length) - 0.5 * length


def speeds(poses, dt: float, time_axis: int = 1) -> np.ndarray:
    """Per-step speeds (m/s) ``|xy_t - xy_{t-1}| / dt`` along ``time_axis`` (one fewer entry on it than ``poses``)."""
    poses = _poses(poses)
    if not -poses.ndim + 1 <= time_axis < poses.ndim - 1:
        raise ValueError(f"time_axis must be a pose axis in 0..{poses.ndim - 2}, got {time_axis}")
    if not dt > 0:
        raise ValueError(f"dt must be > 0 s, got {dt}")
    d = np.diff(poses[..., :2], axis=time_axis)
    return np.hypot(d[..., 0], d[..., 1]) / dt


def near_collision_pairs(poses, diameter: float = ROBOT_DIAMETER) -> np.ndarray:
    """Number of robot pairs (robots on axis -2) closer than ``diameter`` (m, centre to centre), ``(...)`` int64."""
    poses = _poses(poses)
    if poses.ndim < 2:
        raise ValueError(f"poses must be (..., N robots, 3), got shape {poses.shape}")
    if not diameter > 0:
        raise ValueError(f"diameter must be > 0 m, got {diameter}")
    i, j = np.triu_indices(poses.shape[-2], 1)
    with np.errstate(invalid="ignore"):
        dist = np.hypot(poses[..., i, 0] - poses[..., j, 0], poses[..., i, 1] - poses[..., j, 1])
        return np.sum(dist < diameter, axis=-1)


def closed_loop_metrics(pred, true, track: Track, dt: float) -> dict:
    """Summaries over steps ``1..T-1`` of closed-loop poses ``pred, true (B, T, N, 3)`` (slot 0 the start, as in
    :func:`reprolib.lane.rollout.closed_loop`):

    - ``lateral_offset_m``: mean ``|offset|`` of the predictions from their nearest lane centre (m),
    - ``lateral_err_m``: mean ``|d_pred - d_true|`` (m),
    - ``off_track_share``: share of robot-steps off the track (non-finite included),
    - ``near_collision_pairs``: mean number of robot pairs closer than :data:`ROBOT_DIAMETER` per scene and step,
    - ``speed_err_mps``: mean ``|v_pred - v_true|`` of the per-step speeds (m/s),
    - ``phase_err_m``: mean signed phase error (m, + the predictions run ahead), ``abs_phase_err_m`` its mean
      absolute value (m)."""
    pred, true = _pair(pred, true)
    if pred.ndim != 4 or pred.shape[1] < 2:
        raise ValueError(f"pred and true must be closed loops (B, T >= 2, N, 3), got shape {pred.shape}")
    p, t = pred[:, 1:], true[:, 1:]
    with np.errstate(all="ignore"):
        phase = phase_error(p, t, track)
        return {"lateral_offset_m": float(np.mean(np.abs(lateral_offset(p, track)))),
                "lateral_err_m": float(np.mean(np.abs(lateral_error(p, t, track)))),
                "off_track_share": float(np.mean(off_track(p, track))),
                "near_collision_pairs": float(np.mean(near_collision_pairs(p))),
                "speed_err_mps": float(np.mean(np.abs(speeds(pred, dt) - speeds(true, dt)))),
                "phase_err_m": float(np.mean(phase)), "abs_phase_err_m": float(np.mean(np.abs(phase)))}
