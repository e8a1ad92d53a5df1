"""Bezier paths and the signed cross-track / heading errors against brute-force computations."""
import math

import numpy as np
import pytest

from reprolib import paths as P


def de_casteljau(cp, t):
    pts = np.array(cp, dtype=float)
    while len(pts) > 1:
        pts = (1 - t) * pts[:-1] + t * pts[1:]
    return pts[0]


def random_path(rng, n_way=6):
    """Random waypoints with bounded turns (<= 50 deg between legs), legs 15-30 m."""
    heading, xy, way = rng.uniform(-np.pi, np.pi), np.zeros(2), [np.zeros(2)]
    for _ in range(n_way - 1):
        heading += rng.uniform(-0.9, 0.9)
        xy = xy + rng.uniform(15, 30) * np.array([np.cos(heading), np.sin(heading)])
        way.append(xy)
    return P.bezier_path(np.array(way), spacing=rng.uniform(0.5, 2.0))


def brute_force_e(path, xy, sub=200):
    """Distance to the densely subdivided polyline of the samples; sign from the cross product."""
    p1, p2 = path.points[:-1], path.points[1:]
    t = np.linspace(0, 1, sub, endpoint=False)[:, None, None]
    dense = (p1 + t * (p2 - p1)).reshape(-1, 2)
    seg = np.tile(np.arange(len(p1)), sub)
    k = np.argmin(np.linalg.norm(dense - xy, axis=1))
    d = np.linalg.norm(dense[k] - xy)
    tan = p2[seg[k]] - p1[seg[k]]
    rel = xy - dense[k]
    return math.copysign(d, tan[0] * rel[1] - tan[1] * rel[0])


def test_bezier_matches_de_casteljau():
    rng = np.random.default_rng(3)
    for k in (1, 2, 3, 5):
        cp = rng.normal(size=(k + 1, 2))
        for t in rng.uniform(0, 1, 5):
            np.testing.assert_allclose(P.bezier(cp, t), de_casteljau(cp, t), atol=1e-12)
        h = 1e-6
        t = 0.37
        fd = (P.bezier(cp, t + h) - P.bezier(cp, t - h)) / (2 * h)
        np.testing.assert_allclose(P.bezier_derivative(cp, t), fd, atol=1e-6)


def test_straight_path_and_exact_errors():
    path = P.straight_path(100.0, n=11)
    np.testing.assert_allclose(path.points[-1], [100, 0])
    assert np.all(path.heading == 0) and path.length == pytest.approx(100)
    rng = np.random.default_rng(0)
    xy = np.column_stack([rng.uniform(0, 100, 50), rng.uniform(-30, 30, 50)])
    e, idx = P.cross_track_error(path, xy)
    np.testing.assert_allclose(e, xy[:, 1], atol=1e-12)           # exact: left (+y) positive
    np.testing.assert_array_equal(idx, np.round(xy[:, 0] / 10).astype(int))


def test_curved_path_through_waypoints_with_tangent_heading():
    path = P.curved_path()
    for w in P.CURVED_WAYPOINTS:
        assert np.linalg.norm(path.points - w, axis=1).min() <= 0.51  # 1 m spacing
    d = np.diff(path.points, axis=0)
    chord = np.arctan2(d[:, 1], d[:, 0])
    mid = path.heading[:-1] + P.wrap_angle(path.heading[1:] - path.heading[:-1]) / 2
    assert np.abs(P.wrap_angle(chord - mid)).max() < math.radians(1)
    assert np.abs(P.wrap_angle(np.diff(path.heading))).max() < math.radians(6)  # smooth
    assert P.curvature_radius(path).min() > 10.0
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=2e-3)
    big = P.scaled(path, 200)
    np.testing.assert_allclose(big.points, path.points * 200)
    np.testing.assert_array_equal(big.heading, path.heading)
    assert big.length == pytest.approx(200 * path.length)


def test_cross_track_error_matches_brute_force_on_random_paths():
    rng = np.random.default_rng(7)
    for _ in range(6):
        path = random_path(rng)
        n = len(path)
        for _ in range(15):
            i = rng.integers(1, n - 1)
            normal = np.array([-np.sin(path.heading[i]), np.cos(path.heading[i])])
            xy = path.points[i] + rng.uniform(-5, 5) * normal + rng.uniform(-0.5, 0.5, 2)
            e, idx = P.cross_track_error(path, xy)
            assert idx == np.argmin(np.linalg.norm(path.points - xy, axis=1))
            ref = brute_force_e(path, xy)
            assert np.sign(e) == np.sign(ref)
            assert e == pytest.approx(ref, rel=1e-2, abs=1e-3)
            # the magnitude is the point-line distance (eq. 36) on the line through idx and its closer neighbour
            nb = [j for j in (idx - 1, idx + 1) if 0 <= j < n]
            j = min(nb, key=lambda j: np.linalg.norm(path.points[j] - xy))
            (x1, y1), (x2, y2) = path.points[min(idx, j)], path.points[max(idx, j)]
            a, b, c = y2 - y1, -(x2 - x1), x2 * y1 - y2 * x1  # line a x + b y + c = 0
            assert abs(e) == pytest.approx(abs(a * xy[0] + b * xy[1] + c) / math.hypot(a, b), rel=1e-12)


def test_printed_eq37_has_a_sign_slip():
    """A point ON the line has distance 0; the printed ``+ (x2 - x1) y0`` does not give that."""
    (x1, y1), (x2, y2), (x0, y0) = (0.0, 1.0), (2.0, 3.0), (1.0, 2.0)
    printed = abs((y2 - y1) * x0 + (x2 - x1) * y0 + x2 * y1 - y2 * x1) / math.hypot(y2 - y1, x2 - x1)
    assert printed > 1
    path = P.Path(np.array([[x1, y1], [x2, y2]]), np.full(2, math.atan2(y2 - y1, x2 - x1)))
    assert P.cross_track_error(path, [x0, y0])[0] == pytest.approx(0, abs=1e-12)
    assert P.cross_track_error(path, [0.0, 3.0])[0] == pytest.approx(math.sqrt(2))   # left: +
    assert P.cross_track_error(path, [2.0, 1.0])[0] == pytest.approx(-math.sqrt(2))  # right: -


def test_windowed_search_follows_a_vehicle_and_does_not_jump():
    path = P.curved_path()
    hint = 0
    for i in range(0, len(path), 3):
        xy = path.points[i] + 0.3
        e_w, hint = P.cross_track_error(path, xy, hint_index=hint)
        e_g, idx_g = P.cross_track_error(path, xy)
        assert hint == idx_g and e_w == pytest.approx(e_g)
    # a U-shaped path: a point between the legs stays on the leg the hint is on
    u_path = P.bezier_path([[0, 0], [60, 0], [60, 6], [0, 6]], spacing=1.0)
    xy = np.array([10.0, 3.2])   # slightly closer to the return leg
    assert P.cross_track_error(u_path, xy, hint_index=10)[1] < 20
    assert P.cross_track_error(u_path, xy)[1] > len(u_path) - 20
    with pytest.raises(ValueError, match="hint_index"):
        P.cross_track_error(path, xy, hint_index=len(path))


def test_heading_error_wraps():
    path = P.straight_path(10.0, heading=math.radians(170))
    assert P.heading_error(path, 0, math.radians(-170)) == pytest.approx(math.radians(20))
    assert P.heading_error(path, 0, math.radians(150)) == pytest.approx(math.radians(-20))
    psi = np.linspace(-20, 20, 401)
    a = P.heading_error(path, np.zeros(401, int), psi)
    assert np.all((a >= -np.pi) & (a < np.pi))
    np.testing.assert_allclose(np.cos(a), np.cos(psi - path.heading[0]), atol=1e-12)
    assert P.wrap_angle(np.pi) == pytest.approx(-np.pi)


def test_unknown_path_kind():
    with pytest.raises(ValueError, match="allowed: straight, curved"):
        P.make_path("zigzag")
    with pytest.raises(ValueError, match="factor"):
        P.scaled(P.straight_path(), 0)
