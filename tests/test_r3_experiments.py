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


def paper_row(vehicle, episodes, workers, step_s):
    return {"vehicle": vehicle, "episodes_to_converge": episodes, "n_workers": workers, "step_s": step_s,
            "elapsed_to_converge_s": 1.0}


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


def test_collapse_table_flags_saturated_runs_that_lost_their_reward():
    from reprolib.experiments.r3_results import collapse_table, episodes_to_level

    n = 300
    good = pd.DataFrame({"scaled_reward": np.r_[np.zeros(100), np.ones(200)], "mean_abs_action": np.full(n, 0.5)})
    lost = pd.DataFrame({"scaled_reward": np.r_[np.zeros(100), np.ones(100), np.full(100, 0.2)],
                         "mean_abs_action": np.r_[np.full(200, 0.6), np.full(100, 1.0)]})
    table = collapse_table({("a", 0): good, ("b", 0): lost}).set_index("run")
    assert not table.collapsed["a"] and table.collapsed["b"]
    assert table.loc["a", "episodes_to_0.8"] == episodes_to_level(good.scaled_reward, 0.8) == 140
    assert table.loc["b", "peak_moving_average"] == 1.0 and table.loc["b", "plateau"] == pytest.approx(0.2)


def test_stability_variants_change_one_setting_of_table_1():
    from reprolib.experiments import r3_a3c_stability as S
    base = E.config_for(E.SPECS["ship_straight"], 3, 2, 50)
    assert S.variant_config("table1", 3, 50, 2) == base
    assert S.variant_config("actor_lr_1e-4", 3, 50, 2) == dataclasses.replace(base, actor_lr=1e-4)
    assert S.variant_config("lock_updates", 3, 50, 2) == dataclasses.replace(base, lock_updates=True)
    assert S.variant_config("one_worker", 3, 50, 2) == dataclasses.replace(base, n_workers=1)
    with pytest.raises(ValueError, match="unknown variant 'adam'; allowed: table1, actor_lr_1e-4"):
        S.variant_config("adam", 0, 50, 2)


def test_stability_tables_count_levels_saturation_and_collapse():
    from reprolib.experiments import r3_a3c_stability as S
    n = 300
    curves = {("table1", 0): (np.r_[np.full(150, 0.9), np.full(150, 0.1)], 1.0),   # learned, then saturated
              ("table1", 1): (np.full(n, 0.95), 0.5),                                       # learned
              ("one_worker", 0): (np.full(n, 0.2), 0.99)}                                   # never learned, saturated
    records = pd.concat([pd.DataFrame({"variant": v, "seed": s, "scaled_reward": r, "mean_abs_action": a,
                                       "cpu_s": 0.5e-3, "step_s": 1e-3}) for (v, s), (r, a) in curves.items()])
    runs = S.run_table(records)
    assert list(runs.variant) == ["table1", "table1", "one_worker"]
    assert list(runs.saturated) == [True, False, True] and list(runs.collapsed) == [True, False, False]
    assert runs["episodes_to_0.8"].notna().tolist() == [True, True, False]
    np.testing.assert_allclose(runs.cpu_share, 0.5)
    summary = S.variant_summary(runs).set_index("variant")
    assert summary.loc["table1", ["runs", "reach_level", "saturated", "collapsed"]].tolist() == [2, 2, 1, 1]
    assert summary.loc["one_worker", ["runs", "reach_level", "saturated", "collapsed"]].tolist() == [1, 0, 1, 0]
    assert summary.loc["table1", "plateau_mean"] == pytest.approx((0.1 + 0.95) / 2)
