"""R3 experiment machinery: convergence rule, section 5.5's arithmetic, runs on disk, performance metrics."""
import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from reprolib.experiments import r3_path_following as E
from reprolib.experiments.r3_vehicles import a3c_facts


def test_moving_average_and_convergence_rule():
    np.testing.assert_allclose(E.moving_average([1, 2, 3, 4], window=2), [1, 1.5, 2.5, 3.5])
    curve = np.r_[np.zeros(100), np.ones(200)]
    assert E.plateau(curve) == 1.0
    # window 50: the moving average first reaches 0.95 when 48 of the last 50 are ones -> episode 148
    assert E.convergence_episode(curve, target=1.0) == 148
    assert math.isnan(E.convergence_episode(np.zeros(80), target=1.0))
    # a curve that starts high: the first window - 1 episodes are not eligible
    assert E.convergence_episode(np.ones(60), target=1.0) == 50


def paper_row(vehicle, episodes, workers, step_s, seed=0, collapsed=False):
    return {"vehicle": vehicle, "episodes_to_converge": episodes, "n_workers": workers, "step_s": step_s,
            "elapsed_to_converge_s": 1.0, "seed": seed, "collapsed": collapsed}


def test_transfer_timing_reproduces_the_reports_arithmetic():
    """Fed the report's own episode counts, workers and per-step costs, section 5.5's numbers come out."""
    paper = E.paper_table("r3_transfer_learning_timing")
    ship_step = 1260 / (500 * 300 / 8)
    table = E.transfer_timing(pd.DataFrame([paper_row("car", 400, 3, 0.32)]),
                              pd.DataFrame([paper_row("ship", 500, 8, ship_step)]),
                              pd.DataFrame([paper_row("car", 100, 3, 0.32)]), {"car": 0.32, "ship": ship_step}, paper)
    assert table.scenario.tolist() == paper.scenario.tolist()
    np.testing.assert_allclose(table.total_time_s, [12800, 1260, 3200, 4460])
    np.testing.assert_allclose(table.paper_priced_total_s, [12800, 1260, 3200, 4460])
    np.testing.assert_allclose(table.steps_per_thread[:3], [40000, 18750, 10000])
    assert E.speedups(table)["transfer_speedup_formula"] == pytest.approx(12800 / 4460)   # the report's 2.9


def test_transfer_timing_uses_healthy_runs_only():
    paper = E.paper_table("r3_transfer_learning_timing")
    car = pd.DataFrame([paper_row("car", 400, 3, 0.32, seed=0), paper_row("car", 60, 3, 0.32, seed=1, collapsed=True)])
    ship = pd.DataFrame([paper_row("ship", 500, 8, 0.1, seed=0, collapsed=True)])
    table = E.transfer_timing(car, ship, pd.DataFrame([paper_row("car", 100, 3, 0.32)]), {"car": 0.32, "ship": 0.1}, paper)
    assert table.episodes.iloc[0] == 400 and table.n_seeds.iloc[0] == 1        # the collapsed seed 1 is left out
    assert table.runs_used.iloc[0] == "healthy seeds 0 of 2" and table.runs_used.iloc[1] == "healthy seeds none of 1"
    assert np.isnan(table.episodes.iloc[1]) and np.isnan(table.total_time_s.iloc[3])   # no healthy ship run: no total


def test_split_timing_and_curves_table():
    rows = pd.DataFrame([{"run": "a", "seed": 0, "plateau": 0.9, "elapsed_to_converge_s": 5.0, "elapsed_s": 9.0,
                          "step_s": 0.01, "cpu_share": 0.5},
                         {"run": "b", "seed": 1, "plateau": 0.8, "elapsed_to_converge_s": 6.0, "elapsed_s": 8.0,
                          "step_s": 0.02, "cpu_share": 1.0}])
    results, timing = E.split_timing(rows)
    assert list(results.columns) == ["run", "seed", "plateau"]
    assert list(timing.columns) == ["run", "seed", *E.TIMING_COLUMNS]
    assert E.timing_metrics(timing)["b_cpu_share"] == 1.0 and len(E.timing_metrics(timing)) == 8
    records = {("car_straight", 0): pd.DataFrame({"scaled_reward": [0.0, 1.0, 1.0]}),
               ("car_curved", 0): pd.DataFrame({"scaled_reward": [1.0]})}
    curves = E.curves_table(records, window=2)
    assert list(curves.columns) == ["episode", "car_straight_seed0", "car_curved_seed0"]
    assert curves.episode.tolist() == [1, 2, 3]
    np.testing.assert_allclose(curves.car_straight_seed0, [0.0, 0.5, 1.0])
    assert curves.car_curved_seed0.isna().tolist() == [False, True, True]   # padded: empty cells in the CSV
    assert "deterministic" in E.repeatability_note(1) and "different runs" in E.repeatability_note(2)


def test_result_facts_put_the_time_facts_apart():
    from reprolib.experiments.r3_results import OURS, result_facts
    timed = {"transfer_speedup_formula", "car_over_ship_step_1", "car_over_ship_time_to_master"}
    metrics = {metric: 1.0 for metric, _ in OURS.values() if metric not in timed}
    facts, facts_timing = result_facts(metrics, {k: 2.0 for k in timed})
    assert set(facts_timing.our_metric) == timed and (facts_timing.value == 2.0).all()
    assert not set(facts.our_metric) & timed and len(facts) + len(facts_timing) == len(E.paper_table("r3_results_facts"))


def test_run_spec_validation_and_env_kwargs():
    with pytest.raises(ValueError, match="allowed: car, ship"):
        E.RunSpec("x", "boat")
    with pytest.raises(ValueError, match="allowed: straight, curved"):
        E.RunSpec("x", "car", path="zigzag")
    assert "dt" not in E.SPECS["car_straight"].env_kwargs
    assert E.SPECS["ship_straight_1s"].env_kwargs["dt"] == 1.0
    assert E.SPECS["ship_straight"].e_scale == 200.0
    assert E.SPECS["car_finetune"].init_from == "ship_straight"


def test_train_run_errors(tmp_path):
    with pytest.raises(ValueError, match="episodes"):
        E.train_run(E.SPECS["ship_straight"], 0, 0, 1, tmp_path)
    with pytest.raises(FileNotFoundError, match="ship_straight seed 0"):
        E.train_run(E.SPECS["car_finetune"], 0, 2, 1, tmp_path)
    with pytest.raises(FileNotFoundError, match="run its stage first"):
        E.load_records(tmp_path, "car_straight", 0)


def test_train_run_writes_records_snapshots_and_a_loadable_actor(tmp_path):
    spec = E.RunSpec("tiny_ship", "ship")
    records = E.train_run(spec, 3, 4, 1, tmp_path, snapshot_every=2, progress=False)
    assert len(records) == 4 and (records.run == "tiny_ship").all() and (records.seed == 3).all()
    assert records.elapsed_s.is_monotonic_increasing
    assert list(E.snapshots(tmp_path, "tiny_ship", 3)) == [0, 2, 4]
    pd.testing.assert_frame_equal(E.load_records(tmp_path, "tiny_ship", 3), records, check_dtype=False)
    actor = E.final_actor(tmp_path, "tiny_ship", 3)
    last = E.load_actor_weights(E.snapshots(tmp_path, "tiny_ship", 3)[4])
    assert all(np.array_equal(a, b) for a, b in zip(actor.state_dict().values(), last.state_dict().values()))
    # the wall clock is kept apart, so with one worker a rerun leaves every other file byte-identical
    out = E.run_dir(tmp_path, "tiny_ship", 3)
    assert not set(E.EPISODE_TIMING) & set(pd.read_csv(out / "episodes.csv").columns)
    assert list(pd.read_csv(out / "episodes_timing.csv").columns) == [*E.RECORD_KEYS, *E.EPISODE_TIMING]
    first = {p.name: p.read_bytes() for p in out.iterdir() if p.name != "episodes_timing.csv"}
    again = E.train_run(spec, 3, 4, 1, tmp_path, snapshot_every=2, progress=False)
    np.testing.assert_array_equal(again.reward, records.reward)
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name != "episodes_timing.csv"} == first


def test_performance_metrics_detect_circling_and_chatter():
    n = 100
    t = np.arange(n)
    psi = np.linspace(0, 4 * np.pi, n)          # two full turns
    log = pd.DataFrame({"e_m": np.r_[np.full(50, 3.0), np.full(50, 1.0)], "action_0": np.where(t % 2, 1.0, -1.0),
                        "actual_rad": np.zeros(n), "psi_rad": psi, "reward": np.ones(n), "index": np.full(n, 5)})
    m = E.performance_metrics(log, E.SPECS["car_straight"], n_path_points=101)
    assert m["settled_mean_abs_e_m"] == 1.0 and m["max_abs_e_m"] == 3.0
    assert m["chatter"] == pytest.approx((1 + 2 * 99) / 100)   # |a0 - 0| then |+-2| per step
    assert m["actual_chatter"] == 0 and m["share_full_command"] == 1.0
    assert m["total_turn_deg"] == pytest.approx(720.0)
    assert m["path_progress"] == pytest.approx(0.05)


def test_a3c_facts_are_table_1():
    facts = a3c_facts()
    assert facts["a3c_actor_width"] == 400 and facts["a3c_critic_width"] == 200
    assert facts["a3c_gamma"] == 0.95 and facts["a3c_entropy_beta"] == 0.01 and facts["a3c_actor_relu"] == 1


def synthetic_records(scaled, saturated, shift=0.1):
    """Episode records with the columns the run diagnosis reads (per-update diagnostics included)."""
    n = len(scaled)
    return pd.DataFrame({"scaled_reward": scaled, "mean_abs_action": np.where(np.asarray(saturated) > 0.5, 1.0, 0.3),
                         "mean_abs_pre_tanh": np.where(np.asarray(saturated) > 0.5, 8.0, 0.5), "mean_sigma": np.full(n, 0.4),
                         "share_saturated": saturated, "update_shift": np.full(n, shift)})


def test_collapse_rule_on_a_saturated_and_a_healthy_log():
    """The one rule reads the logged saturation of the last 100 episodes, not the reward."""
    from reprolib.rl import diagnostics

    n = 300
    healthy = synthetic_records(np.r_[np.zeros(100), np.ones(200)], np.r_[np.full(100, 0.9), np.full(200, 0.03)])
    saturated = synthetic_records(np.full(n, 0.35), np.r_[np.full(200, 0.1), np.full(100, 0.97)])
    assert not diagnostics.collapsed(healthy) and diagnostics.collapsed(saturated)
    assert diagnostics.final_share_saturated(saturated) == pytest.approx(0.97)
    # the threshold is on the last 100 episodes: saturated early and recovered is healthy
    assert not diagnostics.collapsed(synthetic_records(np.ones(n), np.r_[np.ones(200), np.zeros(100)]))
    assert diagnostics.collapsed(synthetic_records(np.ones(n), np.r_[np.zeros(200), np.full(100, 0.5)]))   # at the bound
    with pytest.raises(ValueError, match="share_saturated.*predate"):
        diagnostics.collapsed(pd.DataFrame({"scaled_reward": [1.0]}))


def test_run_diagnosis_flags_collapse_and_success_per_run():
    from reprolib.experiments.r3_results import run_diagnosis

    n = 300
    good = synthetic_records(np.r_[np.zeros(100), np.ones(200)], np.full(n, 0.02), shift=0.05)
    lost = synthetic_records(np.r_[np.zeros(100), np.ones(100), np.full(100, 0.2)], np.r_[np.zeros(200), np.ones(100)], shift=1.0)
    table = run_diagnosis({("table1", "a", 0): good, ("actor_lr_1e-4", "b", 3): lost})
    assert list(table.profile) == ["table1", "actor_lr_1e-4"] and list(table.seed) == [0, 3]
    assert list(table.collapsed) == [False, True] and list(table.reaches_level) == [True, True]
    assert table["episodes_to_0.8"].iloc[0] == E.episodes_to_level(good.scaled_reward, 0.8) == 140
    assert table.peak_moving_average.iloc[1] == 1.0 and table.plateau.iloc[1] == pytest.approx(0.2)
    assert table.early_update_shift.tolist() == [0.05, 1.0] and table.final_mean_abs_pre_tanh.iloc[1] == 8.0


def test_run_spec_a3c_override_reaches_the_config_and_is_validated():
    spec = E.RunSpec("x", "car", a3c={"actor_lr": 1e-4, "n_workers": 1})
    assert spec.a3c == (("actor_lr", 1e-4), ("n_workers", 1))           # normalised, hashable
    config = E.config_for(spec, 0, 2, 10)
    assert config.actor_lr == 1e-4 and config.n_workers == 1 and config.critic_lr == 1e-3
    with pytest.raises(ValueError, match="unknown A3C override.*'actor_learning_rate'.*allowed: n_workers"):
        E.RunSpec("x", "car", a3c={"actor_learning_rate": 1e-4})
    with pytest.raises(ValueError, match="unknown profile 'fast'; allowed: table1, actor_lr_1e-4"):
        E.specs_for("fast")
    with pytest.raises(ValueError, match="unknown penalty_per 'minute'; allowed: step, second"):
        E.RunSpec("x", "car", beta=0.1, penalty_per="minute")


def test_variant_profile_specs_and_run_directories(tmp_path):
    specs = E.specs_for("actor_lr_1e-4")
    assert set(specs) == set(E.SPECS) and all(dict(s.a3c) == {"actor_lr": 1e-4} for s in specs.values())
    assert specs["car_finetune"].init_from == "ship_straight" and specs["car_finetune"].profile == "actor_lr_1e-4"
    assert E.specs_for("table1")["car_straight"] == E.SPECS["car_straight"]
    assert E.run_dir(tmp_path, "car_straight", 2) == tmp_path / "data/r3/car_straight/seed2"
    assert E.run_dir(tmp_path, "car_straight", 2, "actor_lr_1e-4") == tmp_path / "data/r3/actor_lr_1e-4/car_straight/seed2"
    with pytest.raises(FileNotFoundError, match="no runs of car_straight"):
        E.seeds_on_disk(tmp_path, "car_straight", "actor_lr_1e-4")


def test_the_override_reaches_the_optimiser(tmp_path):
    """One update under the variant profile: the shared Adam's actor lr is the override's."""
    from reprolib.rl import a3c

    spec = dataclasses.replace(E.specs_for("actor_lr_1e-4")["ship_straight"], name="tiny")
    a3c.train(E.config_for(spec, 0, 1, 1, checkpoint_dir=str(tmp_path), t_max=300))
    state = a3c.load_checkpoint(a3c.checkpoint_path(tmp_path))
    assert state["actor_opt"]["param_groups"][0]["lr"] == 1e-4
    assert state["critic_opt"]["param_groups"][0]["lr"] == 1e-3


def test_stability_variants_change_one_setting_of_table_1():
    from reprolib.experiments import r3_a3c_stability as S
    base = E.config_for(E.SPECS["ship_straight"], 3, 2, 50)
    assert S.variant_config("table1", 3, 50, 2) == base
    assert S.variant_config("actor_lr_1e-4", 3, 50, 2) == dataclasses.replace(base, actor_lr=1e-4)
    assert S.variant_config("lock_updates", 3, 50, 2) == dataclasses.replace(base, lock_updates=True)
    assert S.variant_config("one_worker", 3, 50, 2) == dataclasses.replace(base, n_workers=1)
    with pytest.raises(ValueError, match="unknown variant 'adam'; allowed: table1, actor_lr_1e-4"):
        S.variant_config("adam", 0, 50, 2)


def test_stability_tables_count_levels_and_collapse():
    from reprolib.experiments import r3_a3c_stability as S
    n = 300
    curves = {("table1", 0): (np.r_[np.full(150, 0.9), np.full(150, 0.1)], np.r_[np.zeros(150), np.ones(150)]),  # learned, collapsed
              ("table1", 1): (np.full(n, 0.95), np.full(n, 0.05)),                                                # learned
              ("one_worker", 0): (np.full(n, 0.2), np.full(n, 0.3))}                                              # never learned
    records = pd.concat([synthetic_records(r, sat).assign(variant=v, seed=s, cpu_s=0.5e-3, step_s=1e-3)
                         for (v, s), (r, sat) in curves.items()])
    runs = S.run_table(records)
    assert list(runs.variant) == ["table1", "table1", "one_worker"]
    assert list(runs.collapsed) == [True, False, False]
    assert runs["episodes_to_0.8"].notna().tolist() == [True, True, False] == runs.reaches_level.tolist()
    np.testing.assert_allclose(runs.cpu_share, 0.5)
    summary = S.variant_summary(runs).set_index("variant")
    assert summary.loc["table1", ["runs", "reach_level", "collapsed"]].tolist() == [2, 2, 1]
    assert summary.loc["one_worker", ["runs", "reach_level", "collapsed"]].tolist() == [1, 0, 0]
    assert summary.loc["table1", "plateau_mean"] == pytest.approx((0.1 + 0.95) / 2)
