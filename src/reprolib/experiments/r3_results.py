"""R3's result facts (``data/paper_values/r3_results_facts.csv``: the numbers sections 5.1-5.5 state in
the text) beside ours, from the metrics and timings of ``r3/40`` (notebook ``r3/40_transfer_and_timing``),
and the diagnosis of every A3C run of r3/20-r3/40: did it learn, and did its policy collapse?"""
from __future__ import annotations

import numpy as np
import pandas as pd

from .r3_path_following import PLATEAU_LAST, SPECS, WINDOW, moving_average, paper_table, plateau

FIXED_LEVEL = 0.8     # the report's car plateau (section 5.1), for episodes_to_level
SATURATED = 0.97      # last-100-episode mean |action| of a saturated (collapsed) policy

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


def episodes_to_level(scaled_reward, level: float, window: int = WINDOW) -> float:
    """Episodes until the ``window``-episode moving average of the scaled reward first reaches the fixed
    ``level`` (NaN if never): a sensitivity check of the plateau-relative rule of ``r3_path_following``."""
    ma = moving_average(scaled_reward, window)
    hit = np.flatnonzero(ma[window - 1:] >= level)
    return float(hit[0] + window) if len(hit) else float("nan")


def collapse_table(records: dict, level: float = FIXED_LEVEL) -> pd.DataFrame:
    """Per run and seed (``records``: ``(run, seed) -> episode records``): the best 50-episode moving
    average of the scaled reward, the plateau (last 100), the mean |action| of the last 100 episodes,
    episodes to the fixed ``level``, and ``collapsed``: the policy ended saturated (last-100 mean |a| >=
    :data:`SATURATED`) on a plateau below half its best -- the tanh mean stuck at +-1, from which the
    gradient through tanh cannot bring it back."""
    rows = []
    for (run, seed), r in records.items():
        scaled = r.scaled_reward.to_numpy()
        peak = float(moving_average(scaled).max())
        final_action = float(r.mean_abs_action.to_numpy()[-PLATEAU_LAST:].mean())
        plateau_value = plateau(scaled)
        rows.append({"run": run, "seed": seed, "episodes": len(r), "peak_moving_average": peak, "plateau": plateau_value,
                     "final_mean_abs_action": final_action, f"episodes_to_{level:g}": episodes_to_level(scaled, level),
                     "collapsed": bool(final_action >= SATURATED and plateau_value < 0.5 * peak)})
    return pd.DataFrame(rows)
