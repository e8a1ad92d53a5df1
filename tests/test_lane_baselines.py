"""reprolib.lane.baselines: stand still, constant velocity and CTRV, exact on analytic motions, open and closed loop."""
import numpy as np
import pytest

from reprolib.lane.baselines import (BASELINES, baseline_closed_loop, baseline_open_loop, constant_turn_rate,
                                     constant_velocity, extrapolate, padded_history, stand_still)
from reprolib.lane.track import wrap_angle
from reprolib.lane.windows import make_windows, run_poses


def line(T=30, N=3):
    """Robots on straight lines at constant speed (5-12 mm per step), headings along the motion."""
    k = np.arange(T)[:, None]
    heading = np.array([0.3, -2.0, 3.1])[:N]
    v = np.array([0.005, 0.008, 0.012])[:N]
    x, y = 0.1 + v * np.cos(heading) * k, -0.2 + v * np.sin(heading) * k
    return np.stack([x, y, np.broadcast_to(heading, x.shape)], axis=-1)        # (T, N, 3)


def circle(T=300, N=3):
    """Robots on circles at constant speed and turn rate, crossing theta = +-pi (CCW and one CW)."""
    k = np.arange(T)[:, None]
    R = np.array([0.725, 0.925, 1.125])[:N]
    w = np.array([0.012, 0.01, -0.009])[:N]                                    # rad per step
    phi = 0.03 + w * k                                                         # headings cross +-pi from step 100
    x, y = 0.3 + R * np.cos(phi), -0.1 + R * np.sin(phi)
    theta = wrap_angle(phi + np.sign(w) * 0.5 * np.pi)
    return np.stack([x, y, theta], axis=-1)


def as_run(poses):
    return {"x": poses[..., 0], "y": poses[..., 1], "theta": poses[..., 2]}


def close(a, b, atol):
    """Poses equal, headings compared wrapped."""
    np.testing.assert_allclose(a[..., :2], b[..., :2], atol=atol, rtol=0)
    np.testing.assert_allclose(wrap_angle(a[..., 2] - b[..., 2]), 0, atol=atol)


def test_constant_velocity_is_exact_on_a_straight_line():
    p = line()
    past = p[8:10].transpose(1, 0, 2)                                           # (N, 2, 3)
    close(constant_velocity(past, 20), p[10:30].transpose(1, 0, 2), 1e-14)
    close(constant_turn_rate(past, 20), p[10:30].transpose(1, 0, 2), 1e-14)    # no turn: CTRV is CV


def test_ctrv_is_exact_on_a_circle_and_constant_velocity_is_not():
    p = circle()
    past = p[98:100].transpose(1, 0, 2)
    truth = p[100:300].transpose(1, 0, 2)
    close(constant_turn_rate(past, 200), truth, 1e-12)
    assert np.abs(constant_velocity(past, 200)[..., :2] - truth[..., :2]).max() > 0.1
    assert np.ptp(truth[..., 2]) > 6                                            # the headings did cross -pi / pi


def test_stand_still_returns_the_last_pose():
    p = circle(10)
    past = p[:4].transpose(1, 0, 2)
    out = stand_still(past, 5)
    assert out.shape == (3, 5, 3)
    np.testing.assert_array_equal(out, np.repeat(past[:, -1:], 5, axis=1))
    assert stand_still(past[:, -1:], 2).shape == (3, 2, 3)                      # one past pose is enough


@pytest.mark.parametrize("kind", BASELINES)
def test_open_loop_matches_windows_and_closed_loop_layout(kind):
    p = circle(40)
    run = as_run(p)
    w = make_windows(run, 3, 4)
    pred = baseline_open_loop(kind, w)
    assert pred.shape == w.future.shape == (len(w), 3, 4, 3)
    np.testing.assert_array_equal(pred, baseline_open_loop(kind, w.past, 4))
    if kind == "constant turn rate":
        close(pred, w.future, 1e-12)                                            # exact on a circle
    hist = w.past[[0, 5]]                                                       # (B=2, N, n, 3)
    cl = baseline_closed_loop(kind, hist, 7)
    assert cl.shape == (2, 8, 3, 3)
    np.testing.assert_array_equal(cl[:, 0], hist[:, :, -1])
    np.testing.assert_array_equal(cl[:, 1:], extrapolate(kind, hist, 7).transpose(0, 2, 1, 3))
    assert np.all((cl[..., 2] >= -np.pi) & (cl[..., 2] < np.pi))


def test_open_loop_first_step_of_constant_velocity_on_a_circle_is_second_order():
    p = circle(40)
    w = make_windows(as_run(p), 2, 1)
    err = np.hypot(*(baseline_open_loop("constant velocity", w) - w.future)[..., 0, :2].T)
    np.testing.assert_allclose(err, (np.array([0.725, 0.925, 1.125]) * np.array([0.012, 0.01, 0.009]) ** 2)[:, None]
                               * np.ones(len(w)), rtol=1e-3)                    # R w^2: the chord's turn
    close(baseline_open_loop("constant turn rate", w), w.future, 1e-12)


def test_padded_history_repeats_the_start_pose():
    p = line(10)
    runs = [as_run(p), as_run(p + 1.0)]
    h = padded_history(runs, np.array([0, 1, 1]), np.array([0, 1, 9]), 3)
    assert h.shape == (3, 3, 3, 3)
    np.testing.assert_array_equal(h[0], np.repeat(p[0][:, None], 3, axis=1))
    np.testing.assert_array_equal(h[1], (p + 1.0)[[0, 0, 1]].transpose(1, 0, 2))
    np.testing.assert_array_equal(h[2], (p + 1.0)[7:10].transpose(1, 0, 2))
    w = make_windows(runs, 2, 1)
    np.testing.assert_array_equal(padded_history(runs, w.run, w.step, 2), w.past)
    assert run_poses(runs[0]).shape == (10, 3, 3)


@pytest.mark.parametrize("call, message", [
    (lambda: constant_velocity(np.zeros((4, 1, 3)), 2), r"past must be poses \(\.\.\., n_past >= 2, 3\) .*got shape \(4, 1, 3\)"),
    (lambda: constant_turn_rate(np.zeros((4, 2, 2)), 2), r"n_past >= 2, 3\).*got shape \(4, 2, 2\)"),
    (lambda: stand_still(np.zeros(3), 2), r"n_past >= 1, 3\).*got shape \(3,\)"),
    (lambda: stand_still(np.zeros((2, 1, 3)), -1), r"n_steps must be an integer >= 0, got -1"),
    (lambda: extrapolate("kalman", np.zeros((2, 2, 3)), 1),
     r"unknown baseline 'kalman'; allowed: 'stand still', 'constant velocity', 'constant turn rate'"),
    (lambda: baseline_closed_loop("stand still", np.zeros((2, 3, 3)), 4),
     r"initial_history must be raw poses \(B, N, n_past, 3\), got shape \(2, 3, 3\)"),
    (lambda: baseline_open_loop("stand still", np.zeros((2, 3, 1, 3))), r"n_future is required"),
    (lambda: baseline_open_loop("stand still", np.zeros((3, 1, 3)), 1), r"\(S, N, n, 3\), got shape \(3, 1, 3\)"),
    (lambda: baseline_open_loop("stand still", np.zeros((2, 3, 1, 3)), 0), r"n_future must be an integer >= 1, got 0"),
    (lambda: padded_history([as_run(line(5))], np.array([1]), np.array([0])), r"run indices must be in 0..0, got \[1\]"),
    (lambda: padded_history([as_run(line(5))], np.array([0]), np.array([5])), r"steps of run 0 must be in 0..4, got 5..5"),
    (lambda: padded_history([as_run(line(5))], np.array([0.0]), np.array([1])), r"run and step must be int arrays"),
])
def test_bad_input_names_the_shape_or_value(call, message):
    with pytest.raises(ValueError, match=message):
        call()
