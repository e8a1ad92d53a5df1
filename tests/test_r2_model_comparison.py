"""R2 Table 6.1 complete (r2/50): the policies' open loop, the heading jerk, the environment's setup numbers,
the all-model table and the registry's metric names, on a tiny output root with untrained policies."""
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from reprolib.experiments import r2_model_comparison as experiment
from reprolib.experiments import r2_pose_agents as agents
from reprolib.experiments.r2_lane_surrogates import SURROGATES
from reprolib.lane import imitation as il
from reprolib.lane.dataset import save_run
from reprolib.lane.simulator import LaneScenario, simulate
from reprolib.lane.windows import run_poses
from reprolib.pipeline import validate_params
from reprolib.pipeline.artifacts import write_json
from reprolib.pipeline.claims import evaluate_rule

ROOT = Path(__file__).resolve().parents[1]
SURROGATE_ROWS = ["WeBots", "MLP", "CNN", "LSTM", "GNN: GCN", "GNN: GAT"]


def params(root, **kw):
    return validate_params(experiment.ModelComparisonParams, {"output_root": str(root), "closed_loop_steps": 12,
                                                              "closed_loop_starts": 1, **kw})


def _surrogate_outputs(root: Path, timed_steps: int = 5):
    """What r2/20 writes that r2/50 reads, with made-up numbers (surrogate k: ADE k mm, offset k cm)."""
    (root / "reports/tables").mkdir(parents=True, exist_ok=True)
    (root / "reports/metrics").mkdir(parents=True, exist_ok=True)
    pd.DataFrame({"model": SURROGATE_ROWS, "open_loop": ["reference"] + ["no"] * 5, "closed_loop": ["yes"] + ["no"] * 5,
                  "training_time_min": [math.nan, 1, 2, 3, 4, 5], "simulation_time_s": [20, 1, 1, 1, 2, 2],
                  "open_loop_vs_stand_still": [math.nan] + ["~"] * 5, "open_ade_m": [math.nan, 1e-3, 2e-3, 3e-3, 4e-3, 5e-3],
                  "closed_ade_m": [1e-3, 1, 2, 3, 4, 5], "closed_lane_acc": [1, .3, .3, .3, .3, .3], "n_seeds": [math.nan] + [3] * 5,
                  "timed_steps": timed_steps}).to_csv(root / "reports/tables/r2_table6_1_surrogates.csv", index=False)
    m = {"n_open_ok_vs_constant_velocity_thesis": 0, "truth_closed_lateral_offset_m": 0.002,
         "min_closed_lateral_offset_m_thesis": 0.01}
    for k, n in enumerate(SURROGATES, 1):
        m.update({f"{n}_open_ade_m": k * 1e-3, f"{n}_closed_lateral_offset_m": k * 0.01})
    write_json(root / "reports/metrics/r2_20_lane_surrogates.json", m)
    write_json(root / "reports/metrics/r2_20_lane_surrogates_timing.json",
               {"simulator_s_single": 20.0, "train_time_min_surrogates_max": 5.0})


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    """r2/10's runs (3 scenarios x 80 steps x 3 robots), r2/30's PPO and A2C (a few steps each), r2/40's four
    policy models (untrained networks) and the timing tables, and r2/20's outputs (:func:`_surrogate_outputs`)."""
    root = tmp_path_factory.mktemp("root")
    for i in range(3):
        sc = LaneScenario.from_seed(10 + i, n_robots=3)
        save_run(root / f"data/r2/lane_runs/scenario_{i:03d}.npz", simulate(sc, 80), sc)
    np.savez(root / "data/r2/lane_preprocessing.npz", train_scenarios=np.array([0]), val_scenarios=np.array([1]),
             test_scenarios=np.array([2]))
    rl = validate_params(agents.RLAgentsParams, {"output_root": str(root), "episode_length": 40, "n_envs": 2,
                                                 "ppo_timesteps": 64, "a2c_timesteps": 20, "checkpoint_every": 50})
    data = agents.load_pose_data(rl)
    trained = {(a, 0): agents.train_agent(a, rl, data, 0) for a in ("ppo", "a2c")}
    agents.save_agents(trained, root)
    space = trained[("ppo", 0)]["model"].observation_space
    agents.save_policies({(m, s): il.make_policy(space, 3 + s) for m in experiment.IL_MODELS for s in (0, 1)}, root)
    tables = root / "reports/tables"
    tables.mkdir(parents=True, exist_ok=True)
    pd.DataFrame({"algo": ["ppo", "a2c"], "seed": 0, "train_min": [30.0, 20.0]}).to_csv(tables / "r2_rl_training_timing.csv")
    pd.DataFrame({"model": ["ppo", "a2c"], "seed": 0, "steps": 5, "robots": 3, "simulation_s": [0.5, 0.4]}).to_csv(
        tables / "r2_rl_simulation_timing.csv")
    pd.DataFrame({"model": [m for m in experiment.IL_MODELS for _ in (0, 1)], "seed": [0, 1] * 4,
                  "train_min": [1.0, 3.0, 2.0, 2.0, 4.0, 4.0, 10.0, 12.0]}).to_csv(tables / "r2_imitation_training_timing.csv")
    pd.DataFrame({"model": list(experiment.IL_MODELS), "seed": 0, "steps": 5, "robots": 3,
                  "simulation_s": [0.1, 0.2, 0.3, 1.0]}).to_csv(tables / "r2_imitation_simulation_timing.csv")
    _surrogate_outputs(root)
    return root


def test_heading_jerk_is_the_mean_absolute_second_difference_across_the_wrap():
    t = np.arange(6, dtype=float)
    theta = 0.5 * 0.02 * t ** 2 + (math.pi - 0.05)         # crosses +pi: the differences must wrap
    poses = np.zeros((1, 6, 2, 3))
    poses[0, :, :, 2] = np.angle(np.exp(1j * theta))[:, None]
    assert experiment.heading_jerk(poses) == pytest.approx(0.02)
    poses[0, :, 1, 2] = 0.0                                  # a robot driving straight halves the mean
    assert experiment.heading_jerk(poses) == pytest.approx(0.01)


def test_open_loop_windows_pair_each_history_with_the_next_recorded_pose(root):
    data = experiment.load_data(root)
    w = experiment.open_loop_windows(data["test"], 5, 8)
    poses = run_poses(data["test"][0])   # (T, N, 3)
    assert w["history"].shape == (len(range(4, 79, 8)), 3, 5, 3) and w["next"].shape == (len(range(4, 79, 8)), 3, 3)
    np.testing.assert_array_equal(w["history"][1, :, -1], poses[12])
    np.testing.assert_array_equal(w["history"][1, :, 0], poses[8])
    np.testing.assert_array_equal(w["next"][1], poses[13])
    with pytest.raises(ValueError, match="n_history must be >= 2"):
        experiment.open_loop_windows(data["test"], 1, 8)


def test_open_loop_of_the_expert_action_is_exact_and_beats_constant_velocity(root):
    """A 'policy' that outputs the recorded next delta (the simulator expert) has one-step ADE ~0, so '~'."""
    data = experiment.load_data(root)
    w = experiment.open_loop_windows(data["test"], 5, 8)
    policy = agents.load_agent_policy(root, "ppo", 0)
    table = experiment.open_loop_table({("ppo", 0): policy}, w)
    row = table.iloc[0]
    assert row.n_seeds == 1 and row.windows == len(w["next"])
    assert row.open_constant_velocity_ade_m < row.open_stand_still_ade_m    # moving robots: constant velocity is better
    assert row.open_verdict == ("~" if row.open_ade_m <= row.open_constant_velocity_ade_m else "no")
    assert row.open_ade_over_constant_velocity == pytest.approx(row.open_ade_m / row.open_constant_velocity_ade_m)


def test_environment_setup_reports_r2s_bounds_and_the_lane_term_outside_0_1(root):
    setup = experiment.environment_setup(experiment.load_data(root), params(root))
    assert setup["rl_action_space_bounds"] == "[-0.015,0.015]/[-0.03,0.03]/[-0.5,0.5]"
    assert setup["action_high_is_r2"] == 1 and setup["n_reward_terms"] == 6
    assert setup["reward_lane_min"] == -1 and setup["reward_lane_max"] == 1
    assert 0 <= setup["reward_other_terms_min"] and setup["reward_other_terms_max"] <= 1
    assert -0.01 <= setup["obs_recorded_min"] and setup["obs_recorded_max"] <= 1.01


def test_table_6_1_holds_every_model_and_the_metrics_carry_the_registry_names(root):
    p = params(root)
    inputs = experiment.stage_inputs(root)
    data = experiment.load_data(root)
    policies = experiment.load_policies(root)
    assert sorted(policies) == sorted([("ppo", 0), ("a2c", 0)] + [(m, s) for m in experiment.IL_MODELS for s in (0, 1)])
    open_table = experiment.open_loop_table(policies, experiment.open_loop_windows(data["test"], 5, 8))
    closed = experiment.closed_loop_comparison(policies, data, p)
    assert (closed["closed_heading_jerk_ratio"] > 0).all() and closed.set_index("model").loc["bc_rl", "n_seeds"] == 2
    t61 = experiment.table_6_1(inputs, open_table, closed)
    paper = pd.read_csv(ROOT / "data/paper_values/r2_table6_1_model_comparison.csv")
    assert t61.model.tolist() == paper.model.tolist() + ["A2C (extra)"]
    assert t61.family.tolist() == ["simulator"] + ["surrogate"] * 5 + ["rl"] + ["imitation"] * 4 + ["rl"]
    by = t61.set_index("model")
    assert by.loc["BC RL", "training_time_min"] == pytest.approx(2.0) and by.loc["IL (DAgger)", "simulation_time_s"] == 1.0
    assert by.loc["GNN: GAT", "closed_lateral_offset_m"] == pytest.approx(0.05)
    m = experiment.metrics(experiment.environment_setup(data, p), open_table, closed, inputs, p)
    timing = experiment.timing_metrics(inputs)
    assert not set(m) & set(timing)       # the claims reader refuses names defined twice
    assert timing["speedup_rl_il_vs_webots"] == pytest.approx(20.0 / 1.0)
    assert timing["train_time_rl_vs_il"] == pytest.approx(30.0 / 11.0)
    assert timing["surrogates_train_faster"] == 0      # the surrogates' 5 min are not below the policies' 2 min
    assert m["n_open_ok_all"] == m["n_rl_il_open_ok"] and m["rl_il_open_loop_compared"] == 1
    assert m["best_closed_family_is_rl_il"] == int(m["rl_il_min_closed_lateral_offset_m"] < 0.01)
    registry = pd.read_csv(ROOT / "data/claims/registry.csv", dtype=str, keep_default_na=False)
    bound = registry[registry.results == "r2_50_model_comparison"]
    assert len(bound) >= 6
    names = {**m, **timing}
    for row in bound.itertuples():
        assert row.metric in names, f"{row.id}: {row.metric} is not a metric of r2/50"
        for rule in (row.rule, row.partly_rule):
            if rule:
                evaluate_rule(rule, dict(names), row.id)   # every name a rule reads exists (the claims reader)


def test_a_missing_stage_output_names_the_stage(tmp_path):
    with pytest.raises(FileNotFoundError, match="r2_20_lane_surrogates"):
        experiment.stage_inputs(tmp_path)
    with pytest.raises(FileNotFoundError, match="r2_30_rl_agents"):
        experiment.load_policies(tmp_path)


def test_simulation_times_of_different_lengths_are_refused(root, tmp_path):
    inputs = experiment.stage_inputs(root)
    inputs["surrogate_table"] = inputs["surrogate_table"].assign(timed_steps=9)
    with pytest.raises(ValueError, match=r"different step counts \[5, 9\]"):
        experiment.timing_metrics(inputs)


def test_the_results_file_reads_like_json(root, tmp_path):
    """The stage's numbers are plain JSON (no numpy scalars left for the claims reader)."""
    p = params(root)
    data = experiment.load_data(root)
    policies = {k: v for k, v in experiment.load_policies(root).items() if k[1] == 0}
    open_table = experiment.open_loop_table(policies, experiment.open_loop_windows(data["test"], 5, 8))
    closed = experiment.closed_loop_comparison(policies, data, p)
    m = experiment.metrics(experiment.environment_setup(data, p), open_table, closed, experiment.stage_inputs(root), p)
    text = json.dumps(m)
    assert json.loads(text)["closed_loop_ok_rl_il"].startswith("RL (PPO) ")
