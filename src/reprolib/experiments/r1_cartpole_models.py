"""R1 sections 6.1-6.3 and 7.3 on the cartpole: one-step versus trajectory-based models, the policy
depth study, the "no-policy" test and an ensemble (notebook ``r1/30_cartpole_models``).

Reads the datasets of ``r1/20_cartpole_trajectories``. For every policy class a trajectory-based
model is trained on the training set with each of ``n_seeds`` seeds and evaluated, by eq. 21 on
states min-max normalised with that class's training set, on the test and the training set, and
on the test set with the policy parameters zeroed. The one-step model is trained on the NN depth-1
training set (the report's Table 1 row) and rolled out open loop on the logged test actions and
closed loop with the test policies in the loop.

Table convention: ``mse`` is the per-step MSE of eq. 21 SUMMED over the 250 steps (section 6.2:
"MSEs summed across the 250 time steps"); ``mse_mean`` (the mean over the steps) is beside it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from typing import Annotated

from pydantic import Field, NonNegativeInt, PositiveInt

from ..analysis.prediction_metrics import (
    bootstrap_ci, fit_minmax, per_dimension_errors, per_step_mse, per_trajectory_errors, percentile_band, zeros_baseline,
)
from ..envs.cartpole import CartPoleParams
from ..models.one_step import OneStepConfig, rollout_closed_loop, rollout_open_loop, train_one_step
from ..models.trajectory import TrajectoryConfig, predict, predict_ensemble, train_trajectory
from ..pipeline.executor import run_tasks
from ..pipeline.params import notebook_params
from ..policies.trajectories import dataset_policy
from .r1_cartpole_trajectories import CLASSES, class_depth, load_split

HORIZON = 250
NN_TABLE1 = "nn_d1"  # Table 1's "trajectory-based with NN control": 1 hidden layer, 61 parameters


@notebook_params
class CartpoleModelsParams:
    seed: NonNegativeInt = 0            # base seed; model seeds are seed, seed + 1, ...
    n_seeds: PositiveInt = 1            # trained models per configuration (paper scale: 3)
    trajectory_epochs: PositiveInt = 3  # epochs of the trajectory-based model
    one_step_epochs: PositiveInt = 3    # epochs of the one-step model
    ensemble_size: Annotated[int, Field(ge=2)] = 2  # section 7.3: ensemble members for NN depth 1
    n_boot: PositiveInt = 2000          # bootstrap resamples of the CI over seeds
    output_root: str = "scratch"        # where r1/20 wrote its data; "." in the DVC stage


def n_params_of(name: str) -> int:
    return 4 if name == "lqr" else {0: 31, 1: 61, 3: 121, 5: 181}[class_depth(name)]


def evaluation(pred, truth, scaler) -> dict:
    """Per-step MSE ``(T,)``, its share per state dimension ``mse_td (T, S)`` (summing to ``mse_t``), the
    per-trajectory errors ``(n, T)`` and their 66 % band of the trajectories."""
    per_dim = per_dimension_errors(pred, truth, scaler)
    errors = per_dim.sum(axis=-1)
    low, high = percentile_band(errors)
    return {"mse_t": errors.mean(axis=0), "mse_td": per_dim.mean(axis=0), "errors": errors, "band": (low, high)}


def run_study(params: CartpoleModelsParams, root: Path | str) -> dict:
    """Train and evaluate every model; returns ``curves[(model, class, eval_set)] -> list per seed``."""
    seeds = [params.seed + k for k in range(params.n_seeds)]
    data = {name: {split: load_split(root, name, split) for split in ("train", "test")} for name in CLASSES}
    scalers = {name: fit_minmax(data[name]["train"]["states"]) for name in CLASSES}
    curves: dict[tuple, list] = {}
    baselines = {(name, split): zeros_baseline(data[name][split]["states"], scalers[name])
                 for name in CLASSES for split in ("train", "test")}
    traj_config = TrajectoryConfig(epochs=params.trajectory_epochs)
    curves.update(train_and_evaluate(data, scalers, CLASSES, seeds, traj_config))
    # the reference implementation's training samples: thinned pairs (s_i, j - i, theta) -> s_j
    all_pairs = TrajectoryConfig(epochs=params.trajectory_epochs, all_pairs=True)
    curves.update(train_and_evaluate(data, scalers, ("lqr", NN_TABLE1), seeds, all_pairs, "trajectory_all_pairs"))

    curves.update(one_step_study(data, scalers, NN_TABLE1, seeds, params.one_step_epochs, dataset_policy))

    ensemble = ensemble_study(data[NN_TABLE1], scalers[NN_TABLE1], traj_config, params)
    return {"curves": curves, "baselines": baselines, "scalers": scalers, "data": data, "seeds": seeds,
            "ensemble": ensemble}


def train_and_evaluate(data: dict, scalers: dict, names, seeds, config: TrajectoryConfig,
                       variant: str = "trajectory") -> dict:
    """Trajectory-based models for each class in ``names`` and seed: evaluations on the training and
    test sets and on the test set with theta zeroed (``<variant>_zero_theta``). Each (class, seed) is one
    task of :func:`reprolib.pipeline.executor.run_tasks` (seeded, one torch thread: the curves do not depend
    on the backend); the curves list the seeds in order."""
    jobs = [(name, seed) for name in names for seed in seeds]
    results = run_tasks(_trajectory_task, [(data[name], scalers[name], config, seed) for name, seed in jobs],
                        desc=f"{variant} models")
    curves: dict[tuple, list] = {}
    for (name, _), result in zip(jobs, results):
        for split in ("train", "test"):
            curves.setdefault((variant, name, split), []).append(result[split])
        curves.setdefault((variant + "_zero_theta", name, "test"), []).append(result["zero_theta"])
    return curves


def _trajectory_task(spec: tuple) -> dict:
    """One model of :func:`train_and_evaluate`: ``(class data, scaler, config, seed)`` -> its evaluations."""
    data, scaler, config, seed = spec
    model = train_trajectory(data["train"], config, seed)
    out = {}
    for split in ("train", "test"):
        ds = data[split]
        out[split] = evaluation(predict(model, ds["initial_states"], ds["theta"], HORIZON), ds["states"], scaler)
    test = data["test"]
    zeroed = predict(model, test["initial_states"], test["theta"], HORIZON, zero_theta=True)
    out["zero_theta"] = evaluation(zeroed, test["states"], scaler)
    return out


def one_step_study(data: dict, scalers: dict, name: str, seeds, epochs: int, policy_of) -> dict:
    """One-step models trained on class ``name``'s training set, one per seed (an executor task each;
    ``policy_of`` a top-level function), rolled out open loop on the logged actions and closed loop with
    ``policy_of(dataset)`` in the loop (open loop only where ``policy_of`` is None), on both splits."""
    specs = [(data[name], scalers[name], epochs, seed, policy_of) for seed in seeds]
    curves: dict[tuple, list] = {}
    for result in run_tasks(_one_step_task, specs, desc="one-step models"):
        for key, evaluated in result.items():
            curves.setdefault((key[0], name, key[1]), []).append(evaluated)
    return curves


def _one_step_task(spec: tuple) -> dict:
    """One model of :func:`one_step_study`: ``{(model, split): evaluation}``."""
    data, scaler, epochs, seed, policy_of = spec
    model = train_one_step(data["train"], OneStepConfig(epochs=epochs), seed)
    out = {}
    for split in ("train", "test"):
        ds = data[split]
        with np.errstate(all="ignore"):
            out[("one_step_open_loop", split)] = evaluation(
                rollout_open_loop(model, ds["initial_states"], ds["actions"]), ds["states"], scaler)
            if policy_of is not None:
                closed_loop, _ = rollout_closed_loop(model, ds["initial_states"], policy_of(ds), HORIZON)
                out[("one_step_closed_loop", split)] = evaluation(closed_loop, ds["states"], scaler)
    return out


def ensemble_study(data: dict, scaler, config: TrajectoryConfig, params: CartpoleModelsParams) -> dict:
    """Section 7.3: members' test MSE against the ensemble mean's, and spread against error (each member
    one executor task)."""
    import scipy.stats  # here, not at the top: ~0.5 s that the executor's workers, which never call it, skip

    seeds = [params.seed + 1000 + k for k in range(params.ensemble_size)]
    members = run_tasks(_member_task, [(data["train"], config, s) for s in seeds], desc="ensemble members")
    test = data["test"]
    member_mse = [per_step_mse(predict(m, test["initial_states"], test["theta"], HORIZON), test["states"], scaler).sum()
                  for m in members]
    mean, std = predict_ensemble(members, test["initial_states"], test["theta"], HORIZON)
    ens_mse = per_step_mse(mean, test["states"], scaler).sum()
    # spread (normalised units) against the ensemble mean's error, per trajectory and step
    span = np.where(scaler.span > 0, scaler.span, 1.0)
    spread = np.linalg.norm(std[:, 1:] / span, axis=-1).ravel()
    error = np.sqrt(per_trajectory_errors(mean, test["states"], scaler)).ravel()
    rho = scipy.stats.spearmanr(spread, error).statistic
    return {"member_mse": np.array(member_mse), "ensemble_mse": float(ens_mse), "spread_error_spearman": float(rho),
            "spread_over_error": float(np.median(spread) / np.median(error))}


def _member_task(spec: tuple):
    """One ensemble member: ``train_trajectory(train, config, seed)``."""
    return train_trajectory(*spec)


def summary(runs: list[dict], n_boot: int, seed: int) -> dict:
    """Sum and mean over the T steps, averaged over seeds, with a bootstrap CI of the sum over seeds."""
    sums = np.array([r["mse_t"].sum() for r in runs])
    means = np.array([r["mse_t"].mean() for r in runs])
    low, high = bootstrap_ci(sums, n_boot, seed) if len(runs) > 1 else (np.nan, np.nan)
    return {"mse": float(sums.mean()), "mse_mean": float(means.mean()), "ci_low": low, "ci_high": high,
            "n_seeds": len(runs)}


def tables(study: dict, params: CartpoleModelsParams) -> dict[str, pd.DataFrame]:
    """The report's Tables 1-3 (same key columns as the paper files) plus our extras."""
    c = study["curves"]

    def s(key):
        return summary(c[key], params.n_boot, params.seed)

    t1 = pd.DataFrame([
        {"type": "One-step", "n_params": "", "eval_set": "test", "rollout": "open loop (logged actions)",
         **s(("one_step_open_loop", NN_TABLE1, "test"))},
        {"type": "Trajectory-based with NN control", "n_params": 61, "eval_set": "test", "rollout": "",
         **s(("trajectory", NN_TABLE1, "test"))},
        {"type": "LQR", "n_params": 4, "eval_set": "test", "rollout": "", **s(("trajectory", "lqr", "test"))},
        {"type": "LQR(train)", "n_params": 4, "eval_set": "train", "rollout": "", **s(("trajectory", "lqr", "train"))},
        {"type": "One-step (closed loop)", "n_params": "", "eval_set": "test", "rollout": "closed loop (test policies)",
         **s(("one_step_closed_loop", NN_TABLE1, "test"))},
    ])
    t2 = pd.DataFrame([
        {"depth": class_depth(name), "n_params": n_params_of(name), "eval_set": split, **s(("trajectory", name, split))}
        for split in ("test", "train") for name in CLASSES if name != "lqr"
    ])
    labels = {"lqr": "LQR", "nn_d0": "NN 0 hidden layers", "nn_d5": "NN 5 hidden layers"}
    t3 = pd.DataFrame([
        {"policy": label, "no_policy": zero, "n_params": n_params_of(name),
         **s(("trajectory_zero_theta" if zero else "trajectory", name, "test"))}
        for name, label in labels.items() for zero in (False, True)
    ])
    variants = pd.DataFrame([
        {"policy": name, "training": label, "eval_set": split, **s((variant, name, split))}
        for name in ("lqr", NN_TABLE1) for variant, label in
        (("trajectory", "(s_0, t, theta) -> s_t, t = 1..T"), ("trajectory_all_pairs", "all pairs (s_i, j - i, theta) -> s_j, 5 % kept"))
        for split in ("test", "train")
    ])
    e = study["ensemble"]
    ensemble = pd.DataFrame([
        {"model": "single member (mean over members)", "n_members": 1, "mse": float(e["member_mse"].mean()),
         "best_member_mse": float(e["member_mse"].min()), "worst_member_mse": float(e["member_mse"].max())},
        {"model": "ensemble mean", "n_members": len(e["member_mse"]), "mse": e["ensemble_mse"],
         "best_member_mse": np.nan, "worst_member_mse": np.nan},
    ])
    return {"r1_table1_model_comparison_cartpole": t1, "r1_table2_depth_cartpole": t2,
            "r1_table3_no_policy_cartpole": t3, "r1_cartpole_training_variants": variants,
            "r1_future_7_3_ensemble": ensemble}


def trajectory_variance(data: dict, scalers: dict, name: str) -> float:
    """Mean over steps and state dims of the variance across training trajectories (normalised)."""
    return float(scalers[name].transform(data[name]["train"]["states"]).var(axis=0).mean())


def divergence_step(mse_t: np.ndarray, baseline_t: np.ndarray) -> int:
    """First step (1-based) at which a per-step MSE exceeds the all-zeros baseline; T + 1 if never."""
    above = np.nonzero(~(mse_t <= baseline_t))[0]
    return int(above[0]) + 1 if above.size else len(mse_t) + 1


def metrics(study: dict, tabs: dict) -> dict:
    """Headline numbers for the claims (names used by data/claims/registry.csv)."""
    import scipy.stats  # here, not at the top: ~0.5 s that the executor's workers, which never call it, skip

    t1 = tabs["r1_table1_model_comparison_cartpole"].set_index("type")
    t2 = tabs["r1_table2_depth_cartpole"].set_index(["depth", "eval_set"])
    t3 = tabs["r1_table3_no_policy_cartpole"].set_index(["policy", "no_policy"])
    c, b = study["curves"], study["baselines"]
    one_step = np.mean([r["mse_t"] for r in c[("one_step_open_loop", NN_TABLE1, "test")]], axis=0)
    m = {
        "mse_one_step_open_loop_test": t1.loc["One-step", "mse"],
        "mse_one_step_closed_loop_test": t1.loc["One-step (closed loop)", "mse"],
        "mse_traj_nn_d1_test": t1.loc["Trajectory-based with NN control", "mse"],
        "mse_traj_lqr_test": t1.loc["LQR", "mse"],
        "mse_traj_lqr_train": t1.loc["LQR(train)", "mse"],
        "one_step_divergence_step": divergence_step(one_step, b[(NN_TABLE1, "test")]),
        "zeros_baseline_nn_d1_test": float(b[(NN_TABLE1, "test")].sum()),
        "zeros_baseline_lqr_test": float(b[("lqr", "test")].sum()),
    }
    depths = [0, 1, 3, 5]
    for d in depths:
        m[f"mse_traj_nn_d{d}_test"] = t2.loc[(d, "test"), "mse"]
        m[f"mse_traj_nn_d{d}_train"] = t2.loc[(d, "train"), "mse"]
        m[f"n_params_nn_d{d}"] = int(n_params_of(f"nn_d{d}"))
    m["mse_test_depth_spearman"] = float(scipy.stats.spearmanr(depths, [m[f"mse_traj_nn_d{d}_test"] for d in depths]).statistic)
    m["min_nn_test_over_train"] = min(m[f"mse_traj_nn_d{d}_test"] / m[f"mse_traj_nn_d{d}_train"] for d in depths)
    m["lqr_test_over_train"] = m["mse_traj_lqr_test"] / m["mse_traj_lqr_train"]
    for label, key in (("LQR", "lqr"), ("NN 0 hidden layers", "nn_d0"), ("NN 5 hidden layers", "nn_d5")):
        m[f"zero_theta_ratio_{key}"] = t3.loc[(label, True), "mse"] / t3.loc[(label, False), "mse"]
    variances = [trajectory_variance(study["data"], study["scalers"], f"nn_d{d}") for d in depths]
    m.update({f"trajectory_variance_nn_d{d}": v for d, v in zip(depths, variances)})
    m["trajectory_variance_lqr"] = trajectory_variance(study["data"], study["scalers"], "lqr")
    m["trajectory_variance_spearman"] = float(scipy.stats.spearmanr([4] + [31, 61, 121, 181],
                                                                    [m["trajectory_variance_lqr"]] + variances).statistic)
    e = study["ensemble"]
    m["ensemble_mse"] = e["ensemble_mse"]
    m["ensemble_member_mse_mean"] = float(e["member_mse"].mean())
    m["ensemble_spread_error_spearman"] = e["spread_error_spearman"]
    return {k: float(v) for k, v in m.items()}


def curve_band(runs: list[dict]):
    """Mean per-step MSE over seeds and the 66 % band of the first seed's trajectories (the per-step table
    :func:`mse_per_step_table` uses the mean; the figures use :func:`seed_curve_band`)."""
    return np.mean([r["mse_t"] for r in runs], axis=0), runs[0]["band"]


def seed_curve_band(runs: list[dict]) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray], int]:
    """Line and band of Figures 8-11 from one statistic: each model seed's per-step MSE ``mse_t`` (eq. 21,
    the mean over the evaluation set's trajectories); line: its mean over the seeds (the same curve as
    :func:`mse_per_step_table`), band: its min and max over the seeds, so the band always holds the line
    (zero width with one seed). Returns ``(mean_t, (min_t, max_t), n_seeds)``; +inf steps stay +inf."""
    if not runs:
        raise ValueError("no runs")
    per_seed = np.stack([np.asarray(r["mse_t"], dtype=float) for r in runs])
    with np.errstate(invalid="ignore", over="ignore"):
        mean = per_seed.mean(axis=0)
    return mean, (per_seed.min(axis=0), per_seed.max(axis=0)), len(runs)


def band_caption(n_seeds: int) -> str:
    """Figures 8-11's statement of their line and band (:func:`seed_curve_band`) for ``n_seeds`` model seeds."""
    seeds = f"{n_seeds} model seed{'s' if n_seeds != 1 else ''}"
    band = "band: min-max over the seeds" if n_seeds > 1 else "no band (one seed)"
    return (f"line: mean over {seeds} of the eq. 21 per-step MSE (each seed: mean over the evaluation set's "
            f"trajectories); {band}")


def ci_caption(n_seeds: int, level: float = 0.95) -> str:
    """What ``ci_low`` / ``ci_high`` of :func:`summary` bracket, for the table captions. With few seeds the
    percentile bootstrap of :func:`~reprolib.analysis.prediction_metrics.bootstrap_ci` is the seeds' min-max:
    a resample of n copies of the lowest seed has chance ``n ** -n`` (1/27 for 3 seeds), above the
    ``(1 - level) / 2`` tail (2.5 %), so the lower percentile is the lowest seed (likewise the upper)."""
    what = (f"ci_low / ci_high: {100 * level:g} % percentile bootstrap of the mean over the model seeds of each "
            "seed's MSE summed over the 250 steps (the seeds are resampled, the evaluated trajectories are not)")
    if n_seeds < 2:
        return f"{what}; empty with {n_seeds} seed (no interval)"
    if float(n_seeds) ** -n_seeds > (1 - level) / 2:
        return (f"{what}, here over {n_seeds} seeds: {n_seeds} seeds give a min-max, not a CI (in practice the "
                "interval is the lowest and highest seed), so read it as seed spread, not as significance")
    return f"{what}, here over {n_seeds} seeds"


def mse_per_step_table(study: dict, depths=(0, 1, 3, 5), split: str = "test") -> pd.DataFrame:
    """Figure 9's curves as one wide table (for ``dvc plots``): ``t_s`` (time of steps t = 1..T, s),
    then per NN depth the eq. 21 per-step MSE (mean over seeds) and its all-zeros baseline."""
    c, b = study["curves"], study["baselines"]
    mse = {f"mse_depth_{d}": curve_band(c[("trajectory", f"nn_d{d}", split)])[0] for d in depths}
    zeros = {f"zeros_baseline_depth_{d}": b[(f"nn_d{d}", split)] for d in depths}
    return pd.DataFrame({"t_s": np.arange(1, HORIZON + 1) * CartPoleParams().tau, **mse, **zeros})
