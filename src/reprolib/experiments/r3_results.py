"""R3's result facts (``data/paper_values/r3_results_facts.csv``: the numbers sections 5.1-5.5 state in
the text) beside ours, from the metrics and timings of ``r3/40`` (notebook ``r3/40_transfer_and_timing``),
and the diagnosis of an A3C run: did it learn, and did its policy collapse (``r3/70``)?"""
from __future__ import annotations

import numpy as np
import pandas as pd
from pydantic import NonNegativeInt, PositiveInt

from ..pipeline.params import notebook_params
from ..rl import diagnostics
from . import r3_path_following as rpf
from .r3_path_following import FIXED_LEVEL, SPECS, episodes_to_level, moving_average, paper_table, plateau

DIAGNOSIS_KEYS = ("profile", "run", "seed")   # the key of a run in run_diagnosis

# fact key of the paper table -> (our metric, how ours is defined)
OURS = {
    "manta_straight_episodes_to_converge": ("car_scratch_episodes_to_converge", "episodes to 95 % of the plateau (50-ep. average)"),
    "manta_straight_final_scaled_reward": ("car_scratch_plateau", "mean scaled reward of the last 100 episodes"),
    "manta_curved_relative_training_time": ("car_curved_over_straight_episodes", "curved / straight episodes to converge"),
    "mariner_episodes_to_converge": ("ship_scratch_episodes_to_converge", "episodes to 95 % of the plateau (50-ep. average)"),
    "transfer_finetune_episodes": ("finetune_episodes_to_converge", "car episodes to 95 % of the car-from-scratch plateau"),
    "transfer_only_cross_track_error_m": ("zero_shot_settled_mean_abs_e_m", "mean abs(e) over the second half, zero-shot"),
    "specially_trained_max_cross_track_error_m": ("car_trained_settled_max_abs_e_m", "max abs(e) over the second half, car-trained"),
    "transfer_speedup_total_time": ("transfer_speedup_formula", "car-from-scratch time / (ship + fine-tune), Table 2 costs"),
    "mariner_vs_manta_time_per_step_1_thread": ("car_over_ship_step_1", "car / ship seconds per A3C step, 1 worker"),
    "mariner_vs_manta_time_to_master_straight_path": ("car_over_ship_time_to_master", "car / ship time to converge, Table 2 costs"),
}


def result_facts(metrics: dict, timings: dict) -> tuple[pd.DataFrame, pd.DataFrame]:
    """One row per fact of the paper table: ``fact``, ``value`` (ours) and how ours is defined; facts
    whose metric is one of the stage's ``timings`` (wall clock) form the second table
    (``r3_results_facts_timing``), the others, from ``metrics``, the first."""
    rows = []
    for fact in paper_table("r3_results_facts").fact:
        if fact in OURS:
            metric, definition = OURS[fact]
            value = timings[metric] if metric in timings else metrics[metric]
            rows.append({"fact": fact, "value": value, "our_metric": metric, "definition": definition})
        elif fact == "action_penalty_beta_smooth":
            rows.append({"fact": fact, "value": SPECS["car_straight_beta01"].beta, "our_metric": "",
                         "definition": "beta of our run (r3/50)"})
        elif fact == "action_penalty_beta_degenerate":
            rows.append({"fact": fact, "value": SPECS["ship_curved_beta04"].beta, "our_metric": "",
                         "definition": "beta of our run (r3/50)"})
        else:
            raise ValueError(f"r3_results_facts has a fact {fact!r} with no counterpart here; known: {sorted(OURS)}")
    facts = pd.DataFrame(rows)
    timed = facts.our_metric.isin(list(timings))
    return facts[~timed].reset_index(drop=True), facts[timed].reset_index(drop=True)


def run_diagnosis(records: dict, level: float = FIXED_LEVEL) -> pd.DataFrame:
    """One row per run (``records``: ``(profile, run, seed) -> episode records``, :data:`DIAGNOSIS_KEYS`): the best 50-episode moving average
    of the scaled reward, the plateau (last 100), episodes to the fixed ``level`` and ``reaches_level``
    (success), the actor's state over the last 100 episodes (mean |pre-tanh mean|, mean sigma, share of
    saturated steps) and its update sizes (median ``update_shift`` of the first and the last 100
    episodes), and ``collapsed``: :func:`reprolib.rl.diagnostics.collapsed`, the one collapse rule."""
    rows = []
    for key, r in records.items():
        scaled = r.scaled_reward.to_numpy()
        last = r.iloc[-diagnostics.LAST_EPISODES:]
        steps = episodes_to_level(scaled, level)
        rows.append({**dict(zip(DIAGNOSIS_KEYS, key)), "episodes": len(r),
                     "peak_moving_average": float(moving_average(scaled).max()), "plateau": plateau(scaled),
                     f"episodes_to_{level:g}": steps, "reaches_level": bool(np.isfinite(steps)),
                     "final_mean_abs_action": float(last.mean_abs_action.mean()),
                     "final_mean_abs_pre_tanh": float(last.mean_abs_pre_tanh.mean()),
                     "final_mean_sigma": float(last.mean_sigma.mean()),
                     "final_share_saturated": diagnostics.final_share_saturated(r),
                     "early_update_shift": float(r.update_shift.iloc[:diagnostics.LAST_EPISODES].median()),
                     "late_update_shift": float(last.update_shift.median()),
                     "collapsed": diagnostics.collapsed(r)})
    return pd.DataFrame(rows)


# ------------------------------------------------------------- every run of every profile (r3/70)

# the runs of r3/20-r3/50 (SPECS) and of the r3/60 ablations, each under its profile / variant
ABLATION_RUN = "{base_run} (r3/60)"
# the comparison of the declared variants on the two tasks that have them: (label, profile, run) per task
SIDE_BY_SIDE = {
    "car_straight": (("Table 1", "table1", "car_straight"),
                     ("actor lr 1e-4 (declared variant)", "actor_lr_1e-4", "car_straight"),
                     ("1 worker (declared variant)", "one_worker", "car_straight (r3/60)")),
    "ship_straight": (("Table 1", "table1", "ship_straight"),
                      ("actor lr 1e-4 (declared variant)", "actor_lr_1e-4", "ship_straight"),
                      ("1 worker (declared variant)", "one_worker", "ship_straight (r3/60)")),
}


def collect_runs(root, profiles=None) -> dict:
    """``(profile, run, seed) -> episode records`` of every A3C run on disk under ``root``: the runs of
    r3/20-r3/50 in each profile (:data:`~reprolib.experiments.r3_path_following.PROFILES`) and the r3/60
    ablations (profile = the ablation's variant, run = ``"<base run> (r3/60)"``)."""
    from . import r3_a3c_stability as stability   # it imports this module: import at call time

    runs = {}
    for profile in profiles or rpf.PROFILES:
        for name in SPECS:
            if (rpf.runs_root(root, profile) / name).exists():
                for seed in rpf.seeds_on_disk(root, name, profile):
                    runs[(profile, name, seed)] = rpf.load_records(root, name, seed, profile)
    for base_run in stability.BASE_RUNS:
        if stability.records_files(root, base_run)[0].exists():
            records = stability.load_records(root, base_run)
            for (variant, seed), r in records.groupby(list(stability.RUN_KEYS), sort=False):
                runs[(variant, ABLATION_RUN.format(base_run=base_run), int(seed))] = r.reset_index(drop=True)
    return runs


def side_by_side(aggregates: pd.DataFrame, diagnosis: pd.DataFrame) -> pd.DataFrame:
    """The declared variants beside Table 1 on car straight and Mariner straight: one row per (task,
    variant) with the runs' aggregates (:func:`reprolib.common.run_aggregates.aggregate_table` rows keyed
    by ``profile, run``) and the median logged actor state (update shift early, share saturated late)."""
    rows = []
    agg = aggregates.set_index(["profile", "run"])
    for task, entries in SIDE_BY_SIDE.items():
        for label, profile, run in entries:
            if (profile, run) not in agg.index:
                continue
            d = diagnosis[(diagnosis.profile == profile) & (diagnosis.run == run)]
            rows.append({"task": task, "variant": label, "profile": profile, "run": run, **agg.loc[(profile, run)].to_dict(),
                         "median_early_update_shift": float(d.early_update_shift.median()),
                         "median_final_share_saturated": float(d.final_share_saturated.median())})
    return pd.DataFrame(rows)


@notebook_params
class RunsParams:
    """``r3/70_a3c_runs``."""
    bootstrap_reps: PositiveInt = 2000     # bootstrap replicates of every interval
    seed: NonNegativeInt = 0               # of the bootstrap
    output_root: str = "scratch"
