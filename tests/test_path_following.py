"""Path-following observation, reward (section 4.5) and the Mariner gymnasium env."""
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from reprolib.envs.registry import make, registered
from reprolib.envs import path_following as pf
from reprolib.envs.path_following import MarinerPathEnv, observation, path_reward, steering_penalty

ENV_ID = "reprolib/MarinerPath-v0"


def test_gaussian_reward_shape():
    assert path_reward(0.0, 0.0) == pytest.approx(2.0)
    assert path_reward(1.0, 0.3) == pytest.approx(2 * math.exp(-0.5))
    assert path_reward(0.5, 0.0, width=0.5) == pytest.approx(2 * math.exp(-0.5))
    e = np.linspace(-5, 5, 101)
    r = path_reward(e, 0.0)
    assert np.all(r <= 2) and np.argmax(r) == 50 and np.allclose(r, r[::-1])
    alpha = np.radians([-180, -90, -89.9, 0, 89.9, 90, 135])
    np.testing.assert_allclose(path_reward(0.0, alpha), [0, 0, 2, 2, 2, 0, 0])


def test_uniform_reward_and_penalty():
    np.testing.assert_allclose(path_reward([-1.5, -1.0, 0.0, 0.99, 1.01], 0.0, kind="uniform"), [0, 2, 2, 2, 0])
    assert path_reward(0.0, math.pi / 2, kind="uniform") == 0
    assert steering_penalty(0.5, -0.3, 0.1) == pytest.approx(-0.08)
    assert steering_penalty(0.5, 0.5, 0.4) == 0
    with pytest.raises(ValueError, match="allowed: gaussian, uniform"):
        path_reward(0.0, 0.0, kind="box")


def test_observation_scaling():
    obs = observation(e=400.0, e_prev=300.0, alpha=0.1, alpha_prev=0.05, dt=10.0, e_scale=200.0, time_scale=100.0)
    np.testing.assert_allclose(obs, [2.0, 0.5 / 0.1, 0.1, 0.05 / 0.1])
    # alpha_dot across the +-pi seam uses the wrapped difference
    obs = observation(0.0, 0.0, -math.pi + 0.01, math.pi - 0.01, dt=1.0)
    assert obs[3] == pytest.approx(0.02)


def test_registry():
    assert ENV_ID in registered()
    assert gym.spec(ENV_ID).max_episode_steps == 300
    env = make(ENV_ID)
    assert env.spec.max_episode_steps == 300


@pytest.mark.parametrize("kwargs", [{}, {"path": "curved", "dt": 1.0, "reward": "uniform", "beta": 0.1}])
def test_env_checker(kwargs):
    check_env(MarinerPathEnv(**kwargs), skip_render_check=True)
    check_env(make(ENV_ID, **kwargs).unwrapped, skip_render_check=True)


def test_unknown_options_raise():
    with pytest.raises(ValueError, match="allowed: straight, curved"):
        make(ENV_ID, path="spiral")
    with pytest.raises(ValueError, match="allowed: gaussian, uniform"):
        MarinerPathEnv(reward="square")
    with pytest.raises(ValueError, match="beta"):
        MarinerPathEnv(beta=-1)


def test_seeded_reset_determinism_and_start_distribution():
    a, b = MarinerPathEnv(path="curved"), MarinerPathEnv(path="curved")
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    np.testing.assert_array_equal(oa, ob)
    for act in np.linspace(-1, 1, 7):
        np.testing.assert_array_equal(a.step([act])[0], b.step([act])[0])
    assert not np.array_equal(a.reset(seed=12)[0], b.reset(seed=11)[0])
    env = MarinerPathEnv()
    starts = np.array([[env.reset(seed=s)[1][k] for k in ("e", "alpha")] for s in range(200)])
    assert np.all(np.abs(starts[:, 0]) <= 100) and np.all(np.abs(starts[:, 1]) <= math.radians(45))
    assert starts[:, 0].min() < -50 and starts[:, 0].max() > 50  # both sides


def test_signs_and_scaled_observation():
    env = MarinerPathEnv()
    obs, info = env.reset(seed=0, options={"offset": 50.0, "heading": 0.0})
    assert info["e"] == pytest.approx(50.0) and obs[0] == pytest.approx(0.25) and obs[2] == pytest.approx(0)
    env.reset(options={"offset": 0.0, "heading": 0.0})
    for _ in range(5):
        obs, r, term, trunc, info = env.step([0.5])   # positive command: turn left, e and alpha grow
    assert obs[0] > 0 and obs[1] > 0 and obs[2] > 0 and obs[3] > 0
    assert info["rudder"] == pytest.approx(0.5 * math.radians(40))  # actual rudder in the command's sign


def test_episode_reward_bounded_by_max_and_truncates_at_300():
    env = make(ENV_ID, beta=0.1)
    assert env.unwrapped.max_episode_reward == 600
    obs, _ = env.reset(seed=3)
    total, steps, done = 0.0, 0, False
    while not done:   # a crude heading/cross-track feedback law
        a = np.clip(-1.0 * obs[0] - 2.0 * obs[2] - 0.5 * obs[3], -1, 1)
        obs, r, term, trunc, info = env.step([a])
        total, steps, done = total + r, steps + 1, term or trunc
        assert r <= 2.0
    assert steps == 300 and trunc and not term
    assert 0.7 * 600 < total <= 600
    norm = MarinerPathEnv(normalize_reward=True)
    norm.reset(seed=0, options={"offset": 0.0, "heading": 0.0})
    assert norm.max_episode_reward == 1.0
    assert 0 < norm.step([0.0])[1] <= 1 / 300


@pytest.mark.parametrize("env_id", ["reprolib/MarinerPath-v0", "reprolib/CarPath-v0"])
def test_step_time_is_split_into_action_simulation_sensors(env_id):
    """phase_seconds (Table 2's columns) grows with every step and sums to at most the step's time."""
    import time

    env = make(env_id)
    env.reset(seed=0)
    phases = env.unwrapped.phase_seconds
    before = dict(phases)
    t0 = time.perf_counter()
    for _ in range(5):
        env.step(np.array([0.3]))
    outside = time.perf_counter() - t0
    spent = {k: phases[k] - before[k] for k in phases}
    env.close()
    assert set(spent) == {"action", "simulation", "sensors"}
    assert all(v > 0 for v in spent.values()), spent
    assert sum(spent.values()) <= outside
    assert spent["simulation"] == pytest.approx(env.unwrapped.simulation_seconds)


@pytest.mark.parametrize("env_id, dt", [("reprolib/CarPath-v0", 0.1), ("reprolib/MarinerPath-v0", 10.0)])
def test_penalty_per_second_is_the_per_step_penalty_over_dt(env_id, dt):
    """Eq. 34 read per second: the same command change costs 1/dt times the per-step penalty."""
    penalties = {}
    for reading in pf.PENALTY_READINGS:
        env = make(env_id, beta=0.4, penalty_per=reading)
        env.reset(seed=3)
        _, _, _, _, info0 = env.step(np.array([0.5]))
        _, _, _, _, info1 = env.step(np.array([-0.25]))
        penalties[reading] = (info0["p"], info1["p"])
        env.close()
    np.testing.assert_allclose(penalties["step"], [-0.4 * 0.5, -0.4 * 0.75])
    np.testing.assert_allclose(penalties["second"], np.array(penalties["step"]) / dt)
    with pytest.raises(ValueError, match="unknown penalty_per 'hour'; allowed: step, second"):
        make(env_id, penalty_per="hour")
