"""R1 section 6.4 on the reacher: one-step versus trajectory-based models, the depth study and the
"no-policy" test, Tables 4-6 (notebook ``r1/65_reacher_models``).

Reads the datasets of ``r1/60_reacher_trajectories`` and runs the cartpole study's code on them
(:mod:`reprolib.experiments.r1_cartpole_models`: the same model classes, scalers, eq. 21 on states
min-max normalised to [0, 1] with each class's training set, 66th-percentile bands, zeros baseline,
theta-zeroed test). For every class a trajectory-based model per seed; the one-step model is trained
on the NN depth-1 training set (Table 4's "NN control", 146 parameters) and rolled out open loop on
the logged test actions and closed loop with the test policies in the loop.

Table convention as on the cartpole: ``mse`` is eq. 21 SUMMED over the 250 steps, ``mse_mean`` the
mean over the steps (the protocol's reading for the tables' comparison, ``data/r1_protocol.csv``).

R1 section 6.4.1 reads its all-zeros baselines (the eq. 21 error of predicting the environment's origin,
the raw zero state, at every step) as saying that the PID trajectories "end further away from the
environment origin"; measured here per class by that baseline at the last step (the squared distance of
the final states from the origin in the normalised units of eq. 21, mean over the test trajectories) and
summed over the steps.

Where the forearm's error comes from, measured (declared diagnostic, not R1's protocol): the one-output NN
policies drive the forearm roll with the same saturated torque as the other joints, and its only brake is
damping 0.1 N m s/rad, so it keeps spinning (up to 20 / 0.1 = 200 rad/s; r1/60 keeps such trajectories,
its stability rule reads the four joints that move the tip). At 100 rad/s the angle advances about 4 rad per
0.04 s step, so cos q4 and sin q4 cannot be predicted from s_0 and t. :func:`error_by_block` splits eq. 21
into the state's blocks (``STATE_BLOCKS``), and variant ``without_forearm_roll`` recomputes every metric with
eq. 21 over the 18 components left once the forearm roll's cos q4, sin q4 and q_dot4 are dropped (same
models, same predictions; ``<variant>__<metric>`` in the metrics, read by the claims' explanations).

Variant ``lineage_state`` (declared, from the public code R1 builds on, natolambert/continuousprediction:
``conf/envs/reacher.yaml``'s ``state_indices`` and ``evaluate.py``): that code's reacher models and its MSE use
15 of the 21 components, cos q, sin q and q_dot (``LINEAGE_DIMS``); the goal and goal - tip are neither model
inputs nor outputs. R1 lists the 21-dim state and does not say which components its models predict. Here a
one-step model is trained on those 15 components (open loop on the logged actions: the closed loop needs the
policy's 21-dim input) and every model is scored with eq. 21 over them; the trajectory-based models are the
primary ones, rescored. The lineage's own MSE takes the mean over the components with the test batch's
min-max; eq. 21's sum with the training set's min-max is kept, so ratios between models compare.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from pydantic import NonNegativeInt, PositiveInt

from ..analysis.prediction_metrics import fit_minmax, zeros_baseline
from ..envs.reacher import OBS_DIM
from ..models.trajectory import TrajectoryConfig
from ..pipeline.params import notebook_params
from ..policies import reacher_trajectories as rt
from .r1_cartpole_models import one_step_study, summary, train_and_evaluate
from .r1_reacher_trajectories import EXTRA_CLASSES, PRIMARY_CLASSES, DATA_DIR, class_spec, load_split

NN_TABLE4 = "nn_d1"       # Table 4's "trajectory-based with NN control": 146 parameters
DEPTHS = (0, 1, 3, 5)
#: R1's 21-dim state [cos q (5), sin q (5), goal (3), q_dot (5), goal - tip (3)] by block; joint 4 is the forearm roll
FOREARM_ROLL = (4, 9, 17)
FOREARM_ROLL_BLOCK = "forearm roll (cos q4, sin q4, q_dot4)"
STATE_BLOCKS = {"cos q (joints 0-3)": (0, 1, 2, 3), "sin q (joints 0-3)": (5, 6, 7, 8),
                FOREARM_ROLL_BLOCK: FOREARM_ROLL, "goal": (10, 11, 12),
                "q_dot (joints 0-3)": (13, 14, 15, 16), "goal - tip": (18, 19, 20)}
WITHOUT_FOREARM_ROLL = "without_forearm_roll"
LINEAGE_DIMS = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 13, 14, 15, 16, 17)   # cos q, sin q, q_dot: the lineage's state_indices
LINEAGE_STATE = "lineage_state"
#: the (model, class, split) curves of the block table: Table 4's rows and Table 5's
BLOCK_ROWS = (("one_step_open_loop", NN_TABLE4, "test"), ("one_step_closed_loop", NN_TABLE4, "test"),
              ("trajectory", "pid", "test"), ("trajectory", "pid", "train"),
              *(("trajectory", f"nn_d{d}", split) for split in ("test", "train") for d in DEPTHS))


@notebook_params
class ReacherModelsParams:
    seed: NonNegativeInt = 0            # base seed; model seeds are seed, seed + 1, ...
    n_seeds: PositiveInt = 1            # trained models per configuration (paper scale: 3)
    trajectory_epochs: PositiveInt = 3  # epochs of the trajectory-based model (the cartpole stage's value at paper scale)
    one_step_epochs: PositiveInt = 3    # epochs of the one-step model
    n_boot: PositiveInt = 2000          # bootstrap resamples of the CI over seeds
    output_root: str = "scratch"        # where r1/60 wrote its data; "." in the DVC stage


def available_classes(root: Path | str) -> tuple[str, ...]:
    """The primary classes, and the declared extra ones r1/60 wrote (it may skip them)."""
    extra = tuple(n for n in EXTRA_CLASSES if (Path(root) / DATA_DIR / f"{n}_train.npz").exists())
    return PRIMARY_CLASSES + extra


def nn_closed_loop_policy(ds: dict):
    """The test NN policies as ``states (n, 21) -> actions (n, 5)`` for the one-step model's closed loop
    (one output broadcast to the five torques, clipped as the env clips)."""
    policy, depth = ds["policy"], int(ds["depth"])
    if not policy.startswith("nn"):
        raise ValueError(f"closed loop needs an NN class (the PD reads q, which the model does not predict), got {policy!r}")
    act = rt.batch_policy(policy, depth, ds["theta"])
    return lambda s: np.clip(np.broadcast_to(np.asarray(act(s, None)).reshape(len(s), -1), (len(s), 5)), -1.0, 1.0)


def run_study(params: ReacherModelsParams, root: Path | str) -> dict:
    """Train and evaluate every model; ``curves[(model, class, eval_set)] -> list per seed``."""
    names = available_classes(root)
    seeds = [params.seed + k for k in range(params.n_seeds)]
    data = {name: {split: load_split(root, name, split) for split in ("train", "test")} for name in names}
    scalers = {name: fit_minmax(data[name]["train"]["states"]) for name in names}
    baselines = {(name, split): zeros_baseline(data[name][split]["states"], scalers[name])
                 for name in names for split in ("train", "test")}
    curves = train_and_evaluate(data, scalers, names, seeds, TrajectoryConfig(epochs=params.trajectory_epochs))
    curves.update(one_step_study(data, scalers, NN_TABLE4, seeds, params.one_step_epochs, nn_closed_loop_policy))
    lineage = {NN_TABLE4: {split: state_components(data[NN_TABLE4][split], LINEAGE_DIMS) for split in ("train", "test")}}
    lineage_curves = one_step_study(lineage, {NN_TABLE4: fit_minmax(lineage[NN_TABLE4]["train"]["states"])}, NN_TABLE4,
                                    seeds, params.one_step_epochs, policy_of=None)
    return {"curves": curves, "baselines": baselines, "scalers": scalers, "data": data, "seeds": seeds, "names": names,
            "lineage_curves": lineage_curves}


def state_components(ds: dict, dims) -> dict:
    """Dataset ``ds`` with its states ``(n, T+1, 21)`` and initial states ``(n, 21)`` cut to components ``dims``."""
    dims = list(dims)
    return {**ds, "states": ds["states"][..., dims], "initial_states": ds["initial_states"][..., dims]}


def _label(name: str) -> str:
    policy, depth = class_spec(name)
    return {"pid": "PID", "pid_cos_q": "PID fed cos q (lineage quirk)"}.get(policy) or \
        f"NN {depth} hidden layer{'s' if depth != 1 else ''}{' (5 outputs)' if policy == 'nn5' else ''}"


def tables(study: dict, params: ReacherModelsParams) -> dict[str, pd.DataFrame]:
    """Tables 4-6 (the paper files' key columns first) plus the declared extra rows."""
    c = study["curves"]

    def s(key):
        return summary(c[key], params.n_boot, params.seed)

    n_params = {n: rt.policy_n_params(*class_spec(n)) for n in study["names"]}
    t4 = [
        {"type": "One-step", "n_params": "", "eval_set": "test", "rollout": "open loop (logged actions)",
         **s(("one_step_open_loop", NN_TABLE4, "test"))},
        {"type": "Trajectory-based with NN control", "n_params": n_params[NN_TABLE4], "eval_set": "test", "rollout": "",
         **s(("trajectory", NN_TABLE4, "test"))},
        {"type": "PID", "n_params": 15, "eval_set": "test", "rollout": "", **s(("trajectory", "pid", "test"))},
        {"type": "One-step (closed loop)", "n_params": "", "eval_set": "test", "rollout": "closed loop (test policies)",
         **s(("one_step_closed_loop", NN_TABLE4, "test"))},
    ]
    t4 += [{"type": f"Trajectory-based, {_label(n)} (declared extra row)", "n_params": n_params[n], "eval_set": "test",
            "rollout": "", **s(("trajectory", n, "test"))} for n in study["names"] if n in EXTRA_CLASSES]
    t5 = pd.DataFrame([
        {"depth": d, "n_params": n_params[f"nn_d{d}"], "eval_set": split, **s(("trajectory", f"nn_d{d}", split))}
        for split in ("test", "train") for d in DEPTHS
    ])
    t6 = pd.DataFrame([
        {"policy": _label(name), "no_policy": zero, "n_params": n_params[name],
         **s(("trajectory_zero_theta" if zero else "trajectory", name, "test"))}
        for name in ("pid", "nn_d0", "nn_d5") for zero in (False, True)
    ])
    origin = pd.DataFrame([
        {"dataset": name, "split": split, "zeros_baseline_final_step": float(study["baselines"][(name, split)][-1]),
         "zeros_baseline_mse": float(study["baselines"][(name, split)].sum()),
         "mean_raw_state_norm": float(np.linalg.norm(study["data"][name][split]["states"], axis=-1).mean())}
        for name in study["names"] for split in ("test", "train")
    ])
    return {"r1_table4_model_comparison_reacher": pd.DataFrame(t4), "r1_table5_depth_reacher": t5,
            "r1_table6_no_policy_reacher": t6, "r1_reacher_distance_from_origin": origin}


def _block_label(key: tuple) -> str:
    model, name, _ = key
    return {"one_step_open_loop": "one-step, open loop", "one_step_closed_loop": "one-step, closed loop"}.get(
        model, f"trajectory-based, {_label(name)}")


def error_by_block(study: dict) -> pd.DataFrame:
    """Eq. 21 summed over the 250 steps split into the state's blocks (:data:`STATE_BLOCKS`; the blocks sum
    to ``mse``), mean over the model seeds, for Table 4's and Table 5's rows; ``forearm_roll_share`` in %."""
    rows = []
    for key in BLOCK_ROWS:
        if key not in study["curves"]:
            continue
        per_dim = np.mean([run["mse_td"].sum(axis=0) for run in study["curves"][key]], axis=0)   # (21,)
        blocks = {block: float(per_dim[list(dims)].sum()) for block, dims in STATE_BLOCKS.items()}
        total = per_dim.sum()
        with np.errstate(all="ignore"):                     # an infinite or zero total has no share: NaN
            share = 100.0 * blocks[FOREARM_ROLL_BLOCK] / total
        rows.append({"model": _block_label(key), "dataset": key[1], "split": key[2], "mse": float(total), **blocks,
                     "forearm_roll_share": float(share) if np.isfinite(share) else np.nan})
    return pd.DataFrame(rows)


def without_dims(study: dict, dropped) -> dict:
    """``study`` with eq. 21 over the state components left once ``dropped`` are removed: every curve's
    ``mse_t`` from its ``mse_td`` and the all-zeros baselines refitted on the kept components (min-max is per
    component, so their normalisation is unchanged)."""
    keep = [d for d in range(OBS_DIM) if d not in set(dropped)]
    curves = {key: [{"mse_t": run["mse_td"][:, keep].sum(axis=-1), "mse_td": run["mse_td"][:, keep]} for run in runs]
              for key, runs in study["curves"].items()}
    baselines = {(name, split): zeros_baseline(study["data"][name][split]["states"][..., keep],
                                               fit_minmax(study["data"][name]["train"]["states"][..., keep]))
                 for name, split in study["baselines"]}
    return {**study, "curves": curves, "baselines": baselines}


def lineage_state_study(study: dict) -> dict:
    """``study`` under variant ``lineage_state`` (module docstring): eq. 21 over :data:`LINEAGE_DIMS`, the
    one-step open loop from the model trained on those components."""
    variant = without_dims(study, set(range(OBS_DIM)) - set(LINEAGE_DIMS))
    for split in ("train", "test"):
        variant["curves"][("one_step_open_loop", NN_TABLE4, split)] = \
            study["lineage_curves"][("one_step_open_loop", NN_TABLE4, split)]
    return variant


def variant_metrics(study: dict, params: ReacherModelsParams) -> dict:
    """Every metric of :func:`metrics` under the declared variants (module docstring) as ``<variant>__<name>``:
    ``without_forearm_roll`` and ``lineage_state``."""
    variants = {WITHOUT_FOREARM_ROLL: without_dims(study, FOREARM_ROLL), LINEAGE_STATE: lineage_state_study(study)}
    return {f"{name}__{k}": v for name, variant in variants.items()
            for k, v in metrics(variant, tables(variant, params)).items()}


#: the claims' metrics shown per reading in :func:`variant_table`
VARIANT_COLUMNS = {"mse_test_one_step_reacher": "one-step, open loop (test)",
                   "mse_test_traj_nn_d1_reacher": "trajectory-based, NN d1 (test)",
                   "mse_test_traj_pid_reacher": "trajectory-based, PID (test)",
                   "mse_test_one_step_over_best_traj_reacher": "one-step / best trajectory-based",
                   "mse_test_pid_over_nn_reacher": "PID / NN d1", "min_test_over_train_reacher": "min test / train (NN depths)"}
READINGS = {"": "R1's protocol: eq. 21 over the 21-dim state",
            WITHOUT_FOREARM_ROLL: "without_forearm_roll: eq. 21 over the 18 components without cos q4, sin q4, q_dot4",
            LINEAGE_STATE: "lineage_state: eq. 21 over cos q, sin q, q_dot (15); one-step model trained on them"}


def variant_table(all_metrics: dict) -> pd.DataFrame:
    """Table 4's numbers and the claims' ratios under R1's protocol and each declared variant, one row per reading
    (from the metrics of :func:`metrics` and :func:`variant_metrics`)."""
    return pd.DataFrame([{"reading": label, **{column: all_metrics[f"{variant}__{name}" if variant else name]
                                               for name, column in VARIANT_COLUMNS.items()}}
                         for variant, label in READINGS.items()])


def one_step_seeds(study: dict) -> pd.DataFrame:
    """The one-step model's eq. 21 error (summed over the 250 steps) per model seed, rollout and split, under R1's
    protocol (open and closed loop) and ``lineage_state`` (its model trained on the 15 components, open loop): the
    spread behind Table 4's one-step means (one seed can diverge)."""
    readings = {"": (study, ("one_step_open_loop", "one_step_closed_loop")),
                LINEAGE_STATE: (lineage_state_study(study), ("one_step_open_loop",))}
    rows = []
    for variant, (reading, rollouts) in readings.items():
        for (model, name, split), runs in reading["curves"].items():
            if model not in rollouts or name != NN_TABLE4:
                continue
            for seed, run in zip(study["seeds"], runs):
                rows.append({"reading": READINGS[variant], "rollout": model.removeprefix("one_step_").replace("_", " "),
                             "split": split, "seed": seed, "mse": float(np.sum(run["mse_t"]))})
    return pd.DataFrame(rows)


def metrics(study: dict, tabs: dict) -> dict:
    """Headline numbers for the claims (names used by data/claims/registry.csv)."""
    import scipy.stats  # here, not at the top: ~0.5 s that the executor's workers, which never call it, skip

    t4 = tabs["r1_table4_model_comparison_reacher"].set_index("type")
    t5 = tabs["r1_table5_depth_reacher"].set_index(["depth", "eval_set"])
    t6 = tabs["r1_table6_no_policy_reacher"].set_index(["policy", "no_policy"])
    m = {
        "mse_test_one_step_reacher": t4.loc["One-step", "mse"],
        "mse_test_one_step_closed_loop_reacher": t4.loc["One-step (closed loop)", "mse"],
        "mse_test_traj_nn_d1_reacher": t4.loc["Trajectory-based with NN control", "mse"],
        "mse_test_traj_pid_reacher": t4.loc["PID", "mse"],
    }
    m["mse_test_pid_over_nn_reacher"] = m["mse_test_traj_pid_reacher"] / m["mse_test_traj_nn_d1_reacher"]
    m["mse_test_one_step_over_best_traj_reacher"] = m["mse_test_one_step_reacher"] / min(
        m["mse_test_traj_pid_reacher"], m["mse_test_traj_nn_d1_reacher"])
    for d in DEPTHS:
        m[f"mse_test_traj_nn_d{d}_reacher"] = t5.loc[(d, "test"), "mse"]
        m[f"mse_train_traj_nn_d{d}_reacher"] = t5.loc[(d, "train"), "mse"]
    tests = [m[f"mse_test_traj_nn_d{d}_reacher"] for d in DEPTHS]
    trains = [m[f"mse_train_traj_nn_d{d}_reacher"] for d in DEPTHS]
    m["mse_test_depth_spearman_reacher"] = float(scipy.stats.spearmanr(DEPTHS, tests).statistic)
    m["mse_train_depth_spearman_reacher"] = float(scipy.stats.spearmanr(DEPTHS, trains).statistic)
    m["min_test_over_train_reacher"] = min(a / b for a, b in zip(tests, trains))
    for label, key in (("PID", "pid"), ("NN 0 hidden layers", "nn_d0"), ("NN 5 hidden layers", "nn_d5")):
        m[f"zero_theta_ratio_{key}_reacher"] = t6.loc[(label, True), "mse"] / t6.loc[(label, False), "mse"]
    m["mse_test_pid_zeroed_reacher"] = t6.loc[("PID", True), "mse"]
    b = study["baselines"]
    m["origin_distance_end_pid_over_nn_d1_reacher"] = float(b[("pid", "test")][-1] / b[(NN_TABLE4, "test")][-1])
    m["zeros_baseline_pid_over_nn_d1_reacher"] = (float(study["baselines"][("pid", "test")].sum())
                                                  / float(study["baselines"][(NN_TABLE4, "test")].sum()))
    return {k: float(v) for k, v in m.items()}
