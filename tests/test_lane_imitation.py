"""R2 chapter 5's imitation loops: BC recovers a known expert, DAgger's aggregate, policy units, the simulator
expert against the env's expert_action, seeds and bad input."""
import math

import numpy as np
import pytest
import torch

from reprolib.common.torch_training import TrainingDiverged
from reprolib.lane import imitation as il
from reprolib.lane.dataset import save_run
from reprolib.lane.pose_env import (
    ACTION_HIGH,
    POSE_SPAN,
    LanePoseEnv,
    LanePoseVecEnv,
    PoseScenarios,
)
from reprolib.lane.pose_reward import expert_replay_score
from reprolib.lane.simulator import LaneScenario, simulate

L = 40          # episode length of these tests


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """One recorded scenario, 80 steps x 3 robots."""
    sc = LaneScenario.from_seed(3, n_robots=3)
    return PoseScenarios([save_run(tmp_path_factory.mktemp("runs") / "scenario_000.npz", simulate(sc, 80), sc)])


@pytest.fixture(scope="module")
def obs_space(data):
    return LanePoseEnv(data, episode_length=L).observation_space


def _weights(policy):
    return torch.cat([p.detach().flatten() for p in policy.parameters()]).numpy()


def test_bc_recovers_a_known_linear_expert(obs_space):
    rng = np.random.default_rng(0)
    W = rng.normal(0.0, 0.15, (15, 3))
    b = np.array([0.1, -0.2, 0.05])

    def demos(n):
        obs = rng.uniform(0.0, 1.0, (n, 5, 3))
        act = np.clip(obs.reshape(n, 15) @ W - 0.5 * W.sum(axis=0) + b, -1, 1)
        return il.Demonstrations(obs, act, np.zeros(n))

    train, test = demos(4000), demos(500)
    policy = il.make_policy(obs_space, seed=1)
    before = il.bc_loss(policy, test)
    rec = il.train_bc(policy, train, il.BCConfig(epochs=25, batch_size=128, lr=2e-3), seed=1)
    after = il.bc_loss(policy, test)
    var = float(np.var(test.actions))
    assert len(rec.losses) == 25 and rec.steps == 25 * math.ceil(4000 / 128)
    assert rec.losses[-1] < rec.losses[0]
    assert after < 0.02 * var < before            # R^2 > 0.98 on held-out pairs


def test_actor_mean_is_sb3s_deterministic_action(obs_space, data):
    policy = il.make_policy(obs_space, seed=0)
    obs = il.simulator_demonstrations(data).obs[:50]
    ours = il.policy_actions(policy, obs)
    sb3, _ = policy.predict(obs, deterministic=True)
    np.testing.assert_allclose(ours, sb3, atol=1e-6)
    assert policy.action_space == il.POLICY_ACTION_SPACE
    # the architecture of SB3 PPO's MlpPolicy: two tanh layers of 64 for the actor
    assert [m.out_features for m in policy.mlp_extractor.policy_net if hasattr(m, "out_features")] == [64, 64]


def test_simulator_expert_is_expert_action_along_the_recorded_trajectory(data):
    demos = il.simulator_demonstrations(data, n_history=5)
    T = 80
    assert len(demos) == 3 * (T - 1 - 4) and demos.counts() == {"simulator": len(demos)}
    env = LanePoseEnv(data, episode_length=L)
    obs, _ = env.reset(options={"robot": 1, "start": 10})
    row = 1 * (T - 5) + (10 - 4)                   # robot 1's block, t = 10
    for k in range(5):
        np.testing.assert_allclose(demos.obs[row + k], obs, atol=1e-6)
        a = env.expert_action()
        np.testing.assert_allclose(demos.actions[row + k], il.to_policy_units(a), atol=1e-6)
        obs, *_ = env.step(a)
    assert len(il.simulator_demonstrations(data, stride=4)) == 3 * len(range(4, T - 1, 4))


def test_policy_units_scale_the_action_box(data):
    u = np.array([[1.0, -0.5, 0.2], [3.0, 0.0, -4.0]])
    np.testing.assert_allclose(il.to_env_units(u), [[0.015, -0.015, 0.1], [0.015, 0.0, -0.5]])
    np.testing.assert_allclose(il.to_policy_units([[0.03, 0.003, -0.25]]), [[1.0, 0.1, -0.5]])
    env = il.scaled_vec_env(data, 2, episode_length=L)
    raw = LanePoseVecEnv(data, 2, episode_length=L)
    env.seed(5)
    raw.seed(5)
    env.reset()
    raw.reset()
    a = np.array([[0.5, -1.0, 0.25], [0.0, 0.2, -0.1]])
    np.testing.assert_allclose(env.expert_actions(), il.to_policy_units(raw.expert_actions()))
    o1, r1, *_ = env.step(a)
    o2, r2, *_ = raw.step(a * ACTION_HIGH)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert env.action_space == il.POLICY_ACTION_SPACE
    with pytest.raises(ValueError, match="finite policy units of shape"):
        env.step(np.full((2, 3), np.nan))


def test_expert_action_is_the_corrective_action_from_the_current_pose(data):
    """DAgger's label: normalised x_sim(t+1) - x_pred(t), which expert_action computes from the agent's pose."""
    env = LanePoseEnv(data, episode_length=L)
    env.reset(options={"robot": 0, "start": 8})
    poses = data.poses[data.offset[0]:data.offset[0] + data.n_steps[0]]
    for k in range(1, 4):
        _, _, _, _, info = env.step(np.array([0.004, -0.002, 0.01]))
        want = poses[8 + k + 1] - info["pose"]
        want[2] = (want[2] + np.pi) % (2 * np.pi) - np.pi
        np.testing.assert_allclose(env.expert_action(), want / POSE_SPAN, atol=1e-12)


def test_expert_replay_rollouts_score_the_analytic_expert(data):
    roll = il.rollouts(data, 4, lambda o, e: e.expert_actions(), lambda o, a, e: a, 0, "rl", episode_length=L)
    assert roll.episodes["full_length"].all() and (roll.episodes["steps"] == L).all()
    np.testing.assert_allclose(roll.episodes["reward"], expert_replay_score(episode_length=L), rtol=1e-9)
    assert roll.steps == 4 * L


def test_dagger_aggregate_is_the_sum_of_the_rounds_steps(data, obs_space):
    cfg = il.DAggerConfig(rounds=3, episodes_per_round=4, bc=il.BCConfig(epochs=2, batch_size=64))
    res = il.dagger(data, cfg, seed=2, episode_length=L)
    r = res.rounds
    assert r["round"].tolist() == [0, 1, 2]
    np.testing.assert_allclose(r["beta"], [1.0, 0.5, 0.0])
    assert len(res.dataset) == r["steps"].sum() == r["aggregated"].iloc[-1]
    assert r["aggregated"].tolist() == np.cumsum(r["steps"]).tolist()
    assert r["steps"].iloc[0] == 4 * L                     # round 0 is the expert alone: full episodes
    assert res.dataset.counts() == {"dagger": len(res.dataset)}
    assert np.abs(res.dataset.actions).max() <= 1.0
    assert len(res.records) == 3 and all(len(rec.losses) == 2 for rec in res.records)


def test_seeds_reproduce_bc_and_dagger(data, obs_space):
    demos = il.simulator_demonstrations(data)
    cfg = il.BCConfig(epochs=2, batch_size=64)
    w = []
    for seed in (4, 4, 5):
        p = il.make_policy(obs_space, seed=seed)
        il.train_bc(p, demos, cfg, seed=seed)
        w.append(_weights(p))
    np.testing.assert_array_equal(w[0], w[1])
    assert not np.array_equal(w[0], w[2])
    dcfg = il.DAggerConfig(rounds=2, episodes_per_round=3, beta_start=0.5, bc=cfg)
    a, b = il.dagger(data, dcfg, seed=7, episode_length=L), il.dagger(data, dcfg, seed=7, episode_length=L)
    np.testing.assert_array_equal(a.dataset.obs, b.dataset.obs)
    np.testing.assert_array_equal(a.dataset.actions, b.dataset.actions)
    np.testing.assert_array_equal(_weights(a.policy), _weights(b.policy))
    c = il.dagger(data, dcfg, seed=8, episode_length=L)
    assert not np.array_equal(_weights(a.policy), _weights(c.policy))


def test_unknown_expert_names_the_allowed_ones(data):
    with pytest.raises(ValueError, match="unknown expert 'webots'; allowed: 'simulator', 'rl', 'hybrid'"):
        il.expert_demonstrations("webots", data)
    with pytest.raises(ValueError, match="needs rl_policy"):
        il.expert_demonstrations("hybrid", data)


def test_experts_build_their_demonstrations(data, obs_space):
    rl = il.make_policy(obs_space, seed=0)
    sim = il.expert_demonstrations("simulator", data)
    r = il.expert_demonstrations("rl", data, rl_policy=rl, rl_episodes=3, episode_length=L)
    hyb = il.expert_demonstrations("hybrid", data, rl_policy=rl, rl_episodes=3, episode_length=L)
    assert len(hyb) == len(sim) + len(r) and hyb.counts() == {"simulator": len(sim), "rl": len(r)}
    np.testing.assert_allclose(r.actions, il.policy_actions(rl, r.obs), atol=1e-6)


def test_diverging_bc_stops_naming_epoch_and_step(data, obs_space):
    demos = il.simulator_demonstrations(data)
    with pytest.raises(TrainingDiverged, match=r"BC: training loss is (inf|nan) at epoch \d+, step \d+"):
        il.train_bc(il.make_policy(obs_space, 0), demos, il.BCConfig(epochs=3, batch_size=32, lr=1e30))


def test_bad_input_is_refused(data, obs_space):
    with pytest.raises(ValueError, match="policy units in"):
        il.Demonstrations(np.zeros((2, 5, 3)), np.full((2, 3), 2.0), np.zeros(2))
    with pytest.raises(ValueError, match="non-finite"):
        il.Demonstrations(np.full((1, 5, 3), np.nan), np.zeros((1, 3)), np.zeros(1))
    with pytest.raises(ValueError, match="BCConfig.epochs must be an int >= 1"):
        il.BCConfig(epochs=0)
    with pytest.raises(ValueError, match="DAggerConfig.beta_end must be in"):
        il.DAggerConfig(beta_end=1.5)
    with pytest.raises(ValueError, match="do not match the policy's"):
        il.train_bc(il.make_policy(obs_space, 0), il.Demonstrations(np.zeros((3, 4, 3)), np.zeros((3, 3)), np.zeros(3)))


def test_policies_save_and_load(tmp_path, obs_space, data):
    p = il.make_policy(obs_space, seed=3)
    il.save_policy(p, tmp_path / "p.zip")
    q = il.load_policy(tmp_path / "p.zip")
    obs = il.simulator_demonstrations(data).obs[:10]
    np.testing.assert_array_equal(il.policy_actions(p, obs), il.policy_actions(q, obs))
