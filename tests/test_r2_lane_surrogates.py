"""R2 lane-surrogate stage: parameters, dataset errors, verdict rule, Table 6.1 layout, timing, determinism."""
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from reprolib.experiments import r2_lane_dataset as dataset_stage
from reprolib.experiments import r2_lane_surrogates as experiment
from reprolib.lane.baselines import BASELINES, baseline_closed_loop, padded_history
from reprolib.lane.surrogates import make_surrogate
from reprolib.lane.windows import Scaler, make_windows, run_poses
from reprolib.pipeline import ParameterError, validate_params
from reprolib.pipeline.paper_values import paper_beside_ours

ROOT = Path(__file__).resolve().parents[1]
TINY = {"seed": 3, "n_seeds": 1, "epochs": 2, "patience": 1, "batch_size": 8, "cv_n_past": [1, 2], "cv_n_future": [1],
        "cv_folds": 2, "cv_epochs": 1, "gat_epochs": 2, "gat_lr_step_epochs": 1, "cv_steps": 8, "closed_loop_steps": 10,
        "closed_loop_starts": 2, "fix_models": ["mlp", "gat"], "fix_noise_m": [0.005], "fix_noise_rad": [0.01],
        "fix_horizons": [2, 3], "fix_epochs": 2, "fix_ramp_epochs": 1, "fix_n_seeds": 1, "timing_steps": 4,
        "timing_scenes": 3}


def ns(**overrides):
    return {**TINY, "output_root": "x", **overrides}


@pytest.mark.parametrize("overrides, message", [
    ({"n_seeds": 0}, "parameter 'n_seeds' = 0: Input should be greater than 0"),
    ({"cv_n_past": [1, 1]}, "grid values must be unique"),
    ({"cv_n_future": []}, "parameter 'cv_n_future' = []: List should have at least 1 item"),
    ({"cv_n_past": [0, 2]}, "parameter 'cv_n_past.0' = 0: Input should be greater than 0"),
    ({"cv_model": "rnn"}, "Input should be 'mlp', 'cnn', 'lstm_matrix', 'lstm', 'gcn' or 'gat'"),
    ({"cv_model": "residual_mlp"}, "Input should be 'mlp', 'cnn', 'lstm_matrix', 'lstm', 'gcn' or 'gat'"),
    ({"cv_folds": 1}, "parameter 'cv_folds' = 1: Input should be greater than or equal to 2"),
    ({"fix_noise_m": [0.0], "fix_noise_rad": [0.0], "fix_horizons": [1, 20]},
     "a fix cell with noise 0 m / 0 rad and horizon 1 trains the baseline again: allowed are fix_horizons > 1"),
    ({"n_seeds": 2, "fix_n_seeds": 3}, "fix_n_seeds must be <= n_seeds = 2"),
    ({"n_seeds": 3, "gat_n_seeds": 1, "fix_n_seeds": 2}, "fix_n_seeds must be <= gat_n_seeds = 1 with the GAT in fix_models"),
    ({"n_seeds": 2, "gat_n_seeds": 3}, "gat_n_seeds must be <= n_seeds = 2, got 3"),
    ({"fix_noise_m": [0.02, 0.05], "fix_noise_rad": [0.05]},
     "fix_noise_rad must pair with fix_noise_m: 2 value(s) allowed, got 1"),
    ({"fix_models": ["mlp", "rnn"]}, "parameter 'fix_models.1' = 'rnn': Input should be 'mlp', 'cnn', 'lstm_matrix'"),
    ({"fix_horizons": [20, 20]}, "grid values must be unique, got [20, 20]"),
    ({"fix_noise_m": [-0.01]}, "parameter 'fix_noise_m.0' = -0.01: Input should be greater than or equal to 0"),
    ({"gat_lr_gamma": 0.0}, "parameter 'gat_lr_gamma' = 0.0: Input should be greater than 0"),
    ({"min_rel_improvement": 1.0}, "parameter 'min_rel_improvement' = 1.0: Input should be less than 1"),
    ({"patience": 0}, "parameter 'patience' = 0: Input should be greater than 0"),
    ({"lr": -1.0}, "parameter 'lr' = -1.0: Input should be greater than 0"),
    ({"n_epochs": 3}, "unknown parameter 'n_epochs'; allowed parameters: seed, n_seeds, epochs"),
])
def test_bad_parameters_name_the_problem(overrides, message):
    with pytest.raises(ParameterError) as err:
        validate_params(experiment.LaneSurrogatesParams, ns(**overrides))
    assert message in str(err.value)


def test_grids_are_lists():
    params = validate_params(experiment.LaneSurrogatesParams, ns(cv_n_past=[1, 2, 4, 8], cv_n_future=[3]))
    assert params.cv_n_past == [1, 2, 4, 8] and params.cv_n_future == [3]
    with pytest.raises(ParameterError, match="parameter 'cv_n_past' = '1,2': Input should be a valid list"):
        validate_params(experiment.LaneSurrogatesParams, ns(cv_n_past="1,2"))


def test_defaults_and_the_profiles_are_valid():
    params = validate_params(experiment.LaneSurrogatesParams, {})
    assert params.output_root == "scratch" and params.cv_n_past == [1, 4]
    for name in ("params.yaml", "params-quick.yaml"):
        section = (yaml.safe_load((ROOT / name).read_text()) or {}).get("r2_20_lane_surrogates")
        if section is not None:                     # wired into the pipeline
            full = {**yaml.safe_load((ROOT / "params.yaml").read_text())["r2_20_lane_surrogates"], **section}
            validate_params(experiment.LaneSurrogatesParams, full)


def test_missing_dataset_names_the_stage(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"r2_10_lane_dataset \(notebooks/r2/10_lane_dataset.ipynb\)"):
        experiment.load_dataset(tmp_path)
    prep = tmp_path / "data" / f"{dataset_stage.PREPROCESSING}.npz"
    prep.parent.mkdir(parents=True)
    np.savez(prep, train_scenarios=[0], val_scenarios=[1], test_scenarios=[2])
    with pytest.raises(FileNotFoundError, match="scenario_000.npz.*r2_10_lane_dataset"):
        experiment.load_dataset(tmp_path)
    with pytest.raises(FileNotFoundError, match="r2_20_lane_surrogates"):
        experiment.load_models(tmp_path)


@pytest.mark.parametrize("lane_acc, ade_m, verdict", [
    (0.95, 0.05, "yes"), (0.9, experiment.CLOSED_LOOP_MAX_ADE_M, "yes"), (0.95, 0.5, "~"), (0.5, 0.05, "~"),
    (0.5, 0.5, "no"), (math.nan, math.nan, "no"), (0.99, math.inf, "~"),
])
def test_closed_loop_verdict_rule(lane_acc, ade_m, verdict):
    assert experiment.closed_loop_verdict(lane_acc, ade_m) == verdict


def test_open_loop_verdict_rule():
    still = 0.01
    assert experiment.open_loop_verdict(0.25 * still, still) == "~"
    assert experiment.open_loop_verdict(0.3 * still, still) == "no"
    assert experiment.open_loop_verdict(math.nan, still) == "no"
    cv = 0.001                                    # the stricter rule: at most constant velocity's one-step ADE
    assert experiment.open_loop_verdict(cv, cv, experiment.OPEN_LOOP_MAX_OVER_CONSTANT_VELOCITY) == "~"
    assert experiment.open_loop_verdict(1.01 * cv, cv, experiment.OPEN_LOOP_MAX_OVER_CONSTANT_VELOCITY) == "no"


def test_cv_choice_rule_prefers_finite_closed_loop_then_open_loop():
    cv = pd.DataFrame({"n_past": [1, 1, 2, 2, 4, 4], "n_future": [1, 1, 1, 1, 1, 1], "fold": [0, 1] * 3,
                       "open_ade_m": [0.001, 0.001, 0.002, 0.002, 0.003, 0.003],
                       "closed_ade_m": [math.inf, 0.1, 0.2, 0.2, 0.2, 0.2], "closed_lane_acc": [0.5] * 6})
    s = experiment.cv_summary(cv)
    assert experiment.chosen_nm(s) == (2, 1)          # n=1 diverged in one fold; n=2 ties n=4 but has the lower open ADE
    assert list(s.sort_values("rank")["n_past"]) == [2, 4, 1]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A tiny r2/10 dataset (3 scenarios x 40 steps x 6 robots) and the whole study on it, twice with one seed."""
    root = tmp_path_factory.mktemp("r2s")
    dparams = dataset_stage.LaneDatasetParams(seed=1, n_scenarios=3, n_steps=40, n_robots=6, output_root=str(root))
    scenarios = dataset_stage.generate(dparams)
    prep = dataset_stage.analyse(dparams, scenarios)["preprocessing"]
    np.savez(root / "data" / f"{dataset_stage.PREPROCESSING}.npz", **prep)
    params = experiment.LaneSurrogatesParams(**TINY, output_root=str(root))
    data = experiment.load_dataset(root)
    out = {"root": root, "params": params, "data": data}
    for key in ("a", "b"):
        cv = experiment.cross_validate(params, data, progress=False)
        cv_sum = experiment.cv_summary(cv)
        study = experiment.train_and_evaluate(params, data, *experiment.chosen_nm(cv_sum), progress=False)
        per_seed = experiment.per_seed_table(study)
        out[key] = {"cv": cv, "cv_sum": cv_sum, "study": study, "per_seed": per_seed,
                    "summary": experiment.summarise(per_seed)}
    a = out["a"]
    sim_ref = experiment.simulator_reference(data, params)
    baselines, _ = experiment.baselines_table(data, a["study"], params, sim_ref)
    fix = experiment.fix_study(params, data, a["study"], progress=False)
    fix_summary = experiment.summarise(experiment.per_seed_table(fix, "fix"))
    models = {n: a["study"]["models"][(n, params.seed)] for n in experiment.TIMED}
    times = experiment.timing(models, params.timing_steps, params.timing_scenes, params.seed)
    a.update(sim_ref=sim_ref, baselines=baselines, fix=fix, fix_summary=fix_summary, models=models, times=times,
             fix_table=experiment.fix_table(a["summary"], fix_summary),
             table=experiment.table_6_1(a["summary"], times, sim_ref),
             metrics=experiment.metrics(params, a["summary"], fix_summary, a["cv_sum"], baselines, fix["names"], sim_ref),
             timings=experiment.timing_metrics(a["summary"], times))
    return out


TABLE_KEYS = {"cv": ["model", "n_past", "n_future", "fold"], "per_seed": ["surrogate", "model", "variant", "seed"],
              "summary": ["surrogate", "variant"]}


@pytest.mark.parametrize("table", TABLE_KEYS)
def test_same_seed_same_results_and_the_wall_clock_apart(tiny, table):
    """The result part of a table is equal across two runs with one seed; its timing twin has the training seconds."""
    keys = TABLE_KEYS[table]
    (ra, ta), (rb, _) = (dataset_stage.split_timing(tiny[r][table], keys) for r in "ab")
    pd.testing.assert_frame_equal(ra, rb)
    assert not set(ra.columns) & set(dataset_stage.TIMING_COLUMNS)
    assert list(ta.columns[:len(keys)]) == keys and (ta["train_s"] > 0).all()


def test_cv_grid_and_surrogates_are_complete(tiny):
    a = tiny["a"]
    assert list(a["summary"]["surrogate"]) == list(experiment.MODELS)
    assert len(a["cv"]) == 2 * 1 * 2 and a["cv_sum"]["chosen"].sum() == 1


def test_table_6_1_has_the_paper_keys_and_columns(tiny):
    t = tiny["a"]["table"]
    paper = pd.read_csv(ROOT / "data/paper_values" / f"{experiment.TABLE_6_1}.csv", dtype=str, keep_default_na=False)
    spec = yaml.safe_load((ROOT / "data/paper_values/tables.yaml").read_text())[experiment.TABLE_6_1]
    assert list(t["model"]) == list(paper["model"][:6]) == ["WeBots", "MLP", "CNN", "LSTM", "GNN: GCN", "GNN: GAT"]
    assert list(t.columns[:5]) == spec["keys"] + spec["metrics"]
    assert set(t["closed_loop"][1:]) <= {"yes", "~", "no"} and set(t["open_loop"][1:]) <= {"~", "no"}
    assert t.loc[0, "closed_loop"] == experiment.closed_loop_verdict(tiny["a"]["sim_ref"]["closed_lane_acc"],
                                                                     tiny["a"]["sim_ref"]["closed_ade_m"])
    merged = paper_beside_ours(paper, t.astype(str), spec["keys"], spec["metrics"])
    assert list(merged["model"][:6]) == list(t["model"])
    assert (t["simulation_time_s"] > 0).all() and (t["training_time_min"][1:] > 0).all()


def test_timing_positive_and_graph_time_only_for_gnns(tiny):
    t = tiny["a"]["times"].set_index("surrogate")
    assert list(t["model"]) == ["WeBots", "MLP", "CNN", "LSTM", "LSTM (per robot, extra)", "GNN: GCN", "GNN: GAT"]
    assert list(t.index[1:]) == list(experiment.TIMED)
    assert (t[["single_s", "batched_s", "batched_per_scene_s", "speedup_single", "speedup_batched"]] > 0).all().all()
    for name in experiment.TIMED:
        graph = t.loc[name, ["single_graph_s", "batched_graph_s"]]
        assert (graph > 0).all() if name in experiment.GRAPH else (graph == 0).all(), name
        assert 0 < t.loc[name, "single_forward_s"]
    assert t.loc["simulator (PyBullet)", "batched_source"].startswith("computed")  # no simulator batch is run
    assert (t.loc[list(experiment.TIMED), "batched_source"] == "measured").all()
    goals = experiment.speed_goals(tiny["a"]["times"])
    assert set(goals) == set(experiment.SPEED_GOALS) and all(g["fraction"] > 0 for g in goals.values())
    with pytest.raises(ValueError, match="n_steps must be an integer >= 1"):
        experiment.timing(tiny["a"]["models"], 0, 3)


def test_metrics_and_timings_cover_the_claim_names_apart(tiny):
    m, t = tiny["a"]["metrics"], tiny["a"]["timings"]
    for name in experiment.MODELS:
        assert {f"{name}_{k}" for k in ("open_ade_m", "closed_ade_m", "closed_lane_acc", "faithful", "epochs_run",
                                        "best_epoch", "open_ok_vs_constant_velocity", "closed_lateral_offset_m")} <= set(m)
        assert {f"{name}_{k}" for k in ("train_s", "train_min", "train_s_per_epoch")} <= set(t)
    for name in experiment.TIMED:
        assert {f"{name}_{k}" for k in ("sim_s_single", "speedup_single", "speedup_batched")} <= set(t)
    assert not set(m) & set(t)
    assert not [k for k in m if re.search(r"(_train_s|_train_min|_sim_s|speedup|graph_s|graph_share|time_s)", k)]
    assert set(experiment.HEADLINE) <= set(m) and 3 <= len(experiment.HEADLINE) <= 6
    registry = pd.read_csv(ROOT / "data/claims/registry.csv", dtype=str, keep_default_na=False)
    rows = registry[registry["results"] == "r2_20_lane_surrogates"]
    names = set(re.findall(r"[A-Za-z_]\w*", " ".join(rows[["metric", "rule", "partly_rule"]].to_numpy().ravel())))
    assert names - {"and", "or", "not", "abs", "min", "max"} <= set(m) | set(t)
    assert all(isinstance(v, (int, float, str)) for v in {**m, **t}.values())
    assert m["fix_non_graph_model"] in experiment.NON_GRAPH
    for key in ("min_open_ade_over_constant_velocity", "min_open_ade_over_constant_turn_rate", "n_open_ok_vs_constant_velocity",
                "constant_turn_rate_closed_ade_m", "min_closed_ade_over_best_baseline", "truth_closed_lateral_offset_m",
                *(f"{n}_{c}" for n in experiment.MODELS for c in experiment.SEPARATING_COLUMNS)):
        assert key in m, key
    # aggregates without a suffix keep their members of before issue 13 (the per-robot LSTM), *_thesis R2's rows
    for names, suffix in ((experiment.LEGACY, ""), (experiment.THESIS, "_thesis")):
        assert m[f"min_open_ade_over_constant_velocity{suffix}"] == min(m[f"{n}_open_ade_over_constant_velocity"] for n in names)
        assert m[f"n_open_ok_vs_constant_velocity{suffix}"] == sum(m[f"{n}_open_ade_over_constant_velocity"] <= 1 for n in names)
        assert m[f"n_closed_faithful{suffix}"] == sum(m[f"{n}_faithful"] for n in names)
    assert m["closed_loop_error_growth_mlp_cnn_lstm_matrix"] == min(m[f"{n}_closed_over_open_ade"]
                                                                     for n in ("mlp", "cnn", "lstm_matrix"))
    assert m["n_extensions_open_ok_vs_constant_velocity"] == sum(m[f"{n}_open_ok_vs_constant_velocity"]
                                                                 for n in ("residual_mlp", "knn_residual_mlp"))
    assert m["gat_epochs"] == 2 and m["gat_lr_final"] == pytest.approx(1e-3 * 0.1) and m["gat_epochs_run"] == 2
    assert t["train_time_min_thesis_max"] == max(t[f"{n}_train_min"] for n in experiment.THESIS)
    assert m["fix_grid_cells"] == 4 and m["fix_non_graph_model"] == "mlp"
    for cell in ("5mm_10mrad_h2", "5mm_10mrad_h3"):
        assert {f"fix_{n}_{cell}_{k}" for n in ("mlp", "gat") for k in experiment.FIX_METRICS} <= set(m)
    assert m["fix_mlp_selected_cell"] in ("5mm_10mrad_h2", "5mm_10mrad_h3")
    assert m["fix_non_graph_closed_lateral_offset_m"] == m["fix_mlp_closed_lateral_offset_m"]


def test_kinematic_baselines_sit_beside_every_model_open_and_closed_loop(tiny):
    a, params = tiny["a"], tiny["params"]
    kinds = [f"baseline: {k}" for k in BASELINES]
    open_tab = experiment.open_loop_table(a["summary"], a["baselines"])
    assert list(open_tab["model"]) == [experiment.MODEL_KEYS[n] for n in experiment.MODELS] + kinds
    assert list(open_tab.columns) == experiment.OPEN_LOOP_COLUMNS
    o = open_tab.set_index("model")
    assert o.loc["baseline: constant velocity", "open_ade_over_constant_velocity"] == 1.0
    for name in experiment.MODELS:                # the ratios are the model's ADE over the baseline's, same windows
        r = o.loc[experiment.MODEL_KEYS[name]]
        assert r["open_ade_over_constant_velocity"] == pytest.approx(
            r["open_ade_m"] / o.loc["baseline: constant velocity", "open_ade_m"])
        assert r["open_verdict_vs_constant_velocity"] == ("~" if r["open_ade_over_constant_velocity"] <= 1 else "no")
    closed = experiment.closed_loop_table(a["summary"], a["baselines"])
    assert list(closed["model"]) == ([experiment.MODEL_KEYS[n] for n in experiment.MODELS] + kinds
                                     + [experiment.GROUND_TRUTH_ROW, experiment.SIMULATOR_ROW])
    assert set(experiment.SEPARATING_COLUMNS) <= set(closed.columns)
    assert closed[list(experiment.SEPARATING_COLUMNS)].iloc[:len(experiment.MODELS) + 3].notna().all().all()
    c = closed.set_index("model")
    truth = c.loc[experiment.GROUND_TRUTH_ROW]
    assert truth["closed_ade_m"] == 0 and truth["closed_lane_acc"] == 1 and truth["closed_abs_phase_err_m"] == 0
    assert truth["closed_speed_err_mps"] == 0 and truth["closed_lateral_err_m"] == 0
    assert c.loc["baseline: stand still", "closed_speed_err_mps"] > 0
    # the baselines start from the models' start poses; constant velocity repeats the run's last delta
    ref, runs = a["study"]["refs"]["test"], tiny["data"]["test"]
    k = len(ref["starts"])
    hist = padded_history(runs, np.repeat(np.arange(len(runs)), k), np.tile(ref["starts"], len(runs)), 2)
    cv = baseline_closed_loop("constant velocity", hist, params.closed_loop_steps)
    np.testing.assert_array_equal(cv[:, 0], ref["poses"][:, 0])
    b, s = 1, int(ref["starts"][1 % k])
    poses = run_poses(runs[b // k])
    np.testing.assert_allclose(cv[b, 3, :, :2], poses[s, :, :2] + 3 * (poses[s, :, :2] - poses[max(s - 1, 0), :, :2]))


def test_error_growth_table_holds_the_drawn_curves(tiny):
    curves = experiment.mean_curves(tiny["a"]["study"]["results"])
    table = experiment.error_growth_table({**curves, "stand still": curves["mlp"] * 2}, 0.032)
    assert list(table.columns) == ["t_s"] + [f"{n}_ade_m" for n in experiment.MODELS] + ["stand_still_ade_m"]
    _, baseline_curves = experiment.baselines_table(tiny["data"], tiny["a"]["study"], tiny["params"], tiny["a"]["sim_ref"])
    table = experiment.error_growth_table({**curves, **baseline_curves}, 0.032)
    assert list(table.columns)[-4:] == ["stand_still_ade_m", "constant_velocity_ade_m", "constant_turn_rate_ade_m",
                                        "simulator_perturbed_ade_m"]
    np.testing.assert_allclose(table["t_s"], 0.032 * np.arange(1, tiny["params"].closed_loop_steps + 1))
    np.testing.assert_array_equal(table["gat_ade_m"], curves["gat"][1:])


def test_saved_models_reload_to_the_same_predictions(tiny, tmp_path):
    a, seed = tiny["a"], tiny["params"].seed
    models = {n: a["study"]["models"][(n, seed)] for n in experiment.MODELS}
    models["mlp_fix"] = a["fix"]["models"][("mlp", seed, "5mm_10mrad_h3")]
    experiment.save_models(models, tmp_path)
    loaded = experiment.load_models(tmp_path, names=list(models))
    assert list(experiment.load_models(tmp_path)) == list(experiment.SPEED_MODELS)   # the benchmark's default
    assert loaded["knn_residual_mlp"].k == tiny["params"].knn_k
    w = make_windows(tiny["data"]["test"], 2, models["gat"].n_future).subset(slice(0, 5))
    for name, model in models.items():
        past = torch.as_tensor(w.past[:, :, -model.n_past:])
        with torch.no_grad():
            assert torch.equal(model.predict_deltas(past), loaded[name].predict_deltas(past)), name


def test_start_steps_and_horizon_errors():
    np.testing.assert_array_equal(experiment.start_steps(100, 4, 50, 3), [3, 26, 49])
    with pytest.raises(ValueError, match=r"closed_loop_steps=97 does not fit runs of 100 steps with n_past=4: "
                                         r"allowed closed_loop_steps <= 96"):
        experiment.start_steps(100, 4, 97, 2)
    scaler = Scaler.identity()
    model = make_surrogate("mlp", 2, 1, 3, scaler=scaler)
    with pytest.raises(ValueError, match="no models to time"):
        experiment.timing({}, 5, 2)
    with pytest.raises(ValueError, match="n_steps must be >= the largest n_past 2"):
        experiment.timing({"mlp": model}, 1, 2)


def test_timing_figure_draws_measured_bars_only_and_shares_as_numbers():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = ["simulator (PyBullet)", *experiment.THESIS]
    single = np.array([20.0, 0.5, 1.2, 1.0, 1.25, 1.7])
    graph = np.array([0, 0, 0, 0, 0.24, 0.24])
    batched = np.array([2000.0, 8.8, 7.4, 15.2, 8.8, 23.9])
    times = pd.DataFrame({"model": ["WeBots", "MLP", "CNN", "LSTM", "GNN: GCN", "GNN: GAT"], "surrogate": names,
                          "steps": 5625, "scenes": 100, "single_s": single, "single_graph_s": graph,
                          "batched_s": batched, "batched_graph_s": [0, 0, 0, 0, 1.5, 1.7],
                          "batched_source": ["computed: single_s x scenes (not run)"] + ["measured"] * 5})
    times["batched_per_scene_s"] = times["batched_s"] / times["scenes"]
    times["graph_share_single"] = times["single_graph_s"] / times["single_s"]
    times["graph_share_batched"] = times["batched_graph_s"] / times["batched_s"]
    fig, ax = plt.subplots()
    experiment.plot_timing(ax, times)
    heights = sorted(round(p.get_height(), 6) for p in ax.patches)
    assert len(ax.patches) == 11 and heights.count(20.0) == 1  # 6 single bars, 5 batched: none for the simulator
    assert not any(p.get_hatch() for p in ax.patches)
    texts = [t.get_text() for t in ax.texts]
    assert "1.25 s\ngraph\n19 %" in texts and "0.5 s" in texts and any("not run" in t for t in texts)
    assert ax.get_yscale() == "log" and "(s)" in ax.get_ylabel()
    plt.close(fig)
