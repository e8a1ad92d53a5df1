"""The closed multi-lane track of the lane-driving world (report R2's Webots world, rebuilt).

R2 gives no drawing of its track, only the span of the robots' poses (Table 2.1: x in [-2.119, 2.369] m,
y in [-1.1267, 1.13] m) and a "balanced" x but imbalanced y and theta distributions (Figure 2.2), which
is what a stadium (two straights joined by two half circles) gives. Our default :class:`Track` is
therefore a stadium whose *outermost* lane centre line spans exactly Table 2.1's box:

- centre ``(cx, cy) = (0.125, 0)`` m (the middle of Table 2.1's x range; its y range is centred to 2 mm),
- straights ``2 * half_length = 2.238`` m long, parallel to x, at ``y = cy -+ (radius - d)``,
- half circles about ``(cx +- half_length, cy)``,
- ``n_lanes = 3`` lanes ``lane_width = 0.2`` m wide; the reference line (``d = 0``) is the middle lane's
  centre line, of radius ``radius = 0.925`` m on the curves, so the lane centre lines have radii
  1.125 (lane 0), 0.925 (lane 1) and 0.725 m (lane 2) and the track's outer edge 1.225 m.
  Outer lane centre line: x in [0.125 - 2.244, 0.125 + 2.244] = [-2.119, 2.369], y in [-1.125, 1.125].

Conventions
-----------
- Robots drive counter-clockwise (seen from +z): along +x on the lower straight (``y < cy``), heading
  ``theta = 0`` there. Angles are radians, CCW from +x, wrapped to ``[-pi, pi)``.
- Track coordinates ``(s, d)``: ``s`` (m) is the arc length along the reference line, from the start of
  the lower straight (``x = cx - half_length``), in ``[0, perimeter)``; ``d`` (m) is the signed lateral
  offset from it, **positive to the left** (towards the inside of the track for CCW driving). On the
  curves a line at offset ``d`` has radius ``radius - d``.
- Lanes are numbered from the right (outside) to the left (inside): lane ``k`` has its centre at
  ``d_k = (k - (n_lanes - 1) / 2) * lane_width``; "change left" means ``k + 1``. The lane of a point is
  the lane whose centre is nearest to its ``d`` (clipped to the existing lanes).
- Each lane line has its own arc length (:meth:`Track.lane_arclength`; the curves are shorter on the
  inside): gaps between robots are measured along it.

Every method is pure and vectorised: arrays of any (broadcastable) shape in, arrays of that shape out.
"""
from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

TABLE_2_1_X = (-2.119, 2.369)      # m, R2 Table 2.1
TABLE_2_1_Y = (-1.1267, 1.13)      # m, R2 Table 2.1


def wrap_angle(a):
    """Angles (rad) wrapped to ``[-pi, pi)``."""
    return (np.asarray(a, dtype=float) + np.pi) % (2.0 * np.pi) - np.pi


@numba.njit(cache=True, inline="always")
def wrap_scalar(a: float) -> float:  # pragma: no cover (compiled)
    """:func:`wrap_angle` of one float inside compiled loops, the same arithmetic bit for bit."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclasses.dataclass(frozen=True)
class Track:
    """A stadium-shaped closed track with ``n_lanes`` parallel lanes (lengths in m); see the module doc."""

    half_length: float = 1.119   # half the length of each straight
    radius: float = 0.925        # radius of the reference line (d = 0) on the curves
    n_lanes: int = 3
    lane_width: float = 0.2
    cx: float = 0.125
    cy: float = 0.0

    def __post_init__(self):
        if not (isinstance(self.n_lanes, (int, np.integer)) and self.n_lanes >= 1):
            raise ValueError(f"Track.n_lanes must be an integer >= 1, got {self.n_lanes!r}")
        for name in ("half_length", "radius", "lane_width"):
            if not getattr(self, name) > 0:
                raise ValueError(f"Track.{name} must be > 0, got {getattr(self, name)}")
        inner = self.radius - self.lane_offsets[-1] - 0.5 * self.lane_width
        if not inner > 0:
            raise ValueError(f"the inner track edge has radius {inner:.3f} m: radius {self.radius} is too small "
                             f"for {self.n_lanes} lanes of width {self.lane_width}")

    # -- geometry ----------------------------------------------------------------------------------
    @property
    def straight(self) -> float:
        """Length of each straight (m)."""
        return 2.0 * self.half_length

    @property
    def perimeter(self) -> float:
        """Length of the reference line (m)."""
        return 2.0 * self.straight + 2.0 * math.pi * self.radius

    @property
    def breakpoints(self) -> tuple[float, float, float, float]:
        """Reference-line ``s`` where the four pieces start: lower straight, right curve, upper straight,
        left curve."""
        L, a = self.straight, math.pi * self.radius
        return 0.0, L, L + a, 2.0 * L + a

    @property
    def lane_offsets(self) -> np.ndarray:
        """Lateral offsets ``d_k`` (m) of the lane centres, lane 0 (outermost) first."""
        return (np.arange(self.n_lanes) - 0.5 * (self.n_lanes - 1)) * self.lane_width

    def lane_offset(self, lane):
        """Offset ``d`` (m) of the centre of ``lane`` (int array); out-of-range lanes raise ValueError."""
        lane = np.asarray(lane)
        if lane.size and (not np.issubdtype(lane.dtype, np.integer) or lane.min() < 0 or lane.max() >= self.n_lanes):
            raise ValueError(f"lane must be integers in 0..{self.n_lanes - 1}, got {np.unique(lane)}")
        return self.lane_offsets[lane]

    def lane_of(self, d):
        """Index of the lane whose centre is nearest to offset ``d`` (clipped to 0..n_lanes-1), int64."""
        k = np.rint(np.asarray(d, dtype=float) / self.lane_width + 0.5 * (self.n_lanes - 1))
        return np.clip(k, 0, self.n_lanes - 1).astype(np.int64)

    def bounds(self, d=None) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)`` of the line at offset ``d`` (default: the outermost lane centre)."""
        d = self.lane_offsets[0] if d is None else float(d)
        r = self.radius - d
        return (self.cx - self.half_length - r, self.cx + self.half_length + r, self.cy - r, self.cy + r)

    # -- track <-> world ---------------------------------------------------------------------------
    def pose(self, s, d=0.0):
        """World pose ``(x, y, heading)`` of the point at track coordinates ``(s, d)``; heading is the
        direction of travel of the line through it (rad, wrapped)."""
        s = np.mod(np.asarray(s, dtype=float), self.perimeter)
        d = np.asarray(d, dtype=float)
        s, d = np.broadcast_arrays(s, d)
        R, h = self.radius, self.half_length
        _, s1, s2, s3 = self.breakpoints
        r = R - d
        phi = np.where(s < s2, -0.5 * np.pi + (s - s1) / R, 0.5 * np.pi + (s - s3) / R)
        x = np.select([s < s1, s < s2, s < s3],
                      [self.cx - h + s, self.cx + h + r * np.cos(phi), self.cx + h - (s - s2)],
                      self.cx - h + r * np.cos(phi))
        y = np.select([s < s1, s < s2, s < s3],
                      [self.cy - R + d, self.cy + r * np.sin(phi), self.cy + R - d],
                      self.cy + r * np.sin(phi))
        heading = np.select([s < s1, s < s2, s < s3], [np.zeros_like(s), phi + 0.5 * np.pi, np.full_like(s, np.pi)],
                            phi + 0.5 * np.pi)
        return x, y, wrap_angle(heading)

    def lane_pose(self, s, lane):
        """World pose ``(x, y, heading)`` on the centre of ``lane`` at reference arc length ``s``."""
        return self.pose(s, self.lane_offset(lane))

    def frenet(self, x, y):
        """Track coordinates ``(s, d)`` of world points (the nearest point of the reference line; unique
        for every point closer to the track than ``radius``)."""
        u = np.asarray(x, dtype=float) - self.cx
        v = np.asarray(y, dtype=float) - self.cy
        u, v = np.broadcast_arrays(u, v)
        R, h = self.radius, self.half_length
        _, s1, s2, s3 = self.breakpoints
        right, left = u > h, u < -h
        # curves: angle about the curve's centre
        phi_r = np.arctan2(v, u - h)                               # in [-pi/2, pi/2] on the right curve
        phi_l = np.mod(np.arctan2(v, u + h) - 0.5 * np.pi, 2 * np.pi)  # 0 at the top, pi at the bottom
        r_r, r_l = np.hypot(u - h, v), np.hypot(u + h, v)
        lower = v < 0
        s = np.select([right, left, lower], [s1 + R * (phi_r + 0.5 * np.pi), s3 + R * phi_l, u + h], s2 + (h - u))
        d = np.select([right, left, lower], [R - r_r, R - r_l, v + R], R - v)
        return np.mod(s, self.perimeter), d

    def to_track(self, x, y):
        """``(s, d, lane)`` of world points: :meth:`frenet` plus the nearest lane (:meth:`lane_of`)."""
        s, d = self.frenet(x, y)
        return s, d, self.lane_of(d)

    def heading(self, s):
        """Direction of travel (rad) of the track at reference arc length ``s`` (the same for every ``d``)."""
        return self.pose(s, 0.0)[2]

    def heading_error(self, theta, s):
        """``theta`` minus the track heading at ``s``, wrapped; positive points to the left of the lane."""
        return wrap_angle(np.asarray(theta, dtype=float) - self.heading(s))

    def curvature(self, s, d=0.0):
        """Signed curvature (1/m, positive turning left) of the line at offset ``d`` through ``s``."""
        s = np.mod(np.asarray(s, dtype=float), self.perimeter)
        d = np.asarray(d, dtype=float)
        _, s1, s2, s3 = self.breakpoints
        on_curve = ((s >= s1) & (s < s2)) | (s >= s3)
        return np.where(on_curve, 1.0 / (self.radius - d), 0.0)

    # -- arc length along a lane line --------------------------------------------------------------
    def lane_length(self, d=0.0):
        """Length (m) of the closed line at offset ``d``."""
        return 2.0 * self.straight + 2.0 * np.pi * (self.radius - np.asarray(d, dtype=float))

    def lane_arclength(self, s, d=0.0):
        """Arc length (m) along the line at offset ``d`` from its start (``s = 0``) to reference ``s``,
        in ``[0, lane_length(d))``."""
        s = np.mod(np.asarray(s, dtype=float), self.perimeter)
        d = np.asarray(d, dtype=float)
        L, R = self.straight, self.radius
        _, s1, s2, s3 = self.breakpoints
        k = (R - d) / R
        return np.select([s < s1, s < s2, s < s3], [s, L + (s - s1) * k, L + np.pi * (R - d) + (s - s2)],
                         2 * L + np.pi * (R - d) + (s - s3) * k)

    def from_lane_arclength(self, sl, d=0.0):
        """Inverse of :meth:`lane_arclength`: the reference ``s`` of arc length ``sl`` along offset ``d``."""
        d = np.asarray(d, dtype=float)
        sl = np.mod(np.asarray(sl, dtype=float), self.lane_length(d))
        L, R = self.straight, self.radius
        _, s1, s2, s3 = self.breakpoints
        a = np.pi * (R - d)
        k = (R - d) / R
        return np.select([sl < L, sl < L + a, sl < 2 * L + a], [sl, s1 + (sl - L) / k, s2 + (sl - L - a)],
                         s3 + (sl - 2 * L - a) / k)
