"""The PyBullet Ackermann car (R3 section 4.1) and its path-following env ``reprolib/CarPath-v0``."""
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from reprolib.envs.registry import make, registered
from reprolib.envs.car import (CarParams, CarPathEnv, CarSim, ackermann_angles, bicycle_angle, fit_circle,
                               measure_top_speed, measure_turning_radius)

ENV_ID = "reprolib/CarPath-v0"
L, T = 0.6, 0.35


def test_ackermann_angles_geometry():
    assert ackermann_angles(0.0, L, T) == (0.0, 0.0)
    for deg in (1.0, 10.0, 20.0, 30.0, 45.0):
        s = math.radians(deg)
        left, right = ackermann_angles(s, L, T)
        assert left > s > right > 0                    # left turn: the left (inner) wheel turns more
        assert 1 / math.tan(right) - 1 / math.tan(left) == pytest.approx(T / L)
        assert ackermann_angles(-s, L, T) == pytest.approx((-right, -left))   # mirror image
        assert bicycle_angle(left, right, L, T) == pytest.approx(s)
        # both wheel axes meet the rear-axle line at the same turn centre, R = L / tan(s) from the centre line
        R = L / math.tan(s)
        assert L / math.tan(left) + T / 2 == pytest.approx(R)
        assert L / math.tan(right) - T / 2 == pytest.approx(R)
    inner, outer = ackermann_angles(math.radians(30), L, T)
    assert math.degrees(inner) == pytest.approx(34.77, abs=0.01) and math.degrees(outer) == pytest.approx(26.30, abs=0.01)
    with pytest.raises(ValueError, match="steer"):
        ackermann_angles(math.radians(80), L, T)


def test_params_validation_and_geometry_check():
    p = CarParams()
    got = (p.wheel_radius, p.track, p.wheelbase, p.max_steer_deg, p.drive_torque, p.control_dt)
    assert got == (0.09, 0.35, 0.6, 30, 30, 0.1)
    assert p.substeps == 24
    with pytest.raises(ValueError, match="whole multiple"):
        CarParams(control_dt=0.1, physics_dt=0.03)
    with pytest.raises(ValueError, match="wheel_radius"):
        CarParams(wheel_radius=-1)
    with pytest.raises(ValueError, match="does not match"):
        CarSim(CarParams(wheelbase=0.5))


def test_fit_circle():
    th = np.linspace(0, 4, 50)
    assert fit_circle(np.c_[1 + 2 * np.cos(th), -3 + 2 * np.sin(th)]) == pytest.approx((1, -3, 2))


def test_straight_at_zero_steering_and_close():
    with CarSim() as sim:
        s0 = sim.reset(1.0, 2.0, 0.5)
        assert (s0.x, s0.y, s0.yaw, s0.speed, s0.steer) == pytest.approx((1.0, 2.0, 0.5, 0.0, 0.0))
        for _ in range(50):   # 5 s
            s = sim.step(0.0)
        d = np.array([s.x - 1.0, s.y - 2.0])
        along = d @ [math.cos(0.5), math.sin(0.5)]
        lateral = d @ [-math.sin(0.5), math.cos(0.5)]
        assert along > 10 and abs(lateral) < 0.05 and abs(s.yaw - 0.5) < 0.01
    with pytest.raises(RuntimeError, match="closed"):
        sim.step(0.0)
    sim.close()  # idempotent


def test_positive_steering_turns_left_and_actual_lags_command():
    with CarSim() as sim:
        for sign in (1, -1):
            sim.reset()
            s = sim.step(sign * 0.3)
            assert 0 < sign * s.steer < 0.3                  # rate-limited hinge lags the command
            for _ in range(14):
                s = sim.step(sign * 0.3)
            assert sign * s.yaw > 0.3 and sign * s.y > 0.1  # positive: yaw grows, car goes to +y (left)
            assert s.steer == pytest.approx(sign * 0.3, abs=1e-3)
            left, right = sim.wheel_angles()
            assert (left, right) == pytest.approx(ackermann_angles(sign * 0.3, L, T), abs=1e-3)
        sim.reset()
        assert sim.step(1.0).steer <= math.radians(30) + 1e-9   # command clipped to +-30 deg
        assert sim.command == pytest.approx(math.radians(30))


def test_speed_plateau_in_a_sane_range():
    r = measure_top_speed(CarParams(), seconds=5.0)
    v = r["speed"]
    assert 1.0 < r["top_speed"] < 8.0
    assert np.all(np.diff(v[:5]) > 0)                          # accelerating from rest ...
    assert np.ptp(v[-10:]) < 0.01 * r["top_speed"]            # ... to a plateau
    assert r["lateral_drift"] < 0.05 and r["t_95"] < 4.0


def test_turning_radius_at_full_lock():
    r = measure_turning_radius(CarParams(), seconds=8.0)
    for k in ("radius_rear_axle", "radius_center", "radius_front_axle"):
        assert 0.8 < r[k] < 2.0
    assert r["radius_rear_axle"] < r["radius_center"] < r["radius_front_axle"]
    assert r["geometric_front_axle"] == pytest.approx(1.2)
    assert r["geometric_rear_axle"] == pytest.approx(0.6 / math.tan(math.radians(30)))
    assert r["yaw_rate"] > 0 and r["speed"] > 0.5


def test_registry_and_check_env():
    assert {"reprolib/MarinerPath-v0", ENV_ID} <= set(registered())
    assert gym.spec(ENV_ID).max_episode_steps == 300
    env = make(ENV_ID)
    assert env.spec.max_episode_steps == 300
    check_env(env.unwrapped, skip_render_check=True)
    env.close()
    env = CarPathEnv(path="curved", reward="uniform", beta=0.1)
    check_env(env, skip_render_check=True)
    env.close()


def test_unknown_options_raise():
    with pytest.raises(ValueError, match="allowed: straight, curved"):
        CarPathEnv(path="spiral")
    with pytest.raises(ValueError, match="allowed: straight, curved"):
        make(ENV_ID, path="spiral")
    with pytest.raises(ValueError, match="allowed: gaussian, uniform"):
        CarPathEnv(reward="square")
    with pytest.raises(ValueError, match="beta"):
        CarPathEnv(beta=-1)


def test_seeded_reset_determinism_and_start_distribution():
    a, b = CarPathEnv(path="curved"), CarPathEnv(path="curved")
    for n in (1, 20):   # give a a different history first (short ones leaked solver state once)
        a.reset(seed=5)
        for act in np.linspace(-1, 1, n):
            a.step([act])
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    np.testing.assert_array_equal(oa, ob)
    actions = np.sin(np.arange(30) / 3.0)
    for act in actions:
        ra, rb = a.step([act]), b.step([act])
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[1] == rb[1]
        np.testing.assert_array_equal(ra[4]["pose"], rb[4]["pose"])
    assert not np.array_equal(a.reset(seed=12)[0], b.reset(seed=11)[0])
    starts = np.array([[a.reset(seed=s)[1][k] for k in ("e", "alpha")] for s in range(100)])
    assert np.all(np.abs(starts[:, 0]) <= 5) and np.all(np.abs(starts[:, 1]) <= math.radians(45))
    assert starts[:, 0].min() < -2.5 and starts[:, 0].max() > 2.5
    a.close()
    b.close()


def test_signs_and_a_simple_controller_follows_the_straight_path():
    env = CarPathEnv(beta=0.1)
    assert env.max_episode_reward == 600
    obs, info = env.reset(seed=0, options={"offset": 0.0, "heading": 0.0})
    assert info["e"] == pytest.approx(0) and info["speed"] == 0
    for _ in range(10):
        obs, r, term, trunc, info = env.step([0.5])   # positive command: turn left, e and alpha grow
    assert obs[0] > 0 and obs[1] > 0 and obs[2] > 0
    assert info["steer_command"] == pytest.approx(0.5 * math.radians(30))
    assert info["steer"] == pytest.approx(info["steer_command"], abs=1e-3)
    obs, _ = env.reset(seed=1, options={"offset": -4.0, "heading": math.radians(30)})
    total, steps, done = 0.0, 0, False
    while not done:   # a crude heading/cross-track feedback law
        a = np.clip(-0.5 * obs[0] - 1.5 * obs[2], -1, 1)
        obs, r, term, trunc, info = env.step([a])
        total, steps, done = total + r, steps + 1, term or trunc
        assert r <= 2.0
    assert steps == 300 and trunc and not term
    assert abs(info["e"]) < 0.2 and 0.7 * 600 < total <= 600
    env.close()
