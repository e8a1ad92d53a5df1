"""R2 RL-agent and imitation stages: parameters, the evaluation protocol, checkpoints and resuming, the closed loop,
Table 5.3's layout and the paper-values columns."""
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from reprolib.experiments import r2_pose_agents as experiment
from reprolib.lane import imitation as il
from reprolib.lane.dataset import save_run
from reprolib.lane.pose_reward import expert_replay_score
from reprolib.lane.simulator import LaneScenario, simulate
from reprolib.pipeline import ParameterError, validate_params

ROOT = Path(__file__).resolve().parents[1]
L = 40
SMALL = dict(episode_length=L, eval_episodes=6, closed_loop_steps=20, closed_loop_starts=2, timing_steps=5, n_boot=50)


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    """A tiny r2/10 output root: 3 scenarios of 80 steps x 3 robots, split 0 / 1 / 2."""
    root = tmp_path_factory.mktemp("root")
    runs = root / "data/r2/lane_runs"
    for i in range(3):
        sc = LaneScenario.from_seed(10 + i, n_robots=3)
        save_run(runs / f"scenario_{i:03d}.npz", simulate(sc, 80), sc)
    np.savez(root / "data/r2/lane_preprocessing.npz", train_scenarios=np.array([0]), val_scenarios=np.array([1]),
             test_scenarios=np.array([2]))
    return root


def rl_params(root, **kw):
    return validate_params(experiment.RLAgentsParams, {**SMALL, "output_root": str(root), "n_envs": 2,
                                                       "ppo_timesteps": 64, "a2c_timesteps": 100,
                                                       "checkpoint_every": 50, **kw})


@pytest.fixture(scope="module")
def data(root):
    return experiment.load_pose_data(rl_params(root))


def obs_space(data):
    return il.scaled_vec_env(data["pose_test"], 1, episode_length=L).observation_space


@pytest.mark.parametrize("cls, overrides, message", [
    (experiment.RLAgentsParams, dict(n_seeds=0), "parameter 'n_seeds' = 0: Input should be greater than 0"),
    (experiment.RLAgentsParams, dict(ppo_steps=3), "unknown parameter 'ppo_steps'; allowed parameters: seed, n_seeds"),
    (experiment.RLAgentsParams, dict(resume="yes"), "parameter 'resume' = 'yes'"),
    (experiment.ImitationParams, dict(dagger_beta_end=1.5), "parameter 'dagger_beta_end' = 1.5"),
    (experiment.ImitationParams, dict(bc_lr=-1.0), "bc_lr must be a finite number > 0"),
])
def test_bad_parameters_name_the_problem(cls, overrides, message):
    with pytest.raises(ParameterError) as err:
        validate_params(cls, {"output_root": "x", **overrides})
    assert message in str(err.value)


def test_defaults_and_the_profiles_are_valid():
    for cls, stage in ((experiment.RLAgentsParams, "r2_30_rl_agents"), (experiment.ImitationParams, "r2_40_imitation")):
        params = validate_params(cls, {})
        assert params.output_root == "scratch" and params.episode_length == 150
        for name in ("params.yaml", "params-quick.yaml"):
            section = (yaml.safe_load((ROOT / name).read_text()) or {}).get(stage)
            if section is not None:                 # wired into the pipeline
                validate_params(cls, section)


def test_episode_length_must_fit_the_runs(root):
    with pytest.raises(ValueError, match=r"episode_length=90 needs runs of at least 96 steps, r2/10's have 80: "
                                         r"allowed episode_length <= 74"):
        experiment.load_pose_data(rl_params(root, episode_length=90))


def test_missing_rl_stage_names_it(tmp_path):
    with pytest.raises(FileNotFoundError, match="run the r2_30_rl_agents"):
        experiment.load_agent_policy(tmp_path, "ppo", 0)
    with pytest.raises(FileNotFoundError, match="training.json is missing"):
        experiment.agent_training(tmp_path)


def test_eval_starts_are_fixed_test_start_points(data):
    a = experiment.eval_starts(data["pose_test"], 8, 3, L)
    assert a == experiment.eval_starts(data["pose_test"], 8, 3, L)
    assert a != experiment.eval_starts(data["pose_test"], 8, 4, L)
    assert all(s["scenario"] == 0 and 0 <= s["robot"] < 3 and 5 <= s["start"] <= 80 - 1 - L for s in a)
    assert a[:5] == experiment.eval_starts(data["pose_test"], 5, 3, L)      # a prefix: more episodes, same first ones


def test_evaluation_scores_policies_and_the_expert_alike(data):
    params = rl_params(".")
    starts = experiment.eval_starts(data["pose_test"], 6, 0, L)
    policy = il.make_policy(obs_space(data), 0)
    ep = experiment.evaluate_models({("ppo", 0): policy, ("ppo", 1): policy}, data["pose_test"], starts, params)
    assert len(ep) == 3 * 6 and set(ep["model"]) == {"ppo", experiment.EXPERT_ROW}
    expert = ep[ep["model"] == experiment.EXPERT_ROW]
    np.testing.assert_allclose(expert["reward"], expert_replay_score(episode_length=L), rtol=1e-9)
    assert expert["full_length"].all()
    assert ep[["scenario", "robot", "start"]].iloc[:6].to_dict("records") == starts
    # deterministic: the same policy on the same starts gives the same episodes for both "seeds"
    np.testing.assert_array_equal(ep[(ep.model == "ppo") & (ep.seed == 0)]["reward"],
                                  ep[(ep.model == "ppo") & (ep.seed == 1)]["reward"])


def test_summary_statistics():
    rewards = np.array([[10.0, 20.0], [30.0, 40.0], [50.0, 60.0], [70.0, 400.0]])      # (episodes, seeds)
    rows = [{"model": "m", "seed": s, "episode": e, "reward": rewards[e, s], "steps": 5, "full_length": e == 3}
            for s in range(2) for e in range(4)]
    out = experiment.summarise(pd.DataFrame(rows), 288, n_boot=200, seed=0).iloc[0]
    assert out["mean_reward"] == pytest.approx(rewards.mean())
    assert out["iqm_reward"] == pytest.approx(np.mean([30, 40, 50, 60]))          # trim 2 of 8 each end
    assert out["full_length_share"] == pytest.approx(0.25)
    assert out["mean_reward_low"] <= out["mean_reward"] <= out["mean_reward_high"]
    assert (out["n_seeds"], out["episodes"], out["max_reward"]) == (2, 4, 288)


def test_closed_loop_drives_all_robots_with_the_network(data):
    params = rl_params(".")
    ref = experiment.test_reference(data, params)
    policy = il.make_policy(obs_space(data), 0)
    poses = experiment.policy_closed_loop(policy, ref["history"], 3)
    B, N = ref["history"].shape[:2]
    assert (B, N) == (2, 3) and poses.shape == (B, 4, N, 3)
    np.testing.assert_array_equal(poses[:, 0], ref["history"][:, :, -1])
    # step 1 by hand: the network on the normalised history, in policy units, scaled to the box
    from reprolib.lane.pose_env import denormalise_action, normalise_poses

    u = il.policy_actions(policy, normalise_poses(ref["history"]).reshape(B * N, 5, 3))
    step1 = ref["history"][:, :, -1] + denormalise_action(il.to_env_units(u)).reshape(B, N, 3)
    np.testing.assert_allclose(poses[:, 1, :, :2], step1[..., :2])
    study = experiment.closed_loop_study({("bc_rl", 0): policy}, ref, data["track"], params)
    table = experiment.closed_loop_table(study["per_seed"], params)
    assert set(experiment.CLOSED_COLUMNS) <= set(table.columns) and table["closed_verdict"].iloc[0] in ("yes", "~", "no")
    assert study["poses"][("bc_rl", 0)].shape == (2, params.closed_loop_steps + 1, 3, 3)
    with pytest.raises(ValueError, match="the policy observes 5"):
        experiment.policy_closed_loop(policy, ref["history"][:, :, 1:], 2)


def test_fast_closed_loop_equals_the_step_by_step_definition_bit_for_bit(data):
    """policy_closed_loop keeps a normalised window and calls a traced, frozen actor: the poses must be exactly
    those of the plain loop (re-normalise the raw window, eager actor, per-call mode switch) it replaced."""
    from reprolib.lane.pose_env import denormalise_action, normalise_poses
    from reprolib.lane.track import wrap_angle

    ref = experiment.test_reference(data, rl_params("."))
    policy = il.make_policy(obs_space(data), 3)
    hist = np.array(ref["history"], dtype=np.float64)
    B, N, k, _ = hist.shape
    plain = [hist[:, :, -1].copy()]
    for _ in range(40):
        u = il.policy_actions(policy, normalise_poses(hist).reshape(B * N, k, 3))
        pose = hist[:, :, -1] + denormalise_action(il.to_env_units(u)).reshape(B, N, 3)
        pose[..., 2] = wrap_angle(pose[..., 2])
        hist[:, :, :-1] = hist[:, :, 1:]
        hist[:, :, -1] = pose
        plain.append(pose)
    np.testing.assert_array_equal(experiment.policy_closed_loop(policy, ref["history"], 40), np.stack(plain, axis=1))
    for mode in (True, False):                                        # the caller's mode is restored
        policy.set_training_mode(mode)
        experiment.policy_closed_loop(policy, ref["history"], 2)
        assert policy.training is mode


def test_compiled_actor_is_the_eager_actor_and_falls_back_when_it_cannot_be(data, monkeypatch):
    import torch

    policy = il.make_policy(obs_space(data), 1)
    obs = np.random.default_rng(0).uniform(0, 1, (20, 5, 3))
    with il.evaluating(policy):
        actor = il.compiled_actor(policy, obs)
        assert isinstance(actor, torch.jit.ScriptModule)
        for seed in range(3):
            x = torch.as_tensor(np.random.default_rng(seed).uniform(0, 1, (20, 5, 3)), dtype=torch.float32)
            assert torch.equal(actor(x), il.actor_mean(policy, x))
        assert il.compiled_actor(policy, obs) is actor                 # kept while the weights are unchanged
        with torch.no_grad():
            policy.action_net.weight.add_(0.1)                         # an in-place update (as an optimiser step)
        retraced = il.compiled_actor(policy, obs)
        assert retraced is not actor
        x = torch.as_tensor(obs, dtype=torch.float32)
        assert torch.equal(retraced(x), il.actor_mean(policy, x))
        monkeypatch.setattr(torch.jit, "trace", lambda *a, **kw: (_ for _ in ()).throw(RuntimeError("untraceable")))
        other = il.make_policy(obs_space(data), 2)
        eager = il.compiled_actor(other, obs)
        assert not isinstance(eager, torch.jit.ScriptModule)
        np.testing.assert_array_equal(il.mean_actions(other, obs, eager), il.policy_actions(other, obs))


def test_checkpoints_resume_and_reset(root, data):
    ckpt = Path(root) / experiment.CHECKPOINT_DIR / "a2c_seed0"
    first = experiment.train_agent("a2c", rl_params(root, a2c_timesteps=60), data, 0)
    assert first["timesteps"] == 60 and first["resumed_from"] == 0
    assert experiment.latest_checkpoint(ckpt) == 60 and (ckpt / "model_50_steps.zip").exists()
    second = experiment.train_agent("a2c", rl_params(root, a2c_timesteps=120, resume=True), data, 0)
    assert second["resumed_from"] == 60 and second["timesteps"] == 120
    assert len(second["curve"]) >= len(first["curve"])
    pd.testing.assert_frame_equal(second["curve"].iloc[:len(first["curve"])], first["curve"])
    assert second["seconds"] >= first["seconds"]
    done = experiment.train_agent("a2c", rl_params(root, a2c_timesteps=120, resume=True), data, 0)
    assert done["resumed_from"] == 120 and done["seconds"] == pytest.approx(second["seconds"])   # nothing left to learn
    # another configuration never resumes: its checkpoints are deleted
    other = experiment.train_agent("a2c", rl_params(root, a2c_timesteps=60, resume=True, episode_length=30), data, 0)
    assert other["resumed_from"] == 0 and experiment.latest_checkpoint(ckpt) == 60
    assert json.loads((ckpt / "config.json").read_text())["episode_length"] == 30
    # resume=False retrains from scratch
    fresh = experiment.train_agent("a2c", rl_params(root, a2c_timesteps=60), data, 0)
    assert fresh["resumed_from"] == 0
    with pytest.raises(ValueError, match="unknown algorithm 'sac'; allowed: ppo, a2c"):
        experiment.train_agent("sac", rl_params(root), data, 0)


def test_agents_save_and_load(root, data, tmp_path):
    res = experiment.train_agent("a2c", rl_params(root, a2c_timesteps=20), data, 0)
    experiment.save_agents({("a2c", 0): res}, tmp_path)
    card = experiment.agent_training(tmp_path)
    assert card[["algo", "seed", "timesteps", "n_history"]].iloc[0].tolist() == ["a2c", 0, 20, 5]
    policy = experiment.load_agent_policy(tmp_path, "a2c", 0)
    obs = il.simulator_demonstrations(data["pose_test"]).obs[:5]
    np.testing.assert_allclose(il.policy_actions(policy, obs), il.policy_actions(res["model"].policy, obs), atol=1e-7)
    curves = experiment.learning_curves({("a2c", 0): res}, bins=4)
    assert len(curves) == 4 and curves["episodes"].sum() == len(res["curve"]) and curves["timesteps"].iloc[-1] == 20


def test_imitation_study_runs_every_model(root, data):
    params = validate_params(experiment.ImitationParams, {**SMALL, "output_root": str(root), "bc_epochs": 1,
                                                          "rl_expert_episodes": 2, "dagger_rounds": 2,
                                                          "dagger_episodes_per_round": 2, "dagger_epochs": 1})
    rl = il.make_policy(obs_space(data), 9)
    study = experiment.train_imitation(params, data, rl)
    assert set(study["policies"]) == {(m, 0) for m in (*experiment.BC_MODELS, "dagger")}
    sizes = study["demos"].set_index("expert")
    assert sizes.loc["hybrid", "pairs"] == sizes.loc["simulator", "pairs"] + sizes.loc["rl", "pairs"]
    assert study["rounds"]["round"].tolist() == [0, 1]
    assert set(experiment.bc_curves(study["records"])["model"]) == {*experiment.BC_MODELS, "dagger"}


def _summary(models):
    return pd.DataFrame([{"model": m, "n_seeds": 1, "episodes": 10, "max_reward": 288, "mean_reward": 10.0 * k,
                          "mean_reward_low": 9.0 * k, "mean_reward_high": 11.0 * k, "iqm_reward": 10.0 * k,
                          "full_length_share": 0.1 * k} for k, m in enumerate(models, 1)])


def test_table_5_3_keys_and_both_paper_minutes():
    models = list(experiment.TABLE_5_3_KEYS)
    minutes = {m: float(k) for k, m in enumerate(models, 1)}
    t53 = experiment.r2_table5_3_imitation_comparison(_summary(models), minutes, expert_minutes=100.0)
    paper = pd.read_csv(ROOT / "data/paper_values/r2_table5_3_imitation_comparison.csv")
    assert t53["model"].tolist() == paper["model"].tolist()
    assert list(t53.columns[:4]) == ["model", "mean_reward", "max_reward", "training_time_min"]
    with_expert = dict(zip(t53["model"], t53["training_time_incl_expert_min"]))
    assert with_expert["BC hybrid expert"] == 104.0 and with_expert["BC RL expert"] == 103.0
    assert with_expert["BC WeBots expert"] == 2.0
    beside = experiment.table5_3_beside_paper(t53)
    row = beside.set_index("model").loc["BC hybrid expert"]
    assert str(row["training_time_min (paper, Table 5.3)"]) == "126" and row["training_time_min (paper, Table 6.1)"] == 136
    assert str(beside.set_index("model").loc["IL (DAgger)", "training_time_min (paper, Table 5.3)"]) == "136"
    with pytest.raises(ValueError, match=r"Table 5.3 needs evaluations and training minutes of \['dagger'\]"):
        experiment.r2_table5_3_imitation_comparison(_summary(models[:-1]), minutes, 1.0)


def test_metrics_carry_the_registry_names():
    models = [*experiment.TABLE_5_3_KEYS, experiment.EXPERT_ROW]
    summary = _summary(models)
    closed = pd.DataFrame([{"model": m, **{c: 0.5 for c in experiment.CLOSED_COLUMNS}, "closed_verdict": "no"}
                           for m in models])
    params = validate_params(experiment.ImitationParams, {})
    m = experiment.il_metrics(params, summary, closed)
    for key in experiment.HEADLINE_IL:
        assert key in m
    assert m["mean_reward_bc_hybrid"] == 40.0 and m["bc_hybrid_and_rl_beat_bc_webots"] == 1
    assert m["bc_hybrid_best"] == 0 and m["reward_webots_expert"] == 60.0
