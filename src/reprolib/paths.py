"""Paths of report R3 (section 4.4) and the path-relative errors of section 4.11.

A path is built like V-REP's path tool builds one: waypoints joined by a smooth Bezier curve that passes
through them (here: one cubic Bezier segment per pair of waypoints, inner control points from
Catmull-Rom tangents ``(p[i+1] - p[i-1]) / 2``), then sampled into "Bezier points" that each carry the
curve's tangent orientation (Figure 13). Sampling is uniform in arc length (``spacing``).

Frame: an ordinary right-handed (x, y) plane; headings are measured counter-clockwise from +x, so
"left of the path" (positive cross-track error) is the side a counter-clockwise turn goes to. The
Mariner (:mod:`reprolib.envs.mariner`) uses this frame unchanged: its ``psi`` grows with positive
rudder command, i.e. it turns left here.

The report's Figure 14 (the paths) is not in our copy of R3, so the waypoints are ours, sized to the
car (3.5 m/s for 300 steps of 0.1 s = 105 m): a 150 m straight line, and a 4-turn curved path
(:data:`CURVED_WAYPOINTS`, about 199 m, tightest radius about 12 m: the car's minimum is 1.2 m, the
ship's 558 m / 200 = 2.8 m). The ship follows the same paths scaled x200 (:func:`scaled`).

Cross-track error (section 4.11, eq. 36/37): the distance from the vehicle to the line through the
closest sample point and whichever neighbour is closer to the vehicle, SIGNED, positive to the left
of the path direction (MSS guidance: ``e = -(x - x1) sin(pi_p) + (y - y1) cos(pi_p)``). The printed
eq. 37 has ``+ (x2 - x1) y0``; the point-line distance is
``|(y2 - y1) x0 - (x2 - x1) y0 + x2 y1 - y2 x1| / sqrt((y2 - y1)^2 + (x2 - x1)^2)`` (minus sign), which
is what :func:`cross_track_error` computes (with its sign kept). The closest sample is searched in a
local window around the previous index when a hint is given (MSS guidance practice: no jumps across
loops or to a far part of the path).
"""
from __future__ import annotations

import dataclasses

import numpy as np
from scipy.special import comb

PATH_KINDS = ("straight", "curved")
SHIP_SCALE = 200.0
# Curved path waypoints (m, car scale): start along +x, then left, right, right, left turns.
CURVED_WAYPOINTS = np.array([
    [0.0, 0.0], [20.0, 0.0], [40.0, 8.0], [55.0, 25.0], [75.0, 32.0],
    [95.0, 22.0], [105.0, 5.0], [125.0, -5.0], [145.0, 0.0], [170.0, 10.0],
])
STRAIGHT_LENGTH = 150.0
DEFAULT_SPACING = 1.0
WINDOW_BACK = 5
WINDOW_AHEAD = 25


@dataclasses.dataclass(frozen=True)
class Path:
    """Sampled path: ``points (n, 2)`` in m and the tangent ``heading (n,)`` in rad (from +x, CCW)."""

    points: np.ndarray
    heading: np.ndarray

    def __post_init__(self):
        pts = np.asarray(self.points, dtype=float)
        hd = np.asarray(self.heading, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ValueError(f"Path.points must be (n >= 2, 2), got shape {pts.shape}")
        if hd.shape != (pts.shape[0],):
            raise ValueError(f"Path.heading must be ({pts.shape[0]},), got shape {hd.shape}")
        if np.any(np.linalg.norm(np.diff(pts, axis=0), axis=1) <= 0):
            raise ValueError("Path.points must not repeat consecutive points")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "heading", hd)

    def __len__(self) -> int:
        return self.points.shape[0]

    @property
    def length(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())


def bezier(control_points, t):
    """Bezier curve of the given control points ``(k + 1, d)`` at parameters ``t`` (Bernstein form)."""
    cp = np.asarray(control_points, dtype=float)
    t = np.asarray(t, dtype=float)[..., None]
    k = cp.shape[0] - 1
    out = np.zeros(t.shape[:-1] + cp.shape[1:])
    for i in range(k + 1):
        out = out + comb(k, i) * t ** i * (1 - t) ** (k - i) * cp[i]
    return out


def bezier_derivative(control_points, t):
    """d/dt of :func:`bezier` (a degree k-1 Bezier of the control-point differences times k)."""
    cp = np.asarray(control_points, dtype=float)
    k = cp.shape[0] - 1
    return k * bezier(np.diff(cp, axis=0), t)


def waypoint_controls(waypoints):
    """Cubic Bezier control points ``(m - 1, 4, 2)`` through the waypoints (Catmull-Rom tangents)."""
    w = np.asarray(waypoints, dtype=float)
    if w.ndim != 2 or w.shape[1] != 2 or w.shape[0] < 2:
        raise ValueError(f"waypoints must be (m >= 2, 2), got shape {w.shape}")
    if np.any(np.linalg.norm(np.diff(w, axis=0), axis=1) <= 0):
        raise ValueError("waypoints must not repeat consecutive points")
    tang = np.empty_like(w)
    tang[1:-1] = (w[2:] - w[:-2]) / 2
    tang[0] = w[1] - w[0]
    tang[-1] = w[-1] - w[-2]
    return np.stack([w[:-1], w[:-1] + tang[:-1] / 3, w[1:] - tang[1:] / 3, w[1:]], axis=1)


def bezier_path(waypoints, spacing: float = DEFAULT_SPACING, dense: int = 400) -> Path:
    """A :class:`Path` through ``waypoints``: piecewise cubic Bezier sampled every ``spacing`` m of arc."""
    if not spacing > 0:
        raise ValueError(f"spacing must be > 0, got {spacing}")
    segs = waypoint_controls(waypoints)
    tt = np.linspace(0.0, 1.0, dense + 1)
    # dense samples -> cumulative arc length -> (segment, t) at uniform arc length
    pts = np.concatenate([bezier(c, tt[:-1] if j < len(segs) - 1 else tt) for j, c in enumerate(segs)])
    par = np.concatenate([j + (tt[:-1] if j < len(segs) - 1 else tt) for j in range(len(segs))])
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    n = max(2, int(round(s[-1] / spacing)) + 1)
    q = np.interp(np.linspace(0.0, s[-1], n), s, par)
    seg = np.minimum(q.astype(int), len(segs) - 1)
    t = q - seg
    points = np.empty((n, 2))
    heading = np.empty(n)
    for j in np.unique(seg):
        m = seg == j
        points[m] = bezier(segs[j], t[m])
        d = bezier_derivative(segs[j], t[m])
        heading[m] = np.arctan2(d[:, 1], d[:, 0])
    return Path(points, heading)


def straight_path(length: float = STRAIGHT_LENGTH, n: int | None = None, heading: float = 0.0) -> Path:
    """A straight path from the origin along ``heading`` (rad), ``n`` samples (default: 1 m apart)."""
    if not length > 0:
        raise ValueError(f"length must be > 0, got {length}")
    n = int(round(length / DEFAULT_SPACING)) + 1 if n is None else int(n)
    if n < 2:
        raise ValueError(f"n must be >= 2, got {n}")
    ctrl = np.array([[0.0, 0.0], [np.cos(heading), np.sin(heading)]]) * length
    points = bezier(ctrl, np.linspace(0.0, 1.0, n))
    return Path(points, np.full(n, float(np.arctan2(np.sin(heading), np.cos(heading)))))


def curved_path(waypoints=CURVED_WAYPOINTS, spacing: float = DEFAULT_SPACING) -> Path:
    """The curved path (default :data:`CURVED_WAYPOINTS`, car scale), sampled every ``spacing`` m."""
    return bezier_path(waypoints, spacing)


def make_path(kind: str, scale: float = 1.0) -> Path:
    """``"straight"`` or ``"curved"`` at car scale, times ``scale`` (:data:`SHIP_SCALE` for the ship)."""
    if kind not in PATH_KINDS:
        raise ValueError(f"unknown path kind {kind!r}; allowed: {', '.join(PATH_KINDS)}")
    path = straight_path() if kind == "straight" else curved_path()
    return scaled(path, scale) if scale != 1.0 else path


def scaled(path: Path, factor: float) -> Path:
    """``path`` with its points multiplied by ``factor`` (> 0); headings unchanged."""
    if not factor > 0:
        raise ValueError(f"factor must be > 0, got {factor}")
    return Path(path.points * factor, path.heading.copy())


def curvature_radius(path: Path):
    """Per-sample radius of curvature estimate (inf on straight parts), from heading change per arc."""
    ds = np.linalg.norm(np.diff(path.points, axis=0), axis=1)
    dpsi = np.abs(wrap_angle(np.diff(path.heading)))
    with np.errstate(divide="ignore"):
        return ds / dpsi


def wrap_angle(a):
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + np.pi) % (2 * np.pi) - np.pi


def closest_index(path: Path, xy, hint_index=None, back: int = WINDOW_BACK, ahead: int = WINDOW_AHEAD):
    """Index of the sample point closest to ``xy (..., 2)``: global search, or in
    ``[hint - back, hint + ahead]`` when ``hint_index`` (broadcastable to ``xy[..., 0]``) is given."""
    xy = np.asarray(xy, dtype=float)
    if xy.shape[-1:] != (2,):
        raise ValueError(f"xy must have a trailing dimension of 2, got shape {xy.shape}")
    P = path.points
    if hint_index is None:
        d2 = ((xy[..., None, :] - P) ** 2).sum(-1)
        return np.argmin(d2, axis=-1)
    hint = np.asarray(hint_index)
    if np.any((hint < 0) | (hint >= len(P))):
        raise ValueError(f"hint_index must be in [0, {len(P) - 1}], got {hint_index}")
    idx = np.clip(hint[..., None] + np.arange(-back, ahead + 1), 0, len(P) - 1)
    d2 = ((xy[..., None, :] - P[idx]) ** 2).sum(-1)
    return np.take_along_axis(idx, np.argmin(d2, axis=-1)[..., None], axis=-1)[..., 0]


def cross_track_error(path: Path, xy, hint_index=None, back: int = WINDOW_BACK, ahead: int = WINDOW_AHEAD):
    """Signed cross-track error ``e`` (m, left of the path positive) and the closest sample ``index``.

    ``e`` is the distance from ``xy (..., 2)`` to the line through the closest sample ``P[index]`` and
    its closer neighbour (``index - 1`` or ``index + 1``), the line oriented along the path
    (lower -> higher index). Returns ``(e, index)`` with the shape of ``xy[..., 0]``.
    """
    xy = np.asarray(xy, dtype=float)
    i = closest_index(path, xy, hint_index, back, ahead)
    P = path.points
    n = len(P)
    lo = np.clip(i - 1, 0, n - 1)
    hi = np.clip(i + 1, 0, n - 1)
    d_lo = np.where(i > 0, ((xy - P[lo]) ** 2).sum(-1), np.inf)
    d_hi = np.where(i < n - 1, ((xy - P[hi]) ** 2).sum(-1), np.inf)
    j = np.where(d_lo <= d_hi, lo, hi)
    a = np.minimum(i, j)
    b = np.maximum(i, j)
    x1, y1 = P[a][..., 0], P[a][..., 1]
    x2, y2 = P[b][..., 0], P[b][..., 1]
    x0, y0 = xy[..., 0], xy[..., 1]
    # corrected eq. 37 with the sign kept: ((x2-x1)(y0-y1) - (y2-y1)(x0-x1)) / |P2 - P1|
    e = ((x2 - x1) * y0 - (y2 - y1) * x0 + y2 * x1 - x2 * y1) / np.hypot(x2 - x1, y2 - y1)
    return e, i


def heading_error(path: Path, index, psi):
    """``alpha = psi - heading[index]`` wrapped to [-pi, pi) (positive: vehicle points left of the tangent)."""
    return wrap_angle(np.asarray(psi, dtype=float) - path.heading[np.asarray(index)])
