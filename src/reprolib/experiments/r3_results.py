"""R3's result facts (``data/paper_values/r3_results_facts.csv``: the numbers sections 5.1-5.5 state in
the text) beside ours, from the headline metrics of ``r3/40`` (notebook ``r3/40_transfer_and_timing``)."""
from __future__ import annotations

import pandas as pd

from .r3_path_following import SPECS, paper_table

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


def result_facts(metrics: dict) -> pd.DataFrame:
    """One row per fact of the paper table: ``fact``, ``value`` (ours) and how ours is defined."""
    rows = []
    for fact in paper_table("r3_results_facts").fact:
        if fact in OURS:
            metric, definition = OURS[fact]
            rows.append({"fact": fact, "value": metrics[metric], "our_metric": metric, "definition": definition})
        elif fact == "action_penalty_beta_smooth":
            rows.append({"fact": fact, "value": SPECS["car_straight_beta01"].beta, "our_metric": "",
                         "definition": "beta of our run (r3/50)"})
        elif fact == "action_penalty_beta_degenerate":
            rows.append({"fact": fact, "value": SPECS["ship_curved_beta04"].beta, "our_metric": "",
                         "definition": "beta of our run (r3/50)"})
        else:
            raise ValueError(f"r3_results_facts has a fact {fact!r} with no counterpart here; known: {sorted(OURS)}")
    return pd.DataFrame(rows)
