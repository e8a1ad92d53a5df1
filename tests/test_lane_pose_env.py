"""R2 chapter 4's pose-generator env: section 4.3's reward terms, the expert's analytic score, the env
checkers, the vectorised env against the single one, seeds and bad input."""
import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

from reprolib.envs.registry import registered
from reprolib.lane.dataset import deltas, load_run, save_run
from reprolib.lane.pose_env import (EPISODE_LENGTH, POSE_SPAN, LanePoseEnv, LanePoseVecEnv,
                                    PoseScenarios, normalise_poses)
from reprolib.lane.pose_reward import (TERMS, RewardParams, deviation_reward, expert_replay_score, heading_reward,
                                       lane_reward, length_reward, reward_curves, smoothness_reward, step_reward,
                                       step_terms, theta_error, theta_reward)
from reprolib.lane.simulator import LaneScenario, simulate


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Two recorded scenarios: 300 steps x 3 robots (full 288-step episodes) and 60 steps x 2 robots."""
    root = tmp_path_factory.mktemp("lane_runs")
    out = {}
    for name, seed, n_robots, n_steps in (("long", 3, 3, 300), ("short", 5, 2, 60)):
        sc = LaneScenario.from_seed(seed, n_robots=n_robots)
        out[name] = save_run(root / f"scenario_{seed:03d}.npz", simulate(sc, n_steps), sc)
    out["raw"] = simulate(LaneScenario.from_seed(3, n_robots=1), 5)
    return out


@pytest.fixture(scope="module")
def data(runs):
    return PoseScenarios([runs["long"], runs["short"]])


# -- reward terms ---------------------------------------------------------------------------------------
def test_reward_terms_match_hand_computed_values():
    origin = np.zeros(2)
    assert lane_reward([[0.05, 0.0], [0.0999, 0.0], [0.1, 0.0], [0.06, 0.08]], origin).tolist() == [1, 1, -1, -1]
    assert lane_reward([0.3, 0.0], origin, lane_width=0.8) == 1.0
    assert deviation_reward([0.03, 0.04], origin) == pytest.approx(math.exp(-0.5))          # 3-4-5: 0.05 m
    assert deviation_reward([[0.1, 0.0], [0.0, 0.0]], origin).tolist() == pytest.approx([math.exp(-1), 1.0])
    # cos(0.7) = 0.765 > cos 45 deg = 0.707 > cos(0.8) = 0.697; 3.1 vs -3.1 is 0.083 rad apart
    assert heading_reward([0.7, 0.8, -0.7, 3.1], [0.0, 0.0, 0.0, -3.1]).tolist() == [1, 0, 1, 1]
    assert heading_reward(0.8, 0.0, threshold_deg=60.0) == 1.0
    d_sim = np.zeros((5, 2))
    d_pred = d_sim.copy()
    d_pred[0] = [0.006, 0.008]                                        # one step off by 0.01 m: mean 0.002 m
    assert smoothness_reward(d_pred, d_sim) == pytest.approx(math.exp(-0.002 / 0.0127))
    assert smoothness_reward(d_pred, d_sim, lam=100.0) == pytest.approx(math.exp(-0.2))
    assert length_reward(96, 288) == pytest.approx(1 - math.exp(-1))
    assert length_reward([0, 288], 288, lam=2.0).tolist() == pytest.approx([0.0, 1 - math.exp(-2)])
    assert theta_error([0.95, 0.2, 0.1, 0.3, 1.25], [0.05, 0.7, 0.3, 0.1, 0.0]).tolist() == pytest.approx(
        [0.1, 0.5, 0.2, 0.2, 0.25])
    assert theta_reward([0.95] * 5, [0.05] * 5) == pytest.approx(math.exp(-0.1))
    assert theta_reward([0.1, 0.0, 0.0, 0.0, 0.0], np.zeros(5)) == pytest.approx(math.exp(-0.02))


def test_step_terms_combine_the_six_terms():
    sim = np.zeros((6, 3))
    sim[:, 0] = 0.01 * np.arange(6)                                   # along +x, 1 cm per step
    pred = sim.copy()
    pred[-1, :2] += [0.03, 0.04]                                      # last pose 0.05 m off, last step too
    pred[-1, 2] = 0.1 * 2 * math.pi                                   # heading 0.1 turn off (36 deg)
    terms = step_terms(pred, sim, tangent=0.0, episode_length=144, total_length=288)
    expect = [1.0, math.exp(-0.5), 1.0, math.exp(-(0.05 / 5) / 0.0127), 1 - math.exp(-1.5), math.exp(-0.02)]
    assert terms.tolist() == pytest.approx(expect)
    assert step_reward(terms) == pytest.approx(np.mean(expect))
    batch = step_terms(np.stack([pred, sim]), np.stack([sim, sim]), [0.0, 0.0], [144, 288], 288)
    assert batch.shape == (2, 6) and batch[0].tolist() == pytest.approx(expect)
    assert batch[1].tolist() == pytest.approx([1, 1, 1, 1, 1 - math.exp(-3), 1])


def test_reward_params_defaults_and_bad_values():
    p = RewardParams()
    assert (p.lambda_deviation, p.lambda_length, p.heading_threshold_deg) == (10.0, 3.0, 45.0)
    assert p.lambda_smoothness == pytest.approx(1 / 0.0127) and p.cos_threshold == pytest.approx(math.sqrt(0.5))
    with pytest.raises(ValueError, match=r"lambda_length must be a finite number > 0, got -1"):
        RewardParams(lambda_length=-1)
    with pytest.raises(ValueError, match=r"heading_threshold_deg must be in \(0, 180\) deg, got 200"):
        RewardParams(heading_threshold_deg=200)


def test_expert_replay_score_is_the_closed_form_of_the_sum():
    for params, L in ((RewardParams(), 288), (RewardParams(lambda_length=0.5), 17), (RewardParams(), 1)):
        n = np.arange(1, L + 1)
        brute = np.sum((5 + length_reward(n, L, params.lambda_length)) / 6)
        assert expert_replay_score(params, L) == pytest.approx(brute, rel=1e-13)
    assert expert_replay_score() == pytest.approx(272.8756400, abs=1e-6) and expert_replay_score() < 288
    with pytest.raises(ValueError, match="episode_length must be an integer >= 1, got 0"):
        expert_replay_score(RewardParams(), 0)


def test_reward_curves_are_monotone_where_the_terms_are():
    df = reward_curves()
    assert set(df["term"]) == set(TERMS)

    def values(term):
        part = df[df["term"] == term]
        assert part["x"].is_monotonic_increasing
        return part["value"].to_numpy()

    for term in ("lane", "heading"):                                  # steps: non-increasing
        assert np.all(np.diff(values(term)) <= 0)
    for term in ("deviation", "smoothness", "theta"):                 # strictly decreasing
        assert np.all(np.diff(values(term)) < 0)
    assert np.all(np.diff(values("length")) > 0)
    lane = df[df["term"] == "lane"]
    assert set(lane.loc[lane["x"] < 0.1, "value"]) == {1.0} and set(lane.loc[lane["x"] >= 0.1, "value"]) == {-1.0}
    dev = df[(df["term"] == "deviation")].set_index("x")["value"]
    assert dev.loc[0.1] == pytest.approx(math.exp(-1))                # 1/e at half a lane width
    with pytest.raises(ValueError, match="deviation_m must be a 1-D array of finite values"):
        reward_curves([0.0, np.nan])


# -- the environment ------------------------------------------------------------------------------------
def test_registered_and_made_with_the_288_step_time_limit(runs):
    assert "reprolib/LanePose-v0" in registered()
    env = gym.make("reprolib/LanePose-v0", scenarios=[runs["long"]])
    assert env.spec.max_episode_steps == EPISODE_LENGTH == 288
    obs, _ = env.reset(seed=0)
    assert obs.shape == (5, 3) and env.observation_space.contains(obs)


def test_replaying_the_recorded_deltas_scores_the_analytic_expert_score(runs):
    run = load_run(runs["long"])
    env = LanePoseEnv([run])
    start, robot = 6, 2
    obs, info = env.reset(seed=0, options={"scenario": 0, "robot": robot, "start": start})
    assert info == {"scenario": 0, "robot": robot, "start": start, "step": 0}
    recorded = np.stack([run["x"], run["y"], run["theta"]], axis=-1)[:, robot]
    np.testing.assert_allclose(obs, normalise_poses(recorded[start - 4:start + 1]))
    actions = deltas(run)[:, robot] / POSE_SPAN
    score, n = 0.0, 0
    while True:
        obs, r, terminated, truncated, info = env.step(actions[start + n])
        score, n = score + r, n + 1
        assert info["deviation_m"] < 1e-9 and not terminated
        if truncated:
            break
    assert n == 288
    assert info["reward_terms"]["length"] == pytest.approx(1 - math.exp(-3))
    assert score == pytest.approx(expert_replay_score(RewardParams(), 288), abs=1e-9)
    np.testing.assert_allclose(info["pose"], recorded[start + 288], atol=1e-9)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(3))


def test_env_passes_gymnasium_and_sb3_checkers(runs):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("reprolib/LanePose-v0", scenarios=[runs["long"], runs["short"]], episode_length=30).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sb3_check_env(env, warn=True)
    # the two expected advice warnings: R2's 2-D observation and its asymmetric action bounds
    messages = sorted(str(w.message) for w in caught)
    assert len(messages) == 2, messages
    assert messages[0].startswith("We recommend you to use a symmetric and normalized Box action space")
    assert messages[1].startswith("Your observation  has an unconventional shape")


def test_actions_are_clipped_and_denormalised(runs):
    env = LanePoseEnv([runs["long"]], episode_length=10)
    env.reset(seed=1)
    before = env._ep.pred[0, -1].copy()
    _, _, terminated, _, info = env.step([1.0, -1.0, 0.0])
    np.testing.assert_allclose(info["pose"][:2] - before[:2], [0.015 * 4.488, -0.03 * 2.2567])
    if not terminated:                                                # 0.095 m per step, the robot's <= 0.013 m:
        _, _, terminated, _, info = env.step([1.0, -1.0, 0.0])       # off the lane after two steps at most
    assert terminated and info["reward_terms"]["lane"] == -1.0 and info["deviation_m"] >= 0.1


def test_same_seed_same_episode_and_options_fix_the_start(data):
    env = LanePoseEnv(data, episode_length=30)
    rng = np.random.default_rng(0)
    acts = rng.normal(0.0, 0.002, (20, 3))

    def episode(seed):
        obs, info = env.reset(seed=seed)
        out = [obs]
        for a in acts:
            obs, _, te, tr, _ = env.step(a)
            out.append(obs)
            if te or tr:
                break
        return info, np.array(out)

    (ia, a), (ib, b) = episode(7), episode(7)
    assert ia == ib and np.array_equal(a, b)
    starts = {tuple(env.reset(seed=s)[1].values()) for s in range(8)}
    assert len(starts) == 8
    for _ in range(5):
        _, info = env.reset(options={"scenario": 1, "robot": 0})
        assert (info["scenario"], info["robot"]) == (1, 0) and 5 <= info["start"] <= 60 - 1 - 30
    assert env.reset(options={"start": 29})[1]["start"] == 29


def _single_rollout(env, seed, noise):
    """A single env stepped like one VecEnv slot (expert action + ``noise``): seeded once, reset without a
    seed after every episode."""
    obs, _ = env.reset(seed=seed)
    out = []
    for e in noise:
        nobs, r, te, tr, _ = env.step(env.expert_action() + e)
        done = te or tr
        if done:
            final = nobs
            nobs, _ = env.reset()
        out.append((nobs, r, done, final if done else None, tr and not te))
    return obs, out


def test_vectorised_env_equals_the_single_env_step_by_step(data):
    n_envs, n_steps, seed = 4, 90, 11
    rng = np.random.default_rng(3)
    noise = rng.normal(0.0, 0.001, (n_steps, n_envs, 3))
    noise[::17] *= 30                                                 # now and then a step off the lane
    venv = LanePoseVecEnv(data, n_envs=n_envs, episode_length=30)
    venv.seed(seed)
    vobs = venv.reset()
    singles = [_single_rollout(LanePoseEnv(data, episode_length=30), seed + i, noise[:, i]) for i in range(n_envs)]
    for i in range(n_envs):
        np.testing.assert_array_equal(vobs[i], singles[i][0])
    n_term = n_trunc = 0
    for t in range(n_steps):
        obs, rew, dones, infos = venv.step(venv.expert_actions() + noise[t])
        assert obs.shape == (n_envs, 5, 3) and rew.dtype == np.float64
        for i in range(n_envs):
            sobs, sr, sdone, sfinal, strunc = singles[i][1][t]
            np.testing.assert_array_equal(obs[i], sobs)
            assert rew[i] == sr and dones[i] == sdone
            assert infos[i]["TimeLimit.truncated"] == strunc
            if sdone:
                np.testing.assert_array_equal(infos[i]["terminal_observation"], sfinal)
                n_trunc += strunc
                n_term += not strunc
    assert n_term > 0 and n_trunc > 0                                 # both endings and auto-resets covered


def test_vectorised_env_runs_with_sb3(data):
    from stable_baselines3 import PPO

    venv = LanePoseVecEnv(data, n_envs=8, episode_length=30)
    venv.seed(0)
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=128)                                  # a smoke test, not training


# -- bad input ------------------------------------------------------------------------------------------
def test_bad_actions_name_the_value_and_what_is_allowed(data):
    env = LanePoseEnv(data, episode_length=30)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(np.zeros(3))
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must be 3 finite normalised pose changes .* got shape \(2,\)"):
        env.step([0.0, 0.0])
    with pytest.raises(ValueError, match=r"action must be finite .*\[-0.015, 0.015\].* got \[0.0, nan, 0.0\]"):
        env.step([0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match=r"action must be 3 finite .* got 'left'"):
        env.step("left")
    venv = LanePoseVecEnv(data, n_envs=2, episode_length=30)
    venv.reset()
    with pytest.raises(ValueError, match=r"shape \(2, 3\); got shape \(3,\)"):
        venv.step(np.zeros(3))
    with pytest.raises(ValueError, match="action must be finite"):
        venv.step(np.full((2, 3), np.inf))


def test_bad_reset_options_and_sizes(data):
    env = LanePoseEnv(data, episode_length=30)
    with pytest.raises(ValueError, match=r"unknown reset options \['lane'\]; allowed: scenario, robot, start"):
        env.reset(options={"lane": 1})
    with pytest.raises(ValueError, match=r"reset option scenario = 2; allowed: an int in 0..1"):
        env.reset(options={"scenario": 2})
    with pytest.raises(ValueError, match=r"reset option robot = 2; allowed: an int in 0..1"):
        env.reset(options={"scenario": 1, "robot": 2})
    with pytest.raises(ValueError, match=r"reset option start = 3; allowed: an int in 5..269"):
        env.reset(options={"start": 3})
    with pytest.raises(ValueError, match=r"n_history must be an int >= 1, got 0"):
        LanePoseEnv(data, n_history=0)
    with pytest.raises(ValueError, match=r"unknown reward parameter\(s\) \['lambda'\]; allowed: lambda_deviation"):
        LanePoseEnv(data, reward_params={"lambda": 1.0})
    assert LanePoseEnv(data, episode_length=30, reward_params={"lambda_length": 2.0}).reward_params.lambda_length == 2
    with pytest.raises(ValueError, match=r"have fewer than episode_length \+ max\(n_history, 6\) = 294 steps"):
        LanePoseEnv(data)                                             # the 60-step run is too short for 288


def test_bad_scenarios_fail_the_dataset_schema(runs):
    with pytest.raises(ValueError, match=r"scenarios\[0\]: missing key 'format'"):
        PoseScenarios([runs["raw"]])                                  # a simulate() result, not a dataset run
    run = load_run(runs["short"])
    bad = dict(run, x=run["x"].copy())
    bad["x"][3, 1] = np.nan
    with pytest.raises(ValueError, match=r"scenarios\[0\] \(.*scenario_005.npz\): x has non-finite values"):
        PoseScenarios([bad])
    with pytest.raises(ValueError, match=r"theta has dtype float32, expected float64"):
        PoseScenarios([dict(run, theta=run["theta"].astype(np.float32))])
    far = dict(run, y=run["y"] + 2.0)
    with pytest.raises(ValueError, match=r"recorded y spans .* m; allowed: within \[-1.5"):
        PoseScenarios([far])
    with pytest.raises(ValueError, match=r"scenarios\[0\] must be a path .* or a loaded run \(a mapping\), got int"):
        PoseScenarios([3])
    with pytest.raises(ValueError, match="scenarios is empty"):
        PoseScenarios([])


def test_advance_poses_is_the_numpy_update_bit_for_bit():
    """The compiled closed-loop step equals its NumPy definition exactly, with actions past the clip and
    headings that wrap past +-pi."""
    from reprolib.lane.imitation import to_env_units
    from reprolib.lane.pose_env import advance_poses, denormalise_action
    from reprolib.lane.track import wrap_angle

    rng = np.random.default_rng(3)
    M, k = 400, 5
    mean = rng.uniform(-3.0, 3.0, (M, 3)).astype(np.float32)
    pose = np.column_stack([rng.uniform(-2, 2, M), rng.uniform(-1, 1, M), rng.uniform(-np.pi, np.pi, M)])
    pose[:50, 2] = np.pi - rng.uniform(0, 1e-3, 50)                  # a step of up to 0.5 * 2 pi wraps these
    window = normalise_poses(rng.uniform(-1, 1, (M, k, 3)))
    raw = pose + denormalise_action(to_env_units(mean))
    want_pose = raw.copy()
    want_pose[:, 2] = wrap_angle(raw[:, 2])
    want_window = np.concatenate([window[:, 1:], normalise_poses(want_pose)[:, None]], axis=1)
    new_pose = np.empty((M, 3))
    advance_poses(mean, pose, window, new_pose)
    assert np.abs(mean).max() > 1 and (raw[:, 2] >= np.pi).sum() > 10     # clip and wrap exercised
    for got, want in ((pose, want_pose), (new_pose, want_pose), (window, want_window)):
        np.testing.assert_array_equal(got, want)
