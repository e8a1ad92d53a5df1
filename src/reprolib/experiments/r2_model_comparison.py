"""R2 chapter 6 and Table 6.1 complete: the simulator, the five surrogates and the RL and imitation models in
one comparison, judged by one set of rules (notebook ``notebooks/r2/50_model_comparison.ipynb``).

It trains nothing. It reads what three stages wrote into the same ``output_root``:

- r2/20 (surrogates): ``reports/tables/r2_table6_1_surrogates.csv`` (the simulator and surrogate rows of
  Table 6.1) and ``reports/metrics/r2_20_lane_surrogates{,_timing}.json``;
- r2/30 (PPO, A2C): the agents ``data/r2/pose_agents`` and their training and simulation timing tables;
- r2/40 (BC from three experts, DAgger): the policies ``data/r2/imitation`` and their timing tables.

Open loop of a policy (R2 gives the RL and imitation models an open-loop tick in Table 6.1 but no protocol;
**ours**, the surrogates' own one-step protocol of r2/20): at every ``open_loop_stride``-th step ``t`` of every
test scenario, each robot's recorded poses ``t - k + 1 .. t`` go in, the policy's deterministic action gives
the pose at ``t + 1`` (:func:`~reprolib.experiments.r2_pose_agents.policy_closed_loop` for one step), and its
distance to the recorded pose is the one-step ADE (m). The verdict is r2/20's: ``"~"`` if the ADE is at most
:data:`~reprolib.experiments.r2_lane_surrogates.OPEN_LOOP_MAX_OVER_CONSTANT_VELOCITY` x the constant-velocity
predictor's on the same steps (the laxer stand-still verdict beside it).

Closed loop: every policy drives all robots of the recorded test scenes at once
(:func:`~reprolib.experiments.r2_pose_agents.closed_loop_study`, the metrics and verdict rule of the
surrogates, as r2/30 and r2/40 compute them) and, for R2 section 4.4's "still oscillates", the
**heading jerk ratio**: the mean ``|second difference of the heading|`` (rad per step squared) of the closed loop
over that of the recorded run on the same steps (1: as smooth as the recording; ours, R2 defines no measure).

Wall-clock numbers (training minutes, seconds per 20 robots x 180 s) are read from the stages that measured
them; this stage measures none, so it is not timed.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
from pydantic import NonNegativeInt, PositiveInt

from ..lane import imitation as il
from ..lane.baselines import extrapolate
from ..lane.pose_env import ACTION_HIGH, LanePoseEnv, PoseScenarios, normalise_poses
from ..lane.pose_reward import TERMS, reward_curves
from ..lane.rollout import ade
from ..lane.track import wrap_angle
from ..lane.windows import run_poses
from ..pipeline.artifacts import METRICS, TABLES
from ..pipeline.params import notebook_params
from .r2_lane_surrogates import (
    OPEN_LOOP_MAX_OVER_CONSTANT_VELOCITY,
    OPEN_LOOP_MAX_SKILL,
    SURROGATE_TABLE_6_1,
    SURROGATES,
    TABLE_6_1,  # noqa: F401 -- the published table's name, written by this stage (the notebook reads it here)
    load_dataset,
    open_loop_verdict,
)
from .r2_pose_agents import (
    IMITATION_DIR,
    RL_STAGE,
    agent_training,
    closed_loop_study,
    closed_loop_table,
    load_agent_policy,
    policy_closed_loop,
    test_reference,
)

SURROGATE_STAGE = "r2_20_lane_surrogates"
IL_STAGE = "r2_40_imitation (notebooks/r2/40_imitation.ipynb)"
#: our model names -> Table 6.1's row keys (``data/paper_values/r2_table6_1_model_comparison.csv``); A2C is extra
TABLE_6_1_KEYS = {"ppo": "RL (PPO)", "bc_simulator": "BC WeBots", "bc_rl": "BC RL", "bc_hybrid": "BC hybrid",
                  "dagger": "IL (DAgger)", "a2c": "A2C (extra)"}
PAPER_POLICIES = ("ppo", "bc_simulator", "bc_rl", "bc_hybrid", "dagger")      # the policy rows R2 reports
IL_MODELS = ("bc_simulator", "bc_rl", "bc_hybrid", "dagger")
#: R2 section 4.4 "still oscillates": a heading jerk ratio above this (twice the recording's) counts as oscillating
OSCILLATION_RATIO = 2.0
HEADLINE = ("n_open_ok_all", "best_closed_family_is_rl_il", "ppo_closed_lateral_offset_m",
            "closed_loop_oscillation_ppo")


@notebook_params
class ModelComparisonParams:
    seed: NonNegativeInt = 0               # no random draw here; kept for the provenance record
    n_history: PositiveInt = 5             # poses the policies observe (r2/30's)
    open_loop_stride: PositiveInt = 8      # test steps between one-step predictions (r2/20's train_stride)
    closed_loop_steps: PositiveInt = 150   # closed-loop horizon in 32 ms steps (paper profile: r2/30's 2500)
    closed_loop_starts: PositiveInt = 1    # start steps per test scenario (paper profile: r2/30's 4)
    output_root: str = "scratch"           # where r2/20, r2/30 and r2/40 wrote; "." in the DVC stage


# -- inputs -------------------------------------------------------------------------------------------
def _read_json(path: Path, stage: str) -> dict:
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run the {stage} stage into the same output_root first")
    return json.loads(path.read_text())


def _read_table(root: Path, name: str, stage: str) -> pd.DataFrame:
    path = Path(root) / TABLES / f"{name}.csv"
    if not path.exists():
        raise FileNotFoundError(f"{path} is missing: run the {stage} stage into the same output_root first")
    return pd.read_csv(path)


def load_policies(root: Path | str) -> dict:
    """``{(model, seed): ActorCriticPolicy}``: r2/30's PPO and A2C agents (its ``training.json``) and every
    policy r2/40 saved (``<model>_seed<k>.zip``), PPO first, then A2C, BC, DAgger."""
    card = agent_training(root)
    out = {(a, int(s)): load_agent_policy(root, a, int(s)) for a in ("ppo", "a2c") for s in card[card.algo == a].seed}
    folder = Path(root) / IMITATION_DIR
    for model in IL_MODELS:
        files = sorted(folder.glob(f"{model}_seed*.zip"), key=lambda p: int(p.stem.rsplit("seed", 1)[1]))
        if not files:
            raise FileNotFoundError(f"no {model}_seed*.zip under {folder}: run the {IL_STAGE} stage first")
        out.update({(model, int(p.stem.rsplit("seed", 1)[1])): il.load_policy(p) for p in files})
    return out


def stage_inputs(root: Path | str) -> dict:
    """The other stages' tables and metrics this comparison reads (FileNotFoundError naming the stage)."""
    root = Path(root)
    return {
        "surrogate_table": _read_table(root, SURROGATE_TABLE_6_1, SURROGATE_STAGE),
        "surrogate_metrics": _read_json(root / METRICS / f"{SURROGATE_STAGE}.json", SURROGATE_STAGE),
        "surrogate_timing": _read_json(root / METRICS / f"{SURROGATE_STAGE}_timing.json", SURROGATE_STAGE),
        "rl_training": _read_table(root, "r2_rl_training_timing", RL_STAGE),
        "rl_simulation": _read_table(root, "r2_rl_simulation_timing", RL_STAGE),
        "il_training": _read_table(root, "r2_imitation_training_timing", IL_STAGE),
        "il_simulation": _read_table(root, "r2_imitation_simulation_timing", IL_STAGE),
    }


# -- open loop ----------------------------------------------------------------------------------------
def open_loop_windows(runs: list, n_history: int, stride: int) -> dict:
    """Every ``stride``-th step ``t`` of every run (``t >= n_history - 1``, ``t + 1`` recorded): histories
    ``(S, N, n_history, 3)`` and the recorded next poses ``(S, N, 3)`` (m, m, rad)."""
    if n_history < 2:
        raise ValueError(f"n_history must be >= 2 (constant velocity needs two poses), got {n_history}")
    hist, nxt = [], []
    for run in runs:
        poses = run_poses(run)
        for t in range(n_history - 1, len(poses) - 1, int(stride)):
            hist.append(np.transpose(poses[t - n_history + 1:t + 1], (1, 0, 2)))
            nxt.append(poses[t + 1])
    if not hist:
        raise ValueError(f"the runs are too short for n_history={n_history}")
    return {"history": np.stack(hist), "next": np.stack(nxt)}


def open_loop_table(policies: dict, windows: dict) -> pd.DataFrame:
    """Per policy model: mean over seeds of the one-step ADE (m), the baselines' ADE on the same steps, the
    ratio to constant velocity and r2/20's two verdicts (module docstring)."""
    base = {kind: ade(extrapolate(kind, windows["history"], 1)[:, :, 0], windows["next"])
            for kind in ("stand still", "constant velocity")}
    per_seed = {}
    for (m, _), p in policies.items():
        pred = policy_closed_loop(p, windows["history"], 1)[:, 1]
        per_seed.setdefault(m, []).append(ade(pred, windows["next"]))
    rows = []
    for m, values in per_seed.items():
        a = float(np.mean(values))
        rows.append({"model": m, "n_seeds": len(values), "windows": int(windows["next"].shape[0]), "open_ade_m": a,
                     "open_stand_still_ade_m": base["stand still"], "open_constant_velocity_ade_m": base["constant velocity"],
                     "open_ade_over_constant_velocity": a / base["constant velocity"],
                     "open_verdict": open_loop_verdict(a, base["constant velocity"], OPEN_LOOP_MAX_OVER_CONSTANT_VELOCITY),
                     "open_verdict_vs_stand_still": open_loop_verdict(a, base["stand still"], OPEN_LOOP_MAX_SKILL)})
    return pd.DataFrame(rows)


# -- closed loop --------------------------------------------------------------------------------------
def heading_jerk(poses) -> float:
    """Mean ``|second difference of theta|`` (rad per step squared, differences wrapped) of poses ``(B, T, N, 3)``."""
    theta = np.asarray(poses, dtype=np.float64)[..., 2]
    rate = wrap_angle(np.diff(theta, axis=1))
    return float(np.mean(np.abs(np.diff(rate, axis=1))))


def closed_loop_comparison(policies: dict, data: dict, params: ModelComparisonParams) -> pd.DataFrame:
    """r2/30's and r2/40's closed-loop table for every policy model (means over seeds, verdict), with the
    heading jerk ratio of each seed's closed loop over the recording's (its mean over seeds)."""
    ref = test_reference(data, params)
    study = closed_loop_study(policies, ref, data["track"], params)
    recorded = heading_jerk(ref["poses"][:, 1:])
    ratios = {}
    for (m, _), poses in study["poses"].items():
        ratios.setdefault(m, []).append(heading_jerk(poses[:, 1:]) / recorded)
    table = closed_loop_table(study["per_seed"], params)
    table["closed_heading_jerk_ratio"] = [float(np.mean(ratios[m])) for m in table.model]
    table["recorded_heading_jerk"] = recorded
    return table


# -- the setup of R2 chapter 4 (claims R2-15, R2-16) ----------------------------------------------------
def environment_setup(data: dict, params: ModelComparisonParams) -> dict:
    """The action box and observation range of ``reprolib/LanePose-v0`` as built (R2 section 4.1) and the
    range of each reward term over Figures 4.2-4.8's grids (section 4.3)."""
    env = LanePoseEnv(data["pose_test"], n_history=params.n_history, episode_length=2)
    high = np.asarray(env.action_space.high, dtype=np.float64)
    recorded = normalise_poses(np.concatenate([run_poses(r) for r in data["test"]]).reshape(-1, 3))
    curves = reward_curves()
    span = curves.groupby("term")["value"].agg(["min", "max"])
    others = [t for t in TERMS if t != "lane"]
    return {
        "rl_action_space_bounds": "/".join(f"[{-h:g},{h:g}]" for h in high),
        "action_high_dx": float(high[0]), "action_high_dy": float(high[1]), "action_high_dtheta": float(high[2]),
        "action_high_is_r2": int(np.allclose(high, ACTION_HIGH)),
        "obs_recorded_min": float(recorded.min()), "obs_recorded_max": float(recorded.max()),
        "n_history": params.n_history, "n_reward_terms": len(TERMS),
        "reward_terms_range": "; ".join(f"{t} [{span.loc[t, 'min']:.3g}, {span.loc[t, 'max']:.3g}]" for t in TERMS),
        "reward_lane_min": float(span.loc["lane", "min"]), "reward_lane_max": float(span.loc["lane", "max"]),
        "reward_other_terms_min": float(span.loc[others, "min"].min()),
        "reward_other_terms_max": float(span.loc[others, "max"].max()),
    }


def setup_table(setup: dict) -> pd.DataFrame:
    """:func:`environment_setup` as rows ``quantity, value`` (values as text)."""
    return pd.DataFrame({"quantity": list(setup), "value": [f"{v:.6g}" if isinstance(v, float) else str(v)
                                                            for v in setup.values()]})


# -- Table 6.1 ----------------------------------------------------------------------------------------
def minutes_and_seconds(inputs: dict) -> tuple[dict, dict]:
    """``({model: mean training minutes}, {model: simulation seconds})`` of the policy models, read from
    r2/30's and r2/40's timing tables (BC RL and BC hybrid: the fit only, without the PPO expert's minutes)."""
    rl, il_ = inputs["rl_training"], inputs["il_training"]
    minutes = {a: float(rl.loc[rl.algo == a, "train_min"].mean()) for a in ("ppo", "a2c")}
    minutes.update({m: float(il_.loc[il_.model == m, "train_min"].mean()) for m in IL_MODELS})
    sim = pd.concat([inputs["rl_simulation"], inputs["il_simulation"]]).drop_duplicates("model")
    seconds = {r.model: float(r.simulation_s) for r in sim.itertuples()}
    steps = set(sim["steps"]) | {int(inputs["surrogate_table"]["timed_steps"].iloc[0])}
    if len(steps) != 1:
        raise ValueError(f"simulation times cover different step counts {sorted(steps)}: set r2/20's timing_steps, "
                         "r2/30's and r2/40's timing_steps equal")
    return minutes, seconds


def table_6_1(inputs: dict, open_table: pd.DataFrame, closed_table: pd.DataFrame) -> pd.DataFrame:
    """All of Table 6.1: r2/20's simulator and surrogate rows, then PPO, BC x3, DAgger (R2's rows) and A2C (extra):
    the paper's columns ``open_loop`` (verdict against constant velocity), ``closed_loop``, ``training_time_min``,
    ``simulation_time_s``, then ours (``family``, ADEs, lateral offset, lane accuracy, heading jerk ratio, seeds)."""
    minutes, seconds = minutes_and_seconds(inputs)
    sur = inputs["surrogate_table"]
    m20 = inputs["surrogate_metrics"]
    keep = ["model", "open_loop", "closed_loop", "training_time_min", "simulation_time_s", "open_loop_vs_stand_still",
            "open_ade_m", "closed_ade_m", "closed_lane_acc", "n_seeds"]
    rows = sur[keep].to_dict("records")
    names = {"WeBots": None, **{r: n for n, r in zip(SURROGATES, sur.model[1:])}}
    for r in rows:
        n = names.get(r["model"])
        r["family"] = "simulator" if n is None else "surrogate"
        r["closed_lateral_offset_m"] = m20["truth_closed_lateral_offset_m" if n is None else f"{n}_closed_lateral_offset_m"]
        r["closed_heading_jerk_ratio"] = math.nan
    o, c = open_table.set_index("model"), closed_table.set_index("model")
    for m in (*PAPER_POLICIES, "a2c"):
        rows.append({"model": TABLE_6_1_KEYS[m], "open_loop": o.loc[m, "open_verdict"], "closed_loop": c.loc[m, "closed_verdict"],
                     "training_time_min": minutes[m], "simulation_time_s": seconds[m],
                     "open_loop_vs_stand_still": o.loc[m, "open_verdict_vs_stand_still"], "open_ade_m": o.loc[m, "open_ade_m"],
                     "closed_ade_m": c.loc[m, "closed_ade_m"], "closed_lane_acc": c.loc[m, "closed_lane_acc"],
                     "n_seeds": int(c.loc[m, "n_seeds"]), "family": "rl" if m in ("ppo", "a2c") else "imitation",
                     "closed_lateral_offset_m": c.loc[m, "closed_lateral_offset_m"],
                     "closed_heading_jerk_ratio": c.loc[m, "closed_heading_jerk_ratio"]})
    cols = ["model", "open_loop", "closed_loop", "training_time_min", "simulation_time_s", "family",
            "open_loop_vs_stand_still", "open_ade_m", "closed_ade_m", "closed_lateral_offset_m", "closed_lane_acc",
            "closed_heading_jerk_ratio", "n_seeds"]
    return pd.DataFrame(rows)[cols]


# -- metrics ------------------------------------------------------------------------------------------
def metrics(setup: dict, open_table: pd.DataFrame, closed_table: pd.DataFrame, inputs: dict,
            params: ModelComparisonParams) -> dict:
    """Result numbers (registry names where it has them: R2-15, 16, 17, 26, 27, 31)."""
    m20 = inputs["surrogate_metrics"]
    o, c = open_table.set_index("model"), closed_table.set_index("model")
    out = {**setup, "closed_loop_steps": params.closed_loop_steps, "open_loop_stride": params.open_loop_stride,
           "rl_il_open_loop_compared": 1, "oscillation_ratio_threshold": OSCILLATION_RATIO,
           # r2/20's Table 6.1 rows (R2's LSTM reads the 20-robot matrix): its *_thesis aggregates
           "n_open_ok_vs_constant_velocity": int(m20["n_open_ok_vs_constant_velocity_thesis"])}
    for m in (*PAPER_POLICIES, "a2c"):
        out.update({f"{m}_open_ade_m": float(o.loc[m, "open_ade_m"]),
                    f"{m}_open_ade_over_constant_velocity": float(o.loc[m, "open_ade_over_constant_velocity"]),
                    f"{m}_open_ok_vs_constant_velocity": int(o.loc[m, "open_verdict"] == "~"),
                    f"{m}_closed_ade_m": float(c.loc[m, "closed_ade_m"]), f"{m}_closed_lane_acc": float(c.loc[m, "closed_lane_acc"]),
                    f"{m}_closed_lateral_offset_m": float(c.loc[m, "closed_lateral_offset_m"]),
                    f"{m}_closed_heading_jerk_ratio": float(c.loc[m, "closed_heading_jerk_ratio"]),
                    f"{m}_closed_verdict": str(c.loc[m, "closed_verdict"]),
                    f"{m}_closed_yes": int(c.loc[m, "closed_verdict"] == "yes"),
                    f"{m}_closed_partly": int(c.loc[m, "closed_verdict"] == "~")})
    out["n_rl_il_open_ok"] = sum(out[f"{m}_open_ok_vs_constant_velocity"] for m in PAPER_POLICIES)
    out["n_open_ok_all"] = out["n_open_ok_vs_constant_velocity"] + out["n_rl_il_open_ok"]
    out["surrogates_best_open_ade_m"] = min(m20[f"{n}_open_ade_m"] for n in SURROGATES)
    out["rl_il_best_open_ade_m"] = min(out[f"{m}_open_ade_m"] for m in PAPER_POLICIES)
    out["surrogates_beat_rl_il_open"] = int(out["surrogates_best_open_ade_m"] < out["rl_il_best_open_ade_m"])
    out["surrogates_min_closed_lateral_offset_m"] = float(m20["min_closed_lateral_offset_m_thesis"])
    out["rl_il_min_closed_lateral_offset_m"] = min(out[f"{m}_closed_lateral_offset_m"] for m in PAPER_POLICIES)
    out["n_rl_il_beat_best_surrogate_closed"] = sum(
        int(out[f"{m}_closed_lateral_offset_m"] < out["surrogates_min_closed_lateral_offset_m"]) for m in PAPER_POLICIES)
    out["best_closed_family_is_rl_il"] = int(out["rl_il_min_closed_lateral_offset_m"] < out["surrogates_min_closed_lateral_offset_m"])
    best = min(PAPER_POLICIES, key=lambda m: out[f"{m}_closed_lateral_offset_m"])
    out["closed_loop_best_model_family"] = (f"{TABLE_6_1_KEYS[best]} (RL / imitation)" if out["best_closed_family_is_rl_il"]
                                            else "a surrogate")
    out["ppo_beats_surrogates_closed"] = int(out["ppo_closed_lateral_offset_m"] < out["surrogates_min_closed_lateral_offset_m"])
    out["closed_loop_oscillation_ppo"] = out["ppo_closed_heading_jerk_ratio"]
    out["ppo_oscillates"] = int(out["ppo_closed_heading_jerk_ratio"] > OSCILLATION_RATIO)
    out["n_rl_il_closed_not_no"] = sum(out[f"{m}_closed_yes"] + out[f"{m}_closed_partly"] for m in PAPER_POLICIES)
    out["closed_loop_ok_rl_il"] = "; ".join(f"{TABLE_6_1_KEYS[m]} {out[f'{m}_closed_verdict']}" for m in PAPER_POLICIES)
    return out


def timing_metrics(inputs: dict) -> dict:
    """Wall-clock numbers read from r2/20, r2/30 and r2/40 (registry: R2-26, 32, 33): training minutes, simulation
    seconds of 20 robots x ``timing_steps``, the speed-up over our simulator and the RL / imitation ratio."""
    minutes, seconds = minutes_and_seconds(inputs)
    t20 = inputs["surrogate_timing"]
    out = {f"train_time_min_{m}": v for m, v in minutes.items()}
    out.update({f"simulation_s_{m}": v for m, v in seconds.items()})
    out["simulator_s_single"] = float(t20["simulator_s_single"])
    out["rl_il_simulation_s_max"] = max(seconds[m] for m in PAPER_POLICIES)
    out["speedup_rl_il_vs_webots"] = out["simulator_s_single"] / out["rl_il_simulation_s_max"]
    out["train_time_min_il_max"] = max(minutes[m] for m in IL_MODELS)
    out["train_time_rl_vs_il"] = minutes["ppo"] / out["train_time_min_il_max"]
    out["train_time_min_surrogates_max"] = float(t20["train_time_min_surrogates_max"])
    out["train_time_min_rl_il_min"] = min(minutes[m] for m in PAPER_POLICIES)
    out["surrogates_train_faster"] = int(out["train_time_min_surrogates_max"] < out["train_time_min_rl_il_min"])
    return out


# -- figure -------------------------------------------------------------------------------------------
FAMILY_COLORS = {"simulator": "tab:green", "surrogate": "tab:gray", "rl": "tab:red", "imitation": "tab:purple"}


def plot_comparison(axes, table: pd.DataFrame, constant_velocity_ade_m: float):
    """Three panels over all models: one-step ADE (m; dashed: constant velocity's on the same steps),
    closed-loop lateral offset (m) and lane accuracy, bars coloured by family."""
    y = np.arange(len(table))
    colors = [FAMILY_COLORS[f] for f in table.family]
    panels = [("open_ade_m", "one-step ADE (m), log"), ("closed_lateral_offset_m", "closed-loop lateral offset (m), log"),
              ("closed_lane_acc", "closed-loop lane accuracy")]
    for ax, (col, label) in zip(axes, panels):
        values = pd.to_numeric(table[col], errors="coerce").to_numpy(dtype=float)
        ax.barh(y, np.nan_to_num(values, nan=0.0), color=colors)
        ax.set_yticks(y, table.model)
        ax.invert_yaxis()
        ax.set_xlabel(label)
        if col != "closed_lane_acc":
            ax.set_xscale("log")
        ax.grid(alpha=0.3, axis="x", which="both")
    axes[0].axvline(constant_velocity_ade_m, color="k", ls="--", lw=1, label="constant velocity")
    axes[0].legend(fontsize=8, loc="lower right")
    for family, color in FAMILY_COLORS.items():
        axes[-1].barh([0], [0], color=color, label=family)
    axes[-1].legend(fontsize=8, loc="lower right")


def load_data(root: Path | str) -> dict:
    """r2/10's runs (:func:`~reprolib.experiments.r2_lane_surrogates.load_dataset`) and ``pose_test``."""
    data = load_dataset(root)
    data["pose_test"] = PoseScenarios(data["test"])
    return data
