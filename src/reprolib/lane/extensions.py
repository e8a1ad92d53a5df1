"""Declared extensions of the lane surrogates beyond R2 (issue 13 item 3): rows *beside* the thesis's, never instead.

Why: one step ahead, R2's surrogates are 25-40x worse than repeating the last step (constant velocity,
:mod:`reprolib.lane.baselines`): from min-max scaled absolute poses a network barely sees the robot's velocity
(one 8 mm step is ~0.3 % of the scaled range), so it predicts the average motion at a position.

Choice (of the issue's two options): **targets as residuals over constant velocity**, because it makes constant
velocity the model's starting point and its floor: the output is the last world-frame delta (pose ``t-1 -> t``,
``dtheta`` wrapped) repeated for each of the ``m`` future steps, **plus** a learned correction; the network's last
layer is zero-initialised, so an untrained model *is* constant velocity, and training can only move it where the
data says so. The correction depends on the robot's own speed and turn rate only if the network sees them, so its
inputs are, besides the (min-max scaled) last pose ``x, y, cos, sin`` (where on the track: curvature, lane),
the ``n - 1`` pose differences of the history **in the robot frame** of the last pose (``dx`` along the
heading, ``dy`` to its left, ``dtheta``), each over one step's scale (below). The correction is predicted in
that robot frame as well (along-track speed change, lateral correction, turn) and rotated back. Needs
``n_past >= 2``.

- ``residual_mlp`` (:class:`ResidualMLPSurrogate`): per robot, ``4 + 3 (n-1) -> hidden -> hidden -> 3 m``,
  ReLU [128]; N-agnostic.
- ``knn_residual_mlp`` (:class:`KNNResidualMLPSurrogate`): the same plus the **relative positions of the
  ``k`` nearest robots** (:func:`knn_relative_positions`: ``x_j - x_i`` in robot ``i``'s frame at the last
  step, nearest first, over :data:`KNN_SCALE_M`) as ``2 k`` more inputs [k = 4]: the neighbour-aware variant,
  built on the residual one so that the two rows differ only by the neighbours. Needs ``k <= N - 1``.
  Distances come from ``torch.cdist`` and a stable sort (ties: lower robot index); ``torch_geometric``'s
  ``knn_graph`` needs ``pyg-lib``, which is not installed.

Scales: one step's motion ``s_xy = max(span(dx), span(dy)) / 2`` (m) and ``s_theta = span(dtheta) / 2`` (rad),
from the model's :class:`~reprolib.lane.windows.Scaler` (the training targets' min-max spans); the network's
output ``r`` gives the correction ``RESIDUAL_UNIT * r * s`` per component. Inputs and outputs follow the
:class:`~reprolib.lane.surrogates.Surrogate` interface (scaled history in, scaled deltas out), so training,
open and closed loop and the metrics are the thesis models'.
"""
from __future__ import annotations

import torch
from torch import nn

from .surrogates import Surrogate, _check_count

EXTENSIONS = ("residual_mlp", "knn_residual_mlp")
KNN_SCALE_M = 0.5          # m: relative neighbour positions are divided by this (about 2.5 lane widths)
RESIDUAL_UNIT = 0.1        # the network's correction, in units of one step's motion (s_xy, s_theta)
DEFAULT_K = 4


def _wrap(a: torch.Tensor) -> torch.Tensor:
    return torch.remainder(a + torch.pi, 2.0 * torch.pi) - torch.pi


def to_robot_frame(v: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
    """World-frame vectors ``v (..., 2)`` (m) in the frame of headings ``theta (...)`` (rad): x along the
    heading, y to its left (a rotation by ``-theta``)."""
    c, s = torch.cos(theta), torch.sin(theta)
    return torch.stack([c * v[..., 0] + s * v[..., 1], -s * v[..., 0] + c * v[..., 1]], dim=-1)


def from_robot_frame(v: torch.Tensor, theta: torch.Tensor) -> torch.Tensor:
    """Inverse of :func:`to_robot_frame` (a rotation by ``+theta``)."""
    c, s = torch.cos(theta), torch.sin(theta)
    return torch.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], dim=-1)


def knn_relative_positions(pos: torch.Tensor, theta: torch.Tensor, k: int) -> torch.Tensor:
    """``(B, N, k, 2)``: for every robot ``i``, ``pos_j - pos_i`` (m) of its ``k`` nearest other robots ``j`` of the
    same scene, in robot ``i``'s frame (:func:`to_robot_frame` with ``theta_i``), nearest first (ties: lower
    index). ``pos (B, N, 2)`` m, ``theta (B, N)`` rad. Non-finite robots sort last (as candidates)."""
    if not (isinstance(pos, torch.Tensor) and pos.ndim == 3 and pos.shape[-1] == 2):
        raise ValueError(f"pos must be a (B, N, 2) tensor, got {getattr(pos, 'shape', type(pos))}")
    B, N, _ = pos.shape
    if not (isinstance(k, int) and not isinstance(k, bool) and 1 <= k <= N - 1):
        raise ValueError(f"k must be an integer in 1..{N - 1} (the other robots of a scene of N={N}), got {k!r}")
    dist = torch.cdist(pos.detach(), pos.detach(), compute_mode="donot_use_mm_for_euclid_dist")
    dist = dist.masked_fill(torch.eye(N, dtype=torch.bool, device=pos.device), float("inf"))
    dist = torch.nan_to_num(dist, nan=float("inf"))
    idx = torch.sort(dist, dim=-1, stable=True).indices[..., :k]                    # (B, N, k)
    nb = torch.gather(pos[:, None].expand(B, N, N, 2), 2, idx[..., None].expand(B, N, k, 2))
    return to_robot_frame(nb - pos[:, :, None], theta[:, :, None])


class ResidualMLPSurrogate(Surrogate):
    """Constant velocity plus a learned robot-frame correction (module docstring)."""

    def __init__(self, n_past, n_future, n_robots, *, scaler, hidden: int = 128):
        super().__init__(n_past, n_future, n_robots, scaler)
        if self.n_past < 2:
            raise ValueError(f"{type(self).__name__} needs n_past >= 2 (constant velocity needs the last two poses), "
                             f"got {n_past}")
        h = _check_count("hidden", hidden)
        self.config = {"hidden": h}
        n_in = self.n_features + 3 * (self.n_past - 1) + self.extra_features()
        self.net = nn.Sequential(nn.Linear(n_in, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(), nn.Linear(h, n_future * 3))
        with torch.no_grad():                       # zero correction: an untrained model is constant velocity
            self.net[-1].weight.zero_()
            self.net[-1].bias.zero_()

    def extra_features(self) -> int:
        return 0

    def extra(self, poses: torch.Tensor) -> torch.Tensor | None:
        """More inputs ``(B, N, extra_features())`` from the raw poses ``(B, N, n, 3)`` (none here)."""
        return None

    def step_scale(self) -> torch.Tensor:
        """``(s_xy, s_xy, s_theta)``: one step's motion (m, m, rad) from the targets' spans (module docstring)."""
        sxy = 0.5 * torch.maximum(self.out_span[0], self.out_span[1])
        return torch.stack([sxy, sxy, 0.5 * self.out_span[2]])

    def raw_poses(self, history: torch.Tensor) -> torch.Tensor:
        """Unscaled poses ``(B, N, n, 3)`` (m, m, rad) of a scaled history."""
        f = history * self.in_span + self.in_lo
        return torch.stack([f[..., 0], f[..., 1], torch.atan2(f[..., 3], f[..., 2])], dim=-1)

    def correction(self, history: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(r, cv, theta)``: the network's raw output ``(B, N, m, 3)``, the constant-velocity delta ``(B, N, 3)``
        (world frame, m, m, rad) and the last heading ``(B, N)`` (rad)."""
        B, N = self.check_history(history)
        poses = self.raw_poses(history)
        d = poses[:, :, 1:] - poses[:, :, :-1]
        d = torch.cat([d[..., :2], _wrap(d[..., 2:])], dim=-1)                     # (B, N, n-1, 3) world
        theta = poses[:, :, -1, 2]
        scale = self.step_scale()
        d_robot = torch.cat([to_robot_frame(d[..., :2], theta[..., None]), d[..., 2:]], dim=-1) / scale
        parts = [history[:, :, -1], d_robot.reshape(B, N, -1)]
        extra = self.extra(poses)
        if extra is not None:
            parts.append(extra)
        r = self.net(torch.cat(parts, dim=-1)).reshape(B, N, self.n_future, 3)
        return r, d[:, :, -1], theta

    def forward(self, history):
        r, cv, theta = self.correction(history)
        corr = RESIDUAL_UNIT * r * self.step_scale()                               # robot frame, m, m, rad
        corr = torch.cat([from_robot_frame(corr[..., :2], theta[:, :, None]), corr[..., 2:]], dim=-1)
        delta = cv[:, :, None] + corr                                              # (B, N, m, 3) raw
        return (delta - self.out_lo) / self.out_span


class KNNResidualMLPSurrogate(ResidualMLPSurrogate):
    """:class:`ResidualMLPSurrogate` plus the relative positions of the ``k`` nearest robots (module docstring)."""

    def __init__(self, n_past, n_future, n_robots, *, scaler, hidden: int = 128, k: int = DEFAULT_K):
        if not (isinstance(k, int) and not isinstance(k, bool) and 1 <= k <= n_robots - 1):
            raise ValueError(f"k must be an integer in 1..{n_robots - 1} (the other robots of a scene of "
                             f"n_robots={n_robots}), got {k!r}")
        self.k = k
        super().__init__(n_past, n_future, n_robots, scaler=scaler, hidden=hidden)
        self.config = {"hidden": self.config["hidden"], "k": k}

    def extra_features(self) -> int:
        return 2 * self.k

    def extra(self, poses):
        B, N = poses.shape[:2]
        if N - 1 < self.k:
            raise ValueError(f"{type(self).__name__} with k={self.k} needs scenes of >= {self.k + 1} robots, got {N}")
        rel = knn_relative_positions(poses[:, :, -1, :2], poses[:, :, -1, 2], self.k)   # (B, N, k, 2) m
        return rel.reshape(B, N, 2 * self.k) / KNN_SCALE_M


EXTENSION_CLASSES = {"residual_mlp": ResidualMLPSurrogate, "knn_residual_mlp": KNNResidualMLPSurrogate}
