"""R1 reacher stages (notebooks r1/60 and r1/65): class names, seeds, the partial-dataset cache, the
limit and closed-loop helpers. (The notebooks themselves run with quick parameters in test_quick_pipeline.)"""
import dataclasses
import pickle

import numpy as np
import pytest

from reprolib.analysis.prediction_metrics import fit_minmax, per_step_mse, zeros_baseline
from reprolib.envs.reacher import JOINT_LOWER, JOINT_UPPER
from reprolib.experiments.r1_cartpole_models import evaluation
from reprolib.experiments import r1_reacher_models as models
from reprolib.experiments import r1_reacher_trajectories as trajectories
from reprolib.pipeline import ParameterError, validate_params


def test_class_names():
    assert trajectories.class_spec("pid") == ("pid", -1)
    assert trajectories.class_spec("nn5_d1") == ("nn5", 1)
    assert [trajectories.class_spec(n)[1] for n in ("nn_d0", "nn_d1", "nn_d3", "nn_d5")] == [0, 1, 3, 5]
    with pytest.raises(ValueError, match="unknown reacher class 'nn_d2'; allowed: pid, nn_d0"):
        trajectories.class_spec("nn_d2")


def test_dataset_seeds_differ_by_class_and_split():
    seeds = {trajectories.class_seed(0, n, s) for n in trajectories.CLASSES for s in trajectories.SPLITS}
    assert len(seeds) == 2 * len(trajectories.CLASSES)
    assert trajectories.class_seed(0, "pid", "train") == trajectories.class_seed(0, "pid", "train")


def test_bad_parameters_are_refused():
    with pytest.raises(ParameterError, match="n_train"):
        validate_params(trajectories.ReacherTrajectoriesParams, {"n_train": -1})
    with pytest.raises(ParameterError, match="depth"):
        validate_params(trajectories.ReacherTrajectoriesParams, {"depth": 2})


def test_finished_datasets_are_reused_from_the_partial_folder(tmp_path):
    params = trajectories.ReacherTrajectoriesParams(n_train=2, n_test=2, output_root=str(tmp_path))
    first, record = trajectories.generate(params, "pid", "train")
    path = trajectories.partial_file(params, "pid", "train")
    assert path.exists() and path.with_suffix(".json").exists()
    again, record_again = trajectories.generate(params, "pid", "train")
    np.testing.assert_array_equal(first["states"], again["states"])
    assert record == record_again
    other = dataclasses.replace(params, seed=1)
    assert trajectories.partial_file(other, "pid", "train") != path


def test_datasets_do_not_depend_on_how_the_work_is_split(tmp_path, monkeypatch):
    """generate_classes draws each dataset in one task, its CMA-ES runs in one lockstep chunk; generate with
    n_workers=2 splits the same draws into chunks over processes (here in-process, the serial backend): the same
    arrays. The parameters reach the workers pickled."""
    monkeypatch.setenv("REPROLIB_EXECUTOR", "serial")
    kw = dict(n_train=2, n_test=1, popsize=4, max_iter=2, extra_classes=False)
    params = trajectories.ReacherTrajectoriesParams(**kw, n_workers=2, output_root=str(tmp_path / "tasks"))
    assert pickle.loads(pickle.dumps(params)) == params
    saved = []
    data, rows, timing, wall_s = trajectories.generate_classes(params, ["nn_d0"], lambda rel, ds: saved.append(rel))
    assert saved == [f"{trajectories.DATA_DIR}/nn_d0_train.npz", f"{trajectories.DATA_DIR}/nn_d0_test.npz"]
    assert [(r["dataset"], r["split"]) for r in rows] == [(t["dataset"], t["split"]) for t in timing]
    assert wall_s >= 0 and all(t["search_s"] >= 0 for t in timing)
    chunked = dataclasses.replace(params, chunk_size=1, output_root=str(tmp_path / "chunks"))
    for split in trajectories.SPLITS:
        ds, _ = trajectories.generate(chunked, "nn_d0", split)
        for key in ("theta", "starts", "states", "q", "actions", "cost"):
            np.testing.assert_array_equal(ds[key], data["nn_d0"][split][key])


def test_resting_on_limit():
    q = np.zeros((2, 5))
    q[0, 3] = JOINT_UPPER[3]          # elbow at its upper limit (0 rad)
    q[1] = (JOINT_LOWER[:4].tolist() + [0.0])
    q[1, :4] += 0.5
    on = trajectories.resting_on_limit(q)
    assert on[0].tolist() == [False, False, False, True, False] and not on[1].any()


def test_closed_loop_policy_needs_an_nn_class():
    theta = np.zeros((2, 15))
    with pytest.raises(ValueError, match="closed loop needs an NN class"):
        models.nn_closed_loop_policy({"policy": "pid", "depth": -1, "theta": theta})
    nn = {"policy": "nn", "depth": 0, "theta": np.full((2, 116), 0.1)}
    actions = models.nn_closed_loop_policy(nn)(np.ones((2, 21)))
    assert actions.shape == (2, 5) and np.all(actions == actions[:, :1]) and np.abs(actions).max() <= 1


def _synthetic_study(n=4, T=12, n_seeds=2, seed=0):
    """A study dict as run_study returns it, from random states and predictions (no training): every curve
    Tables 4-6 read, per seed, plus the predictions and truths behind each curve."""
    rng = np.random.default_rng(seed)
    names = trajectories.PRIMARY_CLASSES
    data = {name: {split: {"states": rng.normal(size=(n, T + 1, 21)) * rng.uniform(0.1, 5, 21)}
                   for split in ("train", "test")} for name in names}
    scalers = {name: fit_minmax(data[name]["train"]["states"]) for name in names}
    keys = [("trajectory", name, split) for name in names for split in ("train", "test")]
    keys += [("trajectory_zero_theta", name, "test") for name in names]
    keys += [(m, models.NN_TABLE4, split) for m in ("one_step_open_loop", "one_step_closed_loop") for split in ("train", "test")]
    curves, raw = {}, {}
    for key in keys:
        truth = data[key[1]][key[2]]["states"]
        preds = [truth + rng.normal(size=truth.shape) for _ in range(n_seeds)]
        raw[key] = preds
        curves[key] = [evaluation(p, truth, scalers[key[1]]) for p in preds]
    baselines = {(name, split): zeros_baseline(data[name][split]["states"], scalers[name])
                 for name in names for split in ("train", "test")}
    dims = list(models.LINEAGE_DIMS)
    lineage_scaler = fit_minmax(data[models.NN_TABLE4]["train"]["states"][..., dims])
    lineage = {}
    for split in ("train", "test"):
        truth = data[models.NN_TABLE4][split]["states"][..., dims]
        key = ("one_step_open_loop", models.NN_TABLE4, split)
        raw[("lineage",) + key] = [truth + 3 * rng.normal(size=truth.shape) for _ in range(n_seeds)]
        lineage[key] = [evaluation(p, truth, lineage_scaler) for p in raw[("lineage",) + key]]
    study = {"curves": curves, "baselines": baselines, "scalers": scalers, "data": data,
             "seeds": list(range(n_seeds)), "names": names, "lineage_curves": lineage}
    return study, raw


def test_error_blocks_partition_the_state_and_sum_to_eq21():
    dims = sorted(d for block in models.STATE_BLOCKS.values() for d in block)
    assert dims == list(range(21))
    assert models.STATE_BLOCKS[models.FOREARM_ROLL_BLOCK] == (4, 9, 17)   # cos q4, sin q4, q_dot4
    study, raw = _synthetic_study()
    table = models.error_by_block(study)
    assert len(table) == len(models.BLOCK_ROWS)
    np.testing.assert_allclose(table[list(models.STATE_BLOCKS)].sum(axis=1), table["mse"], rtol=1e-12)
    # the forearm block by hand for one row: eq. 21 over the three components, summed over t, mean over seeds
    key = ("trajectory", "pid", "test")
    truth, scaler = study["data"]["pid"]["test"]["states"], study["scalers"]["pid"]
    span = scaler.span
    hand = np.mean([(((p - truth)[:, 1:, [4, 9, 17]] / span[[4, 9, 17]]) ** 2).sum(-1).mean(0).sum() for p in raw[key]])
    row = table[(table.dataset == "pid") & (table.split == "test")].iloc[0]
    assert row[models.FOREARM_ROLL_BLOCK] == pytest.approx(hand, rel=1e-12)
    assert row["forearm_roll_share"] == pytest.approx(100 * hand / row["mse"], rel=1e-12)


def test_without_forearm_roll_rescores_the_same_predictions_on_18_components():
    study, raw = _synthetic_study()
    variant = models.without_dims(study, models.FOREARM_ROLL)
    keep = [d for d in range(21) if d not in models.FOREARM_ROLL]
    key = ("trajectory", "nn_d3", "train")
    truth = study["data"]["nn_d3"]["train"]["states"]
    sub_scaler = fit_minmax(truth[..., keep])           # an independent eq. 21 on the sliced arrays
    for run, pred in zip(variant["curves"][key], raw[key]):
        np.testing.assert_allclose(run["mse_t"], per_step_mse(pred[..., keep], truth[..., keep], sub_scaler), rtol=1e-12)
    np.testing.assert_allclose(variant["baselines"][("nn_d3", "train")],
                               zeros_baseline(truth[..., keep], sub_scaler), rtol=1e-12)
    assert all(run["mse_t"].sum() < full["mse_t"].sum()
               for run, full in zip(variant["curves"][key], study["curves"][key]))


def test_variant_metrics_name_every_metric_and_dropping_nothing_changes_nothing():
    study, _ = _synthetic_study()
    params = models.ReacherModelsParams(n_seeds=2, n_boot=50)
    primary = models.metrics(study, models.tables(study, params))
    variant = models.variant_metrics(study, params)
    assert set(variant) == {f"{v}__{k}" for v in (models.WITHOUT_FOREARM_ROLL, models.LINEAGE_STATE) for k in primary}
    assert variant[f"{models.WITHOUT_FOREARM_ROLL}__mse_test_traj_pid_reacher"] < primary["mse_test_traj_pid_reacher"]
    unchanged = models.without_dims(study, ())
    again = models.metrics(unchanged, models.tables(unchanged, params))
    assert again == pytest.approx(primary, rel=1e-12)


def test_lineage_state_scores_15_components_with_the_one_step_model_trained_on_them():
    assert models.LINEAGE_DIMS == tuple(range(10)) + tuple(range(13, 18))     # cos q, sin q, q_dot
    ds = {"states": np.arange(2 * 3 * 21.0).reshape(2, 3, 21), "initial_states": np.arange(42.0).reshape(2, 21), "theta": 1}
    cut = models.state_components(ds, models.LINEAGE_DIMS)
    assert cut["states"].shape == (2, 3, 15) and cut["initial_states"].shape == (2, 15) and cut["theta"] == 1
    np.testing.assert_array_equal(cut["states"][..., 10:], ds["states"][..., 13:18])
    study, raw = _synthetic_study()
    variant = models.lineage_state_study(study)
    key = ("one_step_open_loop", models.NN_TABLE4, "test")
    assert variant["curves"][key] is study["lineage_curves"][key]
    dims = list(models.LINEAGE_DIMS)
    pid = study["data"]["pid"]
    for run, pred in zip(variant["curves"][("trajectory", "pid", "test")], raw[("trajectory", "pid", "test")]):
        np.testing.assert_allclose(run["mse_t"], per_step_mse(pred[..., dims], pid["test"]["states"][..., dims],
                                                              fit_minmax(pid["train"]["states"][..., dims])), rtol=1e-12)


def test_variant_table_has_one_row_per_reading_and_the_first_is_the_protocol():
    study, _ = _synthetic_study()
    params = models.ReacherModelsParams(n_seeds=2, n_boot=50)
    primary = models.metrics(study, models.tables(study, params))
    table = models.variant_table({**primary, **models.variant_metrics(study, params)})
    assert len(table) == 3 and table.columns[0] == "reading"
    first = table.iloc[0]
    for name, column in models.VARIANT_COLUMNS.items():
        assert first[column] == primary[name]
    with pytest.raises(KeyError):
        models.variant_table(primary)          # a missing variant metric is an error, not a blank


def test_one_step_seeds_lists_every_seed_of_the_one_step_rows():
    study, _ = _synthetic_study(n_seeds=3)
    table = models.one_step_seeds(study)
    protocol, lineage = (table[table.reading == models.READINGS[v]] for v in ("", models.LINEAGE_STATE))
    assert len(protocol) == 2 * 2 * 3 and len(lineage) == 1 * 2 * 3           # rollouts x splits x seeds
    assert set(lineage.rollout) == {"open loop"} and set(protocol.rollout) == {"open loop", "closed loop"}
    for frame, curves in ((protocol, study["curves"]), (lineage, study["lineage_curves"])):
        key = ("one_step_open_loop", models.NN_TABLE4, "test")
        rows = frame[(frame.rollout == "open loop") & (frame.split == "test")]
        assert rows.seed.tolist() == study["seeds"]
        np.testing.assert_allclose(rows.mse, [np.sum(r["mse_t"]) for r in curves[key]], rtol=1e-12)
    # Table 4's one-step row is the mean of these per-seed sums
    primary = models.metrics(study, models.tables(study, models.ReacherModelsParams(n_seeds=3, n_boot=50)))
    rows = protocol[(protocol.rollout == "open loop") & (protocol.split == "test")]
    assert primary["mse_test_one_step_reacher"] == pytest.approx(rows.mse.mean(), rel=1e-12)


def test_one_step_study_without_a_policy_rolls_open_loop_only():
    from reprolib.experiments.r1_cartpole_models import one_step_study

    rng = np.random.default_rng(0)
    data = {"nn_d1": {split: {"states": rng.normal(size=(3, 6, 15)), "actions": rng.uniform(-1, 1, size=(3, 5, 5))}
                      for split in ("train", "test")}}
    for ds in data["nn_d1"].values():
        ds["initial_states"] = ds["states"][:, 0]
    curves = one_step_study(data, {"nn_d1": fit_minmax(data["nn_d1"]["train"]["states"])}, "nn_d1", [0], 1, policy_of=None)
    assert set(curves) == {("one_step_open_loop", "nn_d1", "train"), ("one_step_open_loop", "nn_d1", "test")}
    assert curves[("one_step_open_loop", "nn_d1", "test")][0]["mse_td"].shape == (5, 15)
