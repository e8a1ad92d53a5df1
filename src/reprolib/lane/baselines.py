"""Kinematic baselines of the lane surrogates: what a learned surrogate has to beat without learning anything.

Each baseline extrapolates every robot's poses ``[x, y, theta]`` (m, m, rad) from its last one or two poses:

- ``"stand still"`` (:func:`stand_still`): every future pose is the last pose (needs 1 past pose).
- ``"constant velocity"`` (:func:`constant_velocity`): the last world-frame delta (pose ``t-1 -> t``, ``dtheta``
  wrapped) repeated: a straight line at the last speed, the heading turning at the last rate (needs 2).
- ``"constant turn rate"`` (:func:`constant_turn_rate`, CTRV: constant speed and turn rate): the last
  displacement (chord ``xy_t - xy_{t-1}``) rotated by the last heading change ``dtheta`` at every step, the
  heading advanced by ``dtheta``: speed ``|dxy|`` per step and yaw rate ``dtheta`` per step kept. This chord
  form of CTRV is exact on a circle driven at constant speed and turn rate and needs no assumption that the
  heading is tangent to the path; with ``dtheta = 0`` it is constant velocity (needs 2).

Every extrapolator is pure and vectorised: ``past (..., n, 3)`` (time on the second-to-last axis, oldest first)
in, the next ``n_steps`` poses ``(..., n_steps, 3)`` (theta wrapped to ``[-pi, pi)``) out, float64.

Layouts as in :mod:`reprolib.lane.rollout`: :func:`baseline_open_loop` gives ``(S, N, m, 3)`` from windows (or
their ``past (S, N, n, 3)``) like :func:`~reprolib.lane.rollout.open_loop`; :func:`baseline_closed_loop` gives
``(B, n_steps+1, N, 3)`` from initial histories ``(B, N, n, 3)``, slot 0 being the last initial pose, like
:func:`~reprolib.lane.rollout.closed_loop` (a baseline's own predictions fed back are its extrapolation).
:func:`padded_history` gathers the 2-pose histories a model with ``n_past = 1`` does not carry.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .track import wrap_angle
from .windows import Windows, pose_deltas, run_poses


def _check(past, n_steps, min_past: int, name: str = "past") -> np.ndarray:
    past = np.asarray(past, dtype=np.float64)
    if past.ndim < 2 or past.shape[-1] != 3 or past.shape[-2] < min_past:
        raise ValueError(f"{name} must be poses (..., n_past >= {min_past}, 3) with time on axis -2, "
                         f"got shape {past.shape}")
    if not (isinstance(n_steps, (int, np.integer)) and not isinstance(n_steps, bool) and n_steps >= 0):
        raise ValueError(f"n_steps must be an integer >= 0, got {n_steps!r}")
    return past


def _last_delta(past) -> tuple[np.ndarray, np.ndarray]:
    """The last pose ``(..., 3)`` and the last per-step delta ``(..., 3)`` (m, m, rad wrapped)."""
    return past[..., -1, :], pose_deltas(past[..., -2, :], past[..., -1, :])


def stand_still(past, n_steps: int) -> np.ndarray:
    """The last pose of ``past (..., n >= 1, 3)`` repeated: ``(..., n_steps, 3)``."""
    past = _check(past, n_steps, 1)
    out = np.repeat(past[..., -1:, :], int(n_steps), axis=-2)
    out[..., 2] = wrap_angle(out[..., 2])
    return out


def constant_velocity(past, n_steps: int) -> np.ndarray:
    """The last delta of ``past (..., n >= 2, 3)`` repeated: pose ``k`` = last + k delta, ``(..., n_steps, 3)``."""
    past = _check(past, n_steps, 2)
    last, d = _last_delta(past)
    k = np.arange(1, int(n_steps) + 1, dtype=np.float64)[:, None]
    out = last[..., None, :] + k * d[..., None, :]
    out[..., 2] = wrap_angle(out[..., 2])
    return out


def constant_turn_rate(past, n_steps: int) -> np.ndarray:
    """CTRV (module docstring) from the last two poses of ``past (..., n >= 2, 3)``: step ``k``'s displacement is
    the last one rotated by ``k dtheta``, the heading ``theta_t + k dtheta``; ``(..., n_steps, 3)``."""
    past = _check(past, n_steps, 2)
    last, d = _last_delta(past)
    k = np.arange(1, int(n_steps) + 1, dtype=np.float64)
    turn = d[..., 2, None] * k                                       # (..., m) rad
    c, s = np.cos(turn), np.sin(turn)
    dx, dy = d[..., 0, None], d[..., 1, None]
    out = np.empty(past.shape[:-2] + (int(n_steps), 3))
    out[..., 0] = last[..., 0, None] + np.cumsum(c * dx - s * dy, axis=-1)
    out[..., 1] = last[..., 1, None] + np.cumsum(s * dx + c * dy, axis=-1)
    out[..., 2] = wrap_angle(last[..., 2, None] + turn)
    return out


#: the baselines by name, in table order
BASELINES = {"stand still": stand_still, "constant velocity": constant_velocity, "constant turn rate": constant_turn_rate}
#: past poses each baseline needs
MIN_PAST = {"stand still": 1, "constant velocity": 2, "constant turn rate": 2}


def extrapolate(kind: str, past, n_steps: int) -> np.ndarray:
    """The next ``n_steps`` poses ``(..., n_steps, 3)`` of baseline ``kind`` (:data:`BASELINES`) from ``past (..., n, 3)``."""
    if kind not in BASELINES:
        raise ValueError(f"unknown baseline {kind!r}; allowed: {', '.join(map(repr, BASELINES))}")
    return BASELINES[kind](past, n_steps)


def baseline_open_loop(kind: str, windows: Windows | np.ndarray, n_future: int | None = None) -> np.ndarray:
    """Predicted future poses ``(S, N, m, 3)`` (m, m, rad wrapped) of every window from its true past, as
    :func:`reprolib.lane.rollout.open_loop`; ``windows`` is a :class:`Windows` (``m`` defaults to its
    ``n_future``) or its ``past (S, N, n, 3)`` (then ``n_future`` is required)."""
    if isinstance(windows, Windows):
        past, n_future = windows.past, windows.n_future if n_future is None else n_future
    else:
        past = np.asarray(windows, dtype=np.float64)
        if past.ndim != 4:
            raise ValueError(f"windows must be reprolib.lane.windows.Windows or past poses (S, N, n, 3), "
                             f"got shape {past.shape}")
        if n_future is None:
            raise ValueError("n_future is required when windows is an array of past poses")
    if not (isinstance(n_future, (int, np.integer)) and not isinstance(n_future, bool) and n_future >= 1):
        raise ValueError(f"n_future must be an integer >= 1, got {n_future!r}")
    return extrapolate(kind, past, int(n_future))


def baseline_closed_loop(kind: str, initial_history, n_steps: int) -> np.ndarray:
    """Poses ``(B, n_steps+1, N, 3)`` of baseline ``kind`` from raw initial histories ``(B, N, n, 3)``, slot 0 the
    last initial pose, as :func:`reprolib.lane.rollout.closed_loop`."""
    past = np.asarray(initial_history, dtype=np.float64)
    if past.ndim != 4 or past.shape[-1] != 3:
        raise ValueError(f"initial_history must be raw poses (B, N, n_past, 3), got shape {past.shape}")
    ahead = extrapolate(kind, past, n_steps)                         # (B, N, H, 3)
    return np.concatenate([past[:, :, -1:], ahead], axis=2).transpose(0, 2, 1, 3)


def padded_history(runs: Mapping | Sequence[Mapping], run, step, n_past: int = 2) -> np.ndarray:
    """Raw pose histories ``(S, N, n_past, 3)`` of steps ``step[s] - n_past + 1 .. step[s]`` of ``runs[run[s]]``;
    steps before 0 take step 0's pose (the robots start at rest, so that is their true past). ``run`` and
    ``step`` are int arrays ``(S,)`` (e.g. a :class:`Windows`' ``run`` and ``step``)."""
    runs = [runs] if isinstance(runs, Mapping) else list(runs)
    run, step = np.atleast_1d(np.asarray(run)), np.atleast_1d(np.asarray(step))
    if not (np.issubdtype(run.dtype, np.integer) and np.issubdtype(step.dtype, np.integer)) or run.ndim != 1 \
            or run.shape != step.shape:
        raise ValueError(f"run and step must be int arrays of one shape (S,), got {run.dtype} {run.shape}, "
                         f"{step.dtype} {step.shape}")
    if not (isinstance(n_past, (int, np.integer)) and n_past >= 1):
        raise ValueError(f"n_past must be an integer >= 1, got {n_past!r}")
    if run.size and (run.min() < 0 or run.max() >= len(runs)):
        raise ValueError(f"run indices must be in 0..{len(runs) - 1}, got {np.unique(run)}")
    out = None
    for r in np.unique(run):
        poses = run_poses(runs[r])
        sel = run == r
        if step[sel].min() < 0 or step[sel].max() >= len(poses):
            raise ValueError(f"steps of run {r} must be in 0..{len(poses) - 1}, got {step[sel].min()}..{step[sel].max()}")
        if out is None:
            out = np.empty((len(run), poses.shape[1], n_past, 3))
        elif poses.shape[1] != out.shape[1]:
            raise ValueError(f"run {r} has {poses.shape[1]} robots, the others {out.shape[1]}")
        idx = np.clip(step[sel, None] + np.arange(-n_past + 1, 1)[None, :], 0, None)   # (S_r, n)
        out[sel] = poses[idx].transpose(0, 2, 1, 3)
    if out is None:
        raise ValueError("no run and step given")
    return out
