"""reprolib.lane.metrics: phase drift against leaving the lane, on hand-built trajectories on the track."""
import numpy as np
import pytest

from reprolib.lane.metrics import (ROBOT_DIAMETER, closed_loop_metrics, lateral_error, lateral_offset,
                                   near_collision_pairs, off_track, phase_error, speeds)
from reprolib.lane.rollout import ade, lane_accuracy, predicted_lanes
from reprolib.lane.simulator import ROBOT_RADIUS
from reprolib.lane.track import Track

TRACK = Track()
DT = 0.032


def on_lane(sl, lane, offset=0.0):
    """Poses ``(..., 3)`` at arc length ``sl`` (m) along the centre line of ``lane``, ``offset`` m to its left."""
    d_k = TRACK.lane_offsets[np.asarray(lane)]
    return np.stack(TRACK.pose(TRACK.from_lane_arclength(sl, d_k), d_k + offset), axis=-1)


def closed(T=50, N=3, speed=0.3, offset=0.0):
    """A closed loop ``(B=2, T, N, 3)``: robot i in lane i at ``speed`` m/s from spread starts (straights and curves)."""
    t = np.arange(T)[None, :, None] * DT
    start = np.array([0.0, 2.0])[:, None, None] + np.array([0.5, 2.6, 4.9])[None, None, :N]
    return on_lane(start + speed * t, np.arange(N)[None, None, :], offset)


def test_a_prediction_shifted_along_the_lane_has_that_phase_error_and_the_truths_lateral_offset():
    sl = np.linspace(0, 8, 400)                                               # lane 0 is 8.5 m: straights and curves
    for lane, e in ((0, 0.0), (1, 0.03), (2, -0.05)):
        true = on_lane(sl, lane, e)
        for d in (0.07, -0.4):
            pred = on_lane(sl + d, lane, e)
            np.testing.assert_allclose(phase_error(pred, true, TRACK), d, atol=1e-9)
            np.testing.assert_allclose(lateral_offset(pred, TRACK), lateral_offset(true, TRACK), atol=1e-9)
            np.testing.assert_allclose(lateral_offset(true, TRACK), e, atol=1e-9)
            np.testing.assert_allclose(lateral_error(pred, true, TRACK), 0, atol=1e-9)
            assert lane_accuracy(pred, predicted_lanes(true, TRACK), TRACK) == 1.0


def test_phase_error_wraps_to_half_a_lap():
    L = TRACK.lane_length(TRACK.lane_offsets[1])
    true = on_lane(np.array([0.3, 3.0]), 1)
    pred = on_lane(np.array([0.3, 3.0]) + L - 0.05, 1)                        # a lap ahead less 5 cm: 5 cm behind
    np.testing.assert_allclose(phase_error(pred, true, TRACK), -0.05, atol=1e-9)


def test_a_prediction_one_lane_width_to_the_side_loses_every_lane_and_keeps_its_phase():
    sl = np.linspace(0, 7, 300)
    for lane in (0, 1):
        s_ref = TRACK.from_lane_arclength(sl, TRACK.lane_offsets[lane])
        true = np.stack(TRACK.pose(s_ref, TRACK.lane_offsets[lane] + 0.01), axis=-1)
        pred = np.stack(TRACK.pose(s_ref, TRACK.lane_offsets[lane] + 0.01 + TRACK.lane_width), axis=-1)   # one lane left
        assert lane_accuracy(pred, predicted_lanes(true, TRACK), TRACK) == 0.0
        np.testing.assert_allclose(lateral_error(pred, true, TRACK), TRACK.lane_width, atol=1e-9)
        np.testing.assert_allclose(lateral_offset(pred, TRACK), 0.01, atol=1e-9)
        s_t, _ = TRACK.frenet(true[..., 0], true[..., 1])
        s_p, _ = TRACK.frenet(pred[..., 0], pred[..., 1])
        np.testing.assert_allclose(s_p, s_t, atol=1e-9)
        np.testing.assert_allclose(phase_error(pred, true, TRACK), 0, atol=1e-9)
        assert not off_track(pred, TRACK).any()


def test_off_track_and_the_lateral_offset_beyond_the_outer_lanes():
    x, y, th = TRACK.pose(np.full(5, 1.0), np.array([-0.35, -0.29, 0.0, 0.29, 0.31]))
    poses = np.stack([x, y, th], axis=-1)
    assert list(off_track(poses, TRACK)) == [True, False, False, False, True]
    np.testing.assert_allclose(lateral_offset(poses, TRACK), [-0.15, -0.09, 0.0, 0.09, 0.11], atol=1e-9)
    bad = np.array([[np.nan, 0.0, 0.0], [np.inf, 1.0, 0.0]])
    assert off_track(bad, TRACK).all() and np.isnan(lateral_offset(bad, TRACK)).all()


def test_near_collision_pairs_count_pairs_closer_than_one_diameter():
    assert ROBOT_DIAMETER == pytest.approx(2 * ROBOT_RADIUS) and 0.15 < ROBOT_DIAMETER < 0.16
    x = np.array([0.0, 0.1, 0.3, 0.6, np.nan])                                # gaps 0.1, 0.2, 0.3 m and a lost robot
    poses = np.stack([x, np.zeros(5), np.zeros(5)], axis=-1)
    assert near_collision_pairs(poses) == 1
    assert near_collision_pairs(poses, diameter=0.25) == 2                    # 0-1 and 1-2
    stacked = np.stack([poses, poses * 3])                                     # (2, N, 3): 0.3 m apart, none
    assert list(near_collision_pairs(stacked)) == [1, 0]


def test_speeds_and_closed_loop_metrics_separate_phase_drift_from_leaving_the_lane():
    true = closed()
    np.testing.assert_allclose(speeds(true, DT), 0.3, rtol=1e-5)              # chords on the curves: 7e-6 short
    same = closed_loop_metrics(true, true, TRACK, DT)
    assert same["abs_phase_err_m"] == same["lateral_err_m"] == same["speed_err_mps"] == 0.0
    assert same["off_track_share"] == 0.0 and same["near_collision_pairs"] == 0.0
    assert same["lateral_offset_m"] < 1e-9
    # phase drift: 10 % too fast, in lane: phase error grows linearly, no lateral error
    fast = closed(speed=0.33)
    m = closed_loop_metrics(fast, true, TRACK, DT)
    drift = 0.03 * DT * np.arange(1, 50)
    assert m["phase_err_m"] == pytest.approx(drift.mean(), rel=1e-6) == m["abs_phase_err_m"]
    assert m["speed_err_mps"] == pytest.approx(0.03, rel=1e-4)
    assert m["lateral_err_m"] < 1e-9 and m["lateral_offset_m"] < 1e-9 and m["off_track_share"] == 0.0
    # leaving the lane: 15 cm to the left at the same arc length, right speed
    side = closed(offset=0.15)
    m = closed_loop_metrics(side, true, TRACK, DT)
    assert m["abs_phase_err_m"] < 1e-9 and m["lateral_err_m"] == pytest.approx(0.15)
    assert m["lateral_offset_m"] == pytest.approx((0.05 + 0.05 + 0.15) / 3)    # 5 cm off the next lane's centre; 15 cm
    assert m["off_track_share"] == pytest.approx(1 / 3)                        # ... for the inner robot, off the track
    assert lane_accuracy(side[:, 1:], predicted_lanes(true[:, 1:], TRACK), TRACK) == pytest.approx(1 / 3)
    assert ade(side[:, 1:], true[:, 1:]) > 0.14                                 # ADE alone cannot tell the two apart


@pytest.mark.parametrize("call, message", [
    (lambda: phase_error(np.zeros((2, 3)), np.zeros((3, 3)), TRACK), r"one shape .*got \(2, 3\), \(3, 3\)"),
    (lambda: lateral_offset(np.zeros((2, 4)), TRACK), r"poses \(\.\.\., 3\) or positions \(\.\.\., 2\), got shape \(2, 4\)"),
    (lambda: speeds(np.zeros((2, 5, 3, 3)), 0.0), r"dt must be > 0 s, got 0.0"),
    (lambda: speeds(np.zeros((5, 3)), DT, time_axis=1), r"time_axis must be a pose axis in 0..0, got 1"),
    (lambda: near_collision_pairs(np.zeros(3)), r"\(\.\.\., N robots, 3\), got shape \(3,\)"),
    (lambda: closed_loop_metrics(np.zeros((5, 3, 3)), np.zeros((5, 3, 3)), TRACK, DT),
     r"closed loops \(B, T >= 2, N, 3\), got shape \(5, 3, 3\)"),
])
def test_bad_input_names_the_shape_or_value(call, message):
    with pytest.raises(ValueError, match=message):
        call()
