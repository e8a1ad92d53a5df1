"""Supervised windows for the lane surrogates of R2 chapter 3, and their min-max :class:`Scaler`.

A *window* is one simulation step ``t`` of one run: the ``n`` past poses of every robot
(steps ``t-n+1 .. t``) and the ``m`` future per-step deltas (steps ``t+1 .. t+m``). Scene structure is
kept: all ``N`` robots of a step stay together, in the run's robot order (robot index ``0..N-1``).

Conventions
-----------
- Poses ``(x, y, theta)``: m, m, rad (theta wrapped to ``[-pi, pi)``), last axis of size 3.
- Input features ``F = 4``: :data:`FEATURES` = ``x, y, cos(theta), sin(theta)``. **Choice**: R2 feeds
  ``x, y, theta``, but theta jumps by 2 pi where the robots cross ``theta = -pi`` (on the upper straight,
  heading pi, where every robot drives), which a min-max scaled input turns into a jump from 1 to 0;
  ``(cos, sin)`` is continuous and the heading is recovered with ``atan2``.
- Targets: per-step deltas ``dx, dy`` (m) and ``dtheta`` (rad, wrapped to ``[-pi, pi)``):
  ``target[s, i, k-1] = pose[t+k] - pose[t+k-1]`` for ``k = 1..m``.
- Shapes: ``history (S, N, n, F)``, ``past (S, N, n, 3)`` (the raw poses the history is made of),
  ``target (S, N, m, 3)``, ``future (S, N, m, 3)`` (true poses ``t+1..t+m``), ``run (S,)`` index of the
  run in the list given, ``step (S,)`` the step ``t`` (last past step). Samples are pooled run by run,
  in step order.

Scaling (R2 section 2.4): min-max to ``[0, 1]`` (R2's range, as in :func:`~reprolib.lane.dataset.minmax_scale`),
per feature, with bounds pooled over samples, robots and the ``n`` history slots (inputs: ``F``
bounds) or the ``m`` future slots (targets: 3 bounds), so a pose means the same wherever it sits in a
window and a closed-loop rollout can shift the history. Fit on the **training** windows only.
"""
from __future__ import annotations

import dataclasses
from typing import Mapping, Sequence

import numpy as np
import torch

from .track import wrap_angle

FEATURES = ("x", "y", "cos_theta", "sin_theta")
N_FEATURES = len(FEATURES)
DELTAS = ("dx", "dy", "dtheta")


def run_poses(run: Mapping) -> np.ndarray:
    """Poses ``(T, N, 3)`` (x, y, theta; float64) of a run from ``simulate`` / ``load_run``."""
    poses = np.stack([np.asarray(run[k], dtype=np.float64) for k in ("x", "y", "theta")], axis=-1)
    if poses.ndim != 3:
        raise ValueError(f"run x, y, theta must be (T, N), got {poses.shape[:-1]}")
    return poses


def pose_features(poses):
    """Input features ``(..., 4)`` = ``x, y, cos(theta), sin(theta)`` of poses ``(..., 3)`` (NumPy or torch,
    differentiable for torch)."""
    if isinstance(poses, torch.Tensor):
        th = poses[..., 2]
        return torch.stack([poses[..., 0], poses[..., 1], torch.cos(th), torch.sin(th)], dim=-1)
    poses = np.asarray(poses, dtype=np.float64)
    th = poses[..., 2]
    return np.stack([poses[..., 0], poses[..., 1], np.cos(th), np.sin(th)], axis=-1)


def features_to_poses(features):
    """Inverse of :func:`pose_features`: ``(..., 4) -> (..., 3)`` with ``theta = atan2(sin, cos)``."""
    if isinstance(features, torch.Tensor):
        return torch.stack([features[..., 0], features[..., 1],
                            torch.atan2(features[..., 3], features[..., 2])], dim=-1)
    f = np.asarray(features, dtype=np.float64)
    return np.stack([f[..., 0], f[..., 1], np.arctan2(f[..., 3], f[..., 2])], axis=-1)


def shift_history(past: torch.Tensor, delta: torch.Tensor) -> torch.Tensor:
    """Append ``last pose + delta`` to the raw pose history ``past (B, N, n, 3)`` and drop the oldest
    pose (torch, differentiable); ``delta (B, N, 3)`` in m, m, rad; the new theta is wrapped to ``[-pi, pi)``."""
    new = past[:, :, -1] + delta
    theta = torch.remainder(new[..., 2] + torch.pi, 2.0 * torch.pi) - torch.pi
    new = torch.cat([new[..., :2], theta[..., None]], dim=-1)
    return torch.cat([past[:, :, 1:], new[:, :, None]], dim=2)


def pose_deltas(a, b):
    """``b - a`` for poses ``(..., 3)`` with the angle difference wrapped to ``[-pi, pi)`` (NumPy)."""
    d = np.asarray(b, dtype=np.float64) - np.asarray(a, dtype=np.float64)
    d[..., 2] = wrap_angle(d[..., 2])
    return d


@dataclasses.dataclass(frozen=True, eq=False)
class Windows:
    """Windows of one or more runs; see the module docstring for shapes and units."""

    past: np.ndarray      # (S, N, n, 3) raw poses t-n+1..t
    target: np.ndarray    # (S, N, m, 3) deltas t+1..t+m (wrapped dtheta)
    future: np.ndarray    # (S, N, m, 3) raw poses t+1..t+m
    run: np.ndarray       # (S,) int64 index of the source run
    step: np.ndarray      # (S,) int64 last past step t

    def __post_init__(self):
        S = len(self.run)
        if self.past.ndim != 4 or self.past.shape[0] != S or self.past.shape[-1] != 3:
            raise ValueError(f"past must be (S={S}, N, n, 3), got {self.past.shape}")
        expect = (S, self.past.shape[1], self.target.shape[2], 3)
        if self.target.ndim != 4 or self.target.shape != expect or self.future.shape != expect:
            raise ValueError(f"target and future must be {expect}, got {self.target.shape}, {self.future.shape}")
        if self.step.shape != (S,):
            raise ValueError(f"step must be ({S},), got {self.step.shape}")

    @property
    def history(self) -> np.ndarray:
        """Input features ``(S, N, n, 4)`` (:func:`pose_features` of :attr:`past`), unscaled."""
        return pose_features(self.past)

    @property
    def n_samples(self) -> int:
        return len(self.run)

    @property
    def n_robots(self) -> int:
        return self.past.shape[1]

    @property
    def n_past(self) -> int:
        return self.past.shape[2]

    @property
    def n_future(self) -> int:
        return self.target.shape[2]

    def __len__(self) -> int:
        return self.n_samples

    def subset(self, index) -> "Windows":
        """The windows at ``index`` (int array, slice or boolean mask over samples)."""
        if isinstance(index, slice):
            index = np.arange(self.n_samples)[index]
        index = np.asarray(index)
        return Windows(past=self.past[index], target=self.target[index], future=self.future[index],
                       run=self.run[index], step=self.step[index])


def make_windows(runs: Mapping | Sequence[Mapping], n_past: int, n_future: int, stride: int = 1) -> Windows:
    """Every window of every run (steps ``t = n-1, n-1+stride, ... <= T-1-m``), pooled in run order.

    All runs must have the same robot count ``N`` and at least ``n_past + n_future`` steps.
    """
    for name, v, lo in (("n_past", n_past, 1), ("n_future", n_future, 1), ("stride", stride, 1)):
        if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= lo):
            raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
    runs = [runs] if isinstance(runs, Mapping) else list(runs)
    if not runs:
        raise ValueError("no runs given")
    parts, N = [], None
    for r, run in enumerate(runs):
        poses = run_poses(run)
        T, n_rob = poses.shape[:2]
        if N is None:
            N = n_rob
        elif n_rob != N:
            raise ValueError(f"run {r} has {n_rob} robots, run 0 has {N}: windows need one robot count")
        if T < n_past + n_future:
            raise ValueError(f"run {r} has {T} steps, fewer than n_past + n_future = {n_past + n_future}")
        steps = np.arange(n_past - 1, T - n_future, stride)
        # (S, n + m) step indices t-n+1 .. t+m, gathered at once
        idx = steps[:, None] + np.arange(-n_past + 1, n_future + 1)[None, :]
        seq = poses[idx].transpose(0, 2, 1, 3)                     # (S, N, n + m, 3)
        d = pose_deltas(seq[:, :, n_past - 1:-1], seq[:, :, n_past:])
        parts.append((seq[:, :, :n_past], d, seq[:, :, n_past:], np.full(len(steps), r), steps))
    cat = [np.concatenate([p[k] for p in parts]) for k in range(5)]
    return Windows(past=np.ascontiguousarray(cat[0]), target=cat[1], future=np.ascontiguousarray(cat[2]),
                   run=cat[3].astype(np.int64), step=cat[4].astype(np.int64))


def _as_bounds(lo, hi):
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    return lo, np.where(hi > lo, hi - lo, 1.0)


def _apply(a, lo, span, inverse: bool):
    if isinstance(a, torch.Tensor):
        lo = torch.as_tensor(lo, dtype=a.dtype, device=a.device)
        span = torch.as_tensor(span, dtype=a.dtype, device=a.device)
    else:
        a = np.asarray(a, dtype=np.float64)
    return a * span + lo if inverse else (a - lo) / span


@dataclasses.dataclass(frozen=True)
class Scaler:
    """Min-max scaling to ``[0, 1]`` of the 4 input features and the 3 target deltas (module docstring).

    Bounds are tuples of floats (immutable, hashable). A feature with ``hi == lo`` maps to 0 (span 1).
    ``transform_*`` / ``inverse_*`` accept NumPy arrays (float64 out) or torch tensors (same dtype out,
    differentiable), of any leading shape with the features last.
    """

    in_lo: tuple[float, ...]
    in_hi: tuple[float, ...]
    out_lo: tuple[float, ...]
    out_hi: tuple[float, ...]

    def __post_init__(self):
        for name, size in (("in_lo", N_FEATURES), ("in_hi", N_FEATURES), ("out_lo", 3), ("out_hi", 3)):
            v = tuple(float(x) for x in np.ravel(getattr(self, name)))
            if len(v) != size or not all(np.isfinite(v)):
                raise ValueError(f"Scaler.{name} must be {size} finite numbers, got {getattr(self, name)!r}")
            object.__setattr__(self, name, v)
        for lo, hi in (("in_lo", "in_hi"), ("out_lo", "out_hi")):
            if any(h < l for l, h in zip(getattr(self, lo), getattr(self, hi))):
                raise ValueError(f"Scaler.{hi} must be >= {lo}, got {getattr(self, lo)}, {getattr(self, hi)}")

    @classmethod
    def fit(cls, windows: Windows) -> "Scaler":
        """Bounds of ``windows`` (pass the training windows only)."""
        if windows.n_samples == 0:
            raise ValueError("cannot fit a Scaler on 0 windows")
        h = windows.history.reshape(-1, N_FEATURES)
        t = windows.target.reshape(-1, 3)
        if not (np.all(np.isfinite(h)) and np.all(np.isfinite(t))):
            raise ValueError("cannot fit a Scaler on non-finite windows")
        return cls(in_lo=h.min(0), in_hi=h.max(0), out_lo=t.min(0), out_hi=t.max(0))

    @classmethod
    def identity(cls) -> "Scaler":
        """Bounds ``[0, 1]`` everywhere: no scaling (for tests and unscaled data)."""
        return cls(in_lo=(0.0,) * N_FEATURES, in_hi=(1.0,) * N_FEATURES, out_lo=(0.0,) * 3, out_hi=(1.0,) * 3)

    @property
    def in_span(self) -> np.ndarray:
        return _as_bounds(self.in_lo, self.in_hi)[1]

    @property
    def out_span(self) -> np.ndarray:
        return _as_bounds(self.out_lo, self.out_hi)[1]

    def transform_history(self, features):
        """Scale input features ``(..., 4)``."""
        return _apply(features, *_as_bounds(self.in_lo, self.in_hi), inverse=False)

    def inverse_history(self, scaled):
        """Unscale input features ``(..., 4)``."""
        return _apply(scaled, *_as_bounds(self.in_lo, self.in_hi), inverse=True)

    def transform_targets(self, deltas):
        """Scale deltas ``(..., 3)``."""
        return _apply(deltas, *_as_bounds(self.out_lo, self.out_hi), inverse=False)

    def inverse_targets(self, scaled):
        """Unscale deltas ``(..., 3)`` back to m, m, rad (R2's post-processing)."""
        return _apply(scaled, *_as_bounds(self.out_lo, self.out_hi), inverse=True)

    def transform(self, windows: Windows) -> tuple[np.ndarray, np.ndarray]:
        """Scaled ``(history (S, N, n, 4), target (S, N, m, 3))`` of ``windows`` (float64)."""
        return self.transform_history(windows.history), self.transform_targets(windows.target)
