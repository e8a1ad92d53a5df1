"""R2 chapters 3 and 6: neural surrogates of the lane simulator, open and closed loop, their speed
(notebook ``r2/20_lane_surrogates``; the benchmark ``benchmarks/lane_surrogate_speed.py`` reuses
:func:`timing`).

Reads the scenario runs and the scenario-level train/val/test split of ``r2/10_lane_dataset``
(``data/r2/lane_runs/``, ``data/r2/lane_preprocessing.npz``). PyBullet stands in for Webots.

Steps
-----
1. **Cross-validation of (n, m)** (section 3.2: n past poses in, m future deltas out; R2 sweeps
   n = 1..10, m = 1..5). Our grid is ``cv_n_past x cv_n_future`` (paper profile: n in {1, 2, 4, 8},
   m in {1, 3, 5}, a coarser grid to fit the time budget), on ``cv_model`` (the MLP), with
   ``cv_folds`` scenario-level folds over the training + validation scenarios (the test scenarios
   are never seen). Score of a fold: the closed-loop ADE (m) over ``cv_steps`` steps from
   ``closed_loop_starts`` true histories per held-out scenario (R2's stated aim for n and m is to
   "navigate through the entire simulation horizon", so the score is closed loop); the one-step
   open-loop ADE is beside it. **Choice**: the smallest mean closed-loop ADE over folds (non-finite
   counts as infinite; ties: smaller open-loop ADE, then smaller n, then smaller m) is used for all
   five models.
2. **Training** (section 3.1, open loop): every model of :data:`SURROGATES` with ``n_seeds`` seeds
   (model init and minibatch seed ``seed + k``), on the training scenarios' windows (every
   ``train_stride``-th step), ``epochs`` of Adam (``lr``, ``batch_size`` scenes), validation loss on
   the validation scenarios. R2's GAT learning-rate schedule ("lr = 0.1 t / 40") is not reproduced:
   every model uses the same fixed Adam ``lr``.
3. **Open loop** on every window of the test scenarios: ``open_ade`` = ADE (m) of the one-step-ahead
   prediction from the true history, ``open_fde`` = displacement error (m) at the m-th predicted
   step (equal to ``open_ade`` when m = 1). References: the kinematic baselines of
   :mod:`reprolib.lane.baselines` (stand still, constant velocity, constant speed and turn rate) on the
   same windows, from the last two true poses (:func:`~reprolib.lane.baselines.padded_history`: a run's
   first window repeats its start pose, where the robots are at rest), and the model's ADE over each.
4. **Closed loop** (Figure 3.2): from true histories at ``closed_loop_starts`` start steps of every
   test scenario (and of the validation scenarios for the non-graph models: they pick the fix's
   model), all robots of all scenes at once, the model's first predicted delta is fed back for
   ``closed_loop_steps`` steps (R2 runs the whole scenario; the paper profile runs 80 s of the
   119 s runs). Metrics over steps 1..H: ADE, FDE (m), lane accuracy (share of robot-steps in the
   true lane, i.e. the lane-keeping share), heading error (rad), the share of finite poses, and the
   metrics of :mod:`reprolib.lane.metrics` that tell phase drift from leaving the lane: lateral offset
   from the nearest lane centre and lateral error against the truth (m), off-track share, near-collision
   pairs per scene and step, speed error (m/s), signed and absolute along-track phase error (m).
   References: the three kinematic baselines from the same starts and 2-pose histories, the recorded
   ground truth itself (its own lateral offset and near collisions), and the simulator itself re-run from
   every test scenario's start with all robots moved 1 mm along the track (:func:`simulator_reference`:
   how well the ground truth tracks its own recording).
5. **Verdicts** (Table 6.1's columns, computed, not typed): open loop ``"~"`` (R2's mark) when the
   one-step ADE is at most :data:`OPEN_LOOP_MAX_SKILL` times the stand-still predictor's, else
   ``"no"`` (a lax rule: beside it, ``open_verdict_vs_constant_velocity`` is ``"~"`` only when the
   one-step ADE is at most :data:`OPEN_LOOP_MAX_OVER_CONSTANT_VELOCITY` times constant velocity's);
   closed loop ``"yes"`` when lane accuracy >= :data:`CLOSED_LOOP_MIN_LANE_ACC` **and**
   ADE <= :data:`CLOSED_LOOP_MAX_ADE_M` (one lane width), ``"~"`` when exactly one holds, ``"no"``
   otherwise (:func:`closed_loop_verdict`), on the means over seeds.
6. **The fix** (beyond R2, after section 3.4's diagnosis): the best non-graph model (smallest mean
   validation closed-loop ADE) and the GAT retrained with noise injection (``fix_noise_std``) and a
   multi-step rollout loss (``fix_rollout_steps``; see :mod:`reprolib.lane.training`), for
   ``fix_n_seeds`` seeds, compared closed loop on the test scenarios.
7. **Timing** (section 3.4, Table 6.1): :func:`timing` runs the ground-truth PyBullet simulator
   (unchanged) for one ``timing_steps``-step, 20-robot scenario (5625 steps = 180 s) and each
   surrogate's closed loop of the same length, single scenario and batched over ``timing_scenes``
   scenes, one torch thread, GNN graph-building seconds separately. Speed-ups are ratios measured
   side by side on this machine (R2's absolute times come from other hardware).

Wall-clock numbers (training seconds, the timing) differ on every run: they sit in the ``_timing``
tables (:func:`~reprolib.experiments.r2_lane_dataset.split_timing`), ``r2_surrogate_timing``, Table 6.1's
time columns and :func:`timing_metrics`, never in the other result tables or :func:`metrics`, so the
same seed gives byte-identical results.

Seeds: CV fits use ``seed``; model k uses ``seed + k`` for its weights and minibatches (the fix the
same); the timing scenario is ``LaneScenario.from_seed(seed)``.
"""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Annotated, Literal, Mapping

import numpy as np
import pandas as pd
import torch
from pydantic import Field, NonNegativeFloat, NonNegativeInt, PositiveFloat, PositiveInt, field_validator
from tqdm.auto import tqdm

from ..lane.baselines import BASELINES, baseline_closed_loop, baseline_open_loop, padded_history
from ..lane.metrics import closed_loop_metrics
from ..lane.simulator import LaneScenario, simulate
from ..lane.track import Track
from ..lane.dataset import load_run, scenario_from_dataset
from ..lane.rollout import ade, closed_loop, fde, heading_error, lane_accuracy, open_loop, reference, time_closed_loop
from ..lane.surrogates import SURROGATES, Surrogate, make_surrogate
from ..lane.training import TrainingRecord, train_surrogate
from ..lane.windows import Scaler, Windows, make_windows, run_poses
from ..common.torch_training import seeded_torch
from ..pipeline.artifacts import atomic_path
from ..pipeline.params import notebook_params
from .r2_lane_dataset import DATA_DIR, PREPROCESSING, SPLITS, draw_track, scenario_file

DATASET_STAGE = "r2_10_lane_dataset (notebooks/r2/10_lane_dataset.ipynb)"
SURROGATE_DIR = "data/r2/surrogates"
NON_GRAPH = ("mlp", "cnn", "lstm")
GRAPH = ("gcn", "gat")
#: Table 6.1's ``model`` spelling (the paper CSV's keys); the simulator row keeps "WeBots" so the report
#: puts the paper's Webots beside our PyBullet stand-in
MODEL_KEYS = {"mlp": "MLP", "cnn": "CNN", "lstm": "LSTM", "gcn": "GNN: GCN", "gat": "GNN: GAT"}
SIMULATOR_KEY = "WeBots"
TABLE_6_1 = "r2_table6_1_model_comparison"   # the published table (all models: r2/50 writes it)
SURROGATE_TABLE_6_1 = "r2_table6_1_surrogates"  # its simulator and surrogate rows, as this stage writes them
STEP_S = 0.032                          # s, R2's (and the dataset's) control step
STEPS_180S = 5625                       # 180 s scenario at 32 ms per step
CLOSED_LOOP_MIN_LANE_ACC = 0.9          # closed loop "yes" needs >= 90 % of robot-steps in the true lane
CLOSED_LOOP_MAX_ADE_M = Track().lane_width   # ... and a mean position error of at most one lane width (0.2 m)
SIM_SHIFT_M = 0.001                     # m, start-position shift of the perturbed-simulator reference
OPEN_LOOP_MAX_SKILL = 0.25              # open loop "~": one-step ADE <= 0.25 x the stand-still predictor's
OPEN_LOOP_MAX_OVER_CONSTANT_VELOCITY = 1.0   # stricter open loop "~": one-step ADE <= constant velocity's
#: column / metric stems of the kinematic baselines (:data:`reprolib.lane.baselines.BASELINES`)
BASELINE_STEMS = {kind: kind.replace(" ", "_") for kind in BASELINES}
GROUND_TRUTH_ROW = "ground truth (recorded)"
#: the numbers of R2's main claims: open loop fine, closed loop fails (R2-11, 12, 26, 30), GAT beats GCN (R2-13),
#: and whether the fix beyond R2 keeps the robots in their lanes
HEADLINE = ("n_open_ok", "n_closed_faithful", "closed_loop_error_growth_mlp_cnn_lstm", "closed_loop_error_gat",
            "gat_minus_gcn_closed_ade_m", "fix_closed_lane_acc")
COLORS = {"mlp": "tab:blue", "cnn": "tab:orange", "lstm": "tab:green", "gcn": "tab:purple", "gat": "tab:red",
          "stand still": "0.5", "constant velocity": "0.2", "constant turn rate": "tab:brown", "simulator": "k"}

Grid = Annotated[list[PositiveInt], Field(min_length=1)]     # a list of distinct ints, e.g. [1, 2, 4, 8]


@notebook_params
class LaneSurrogatesParams:
    seed: NonNegativeInt = 0                 # CV fits use seed; model k uses seed + k
    n_seeds: PositiveInt = 1                 # trained models per surrogate (paper profile: 3)
    epochs: PositiveInt = 2                  # Adam epochs of every model
    batch_size: PositiveInt = 64             # scenes (of all robots) per Adam step
    lr: PositiveFloat = 1e-3                 # Adam learning rate
    train_stride: PositiveInt = 1            # training windows every k-th step (consecutive 32 ms steps are near copies)
    cv_n_past: Grid = Field(default_factory=lambda: [1, 4])     # CV grid of n (past poses in)
    cv_n_future: Grid = Field(default_factory=lambda: [1, 3])   # CV grid of m (future deltas out)
    cv_folds: Annotated[int, Field(ge=2)] = 2    # scenario-level folds over the train + val scenarios
    cv_epochs: PositiveInt = 2               # epochs of each CV fit
    cv_model: Literal["mlp", "cnn", "lstm", "gcn", "gat"] = "mlp"
    cv_steps: PositiveInt = 30               # closed-loop steps of the CV score
    closed_loop_steps: PositiveInt = 60      # closed-loop horizon (steps of 32 ms) on the test scenarios
    closed_loop_starts: PositiveInt = 2      # start steps per scenario (true histories)
    fix_noise_std: NonNegativeFloat = 0.005  # m / rad, noise injection of the fix (0: off)
    fix_rollout_steps: PositiveInt = 3       # k of the fix's multi-step rollout loss (1: off)
    fix_n_seeds: PositiveInt = 1             # seeds of each fixed model (<= n_seeds)
    timing_steps: PositiveInt = 100          # steps of the timed scenario (5625 = 180 s)
    timing_scenes: PositiveInt = 100         # scenes of the batched timing
    timing_repeats: PositiveInt = 1          # best of this many timings, simulator and surrogates alike
    output_root: str = "scratch"             # where r2/10 wrote its data; "." in the DVC stage

    @field_validator("cv_n_past", "cv_n_future")
    @classmethod
    def _unique(cls, v):
        if len(set(v)) != len(v):
            raise ValueError(f"grid values must be unique, got {v}")
        return v

    @field_validator("fix_rollout_steps")
    @classmethod
    def _fix_does_something(cls, v, info):
        if v == 1 and info.data.get("fix_noise_std") == 0:
            raise ValueError("the fix needs fix_noise_std > 0 or fix_rollout_steps > 1 (both off trains the baseline again)")
        return v

    @field_validator("fix_n_seeds")
    @classmethod
    def _fix_seeds(cls, v, info):
        n = info.data.get("n_seeds")
        if n is not None and v > n:
            raise ValueError(f"fix_n_seeds must be <= n_seeds = {n}, got {v}")
        return v


# -- data -------------------------------------------------------------------------------------------
def load_dataset(root: Path | str) -> dict:
    """The runs of ``r2/10`` by split: ``{"train", "val", "test"}: [run dicts]``, ``ids`` (scenario
    indices per split), ``track`` and ``n_robots``. Raises FileNotFoundError naming the stage."""
    root = Path(root)
    prep = root / "data" / f"{PREPROCESSING}.npz"
    if not prep.exists():
        raise FileNotFoundError(f"{prep} is missing: run the {DATASET_STAGE} stage with output_root={str(root)!r} first")
    with np.load(prep) as z:
        ids = {s: [int(i) for i in z[f"{s}_scenarios"]] for s in SPLITS}
    out: dict = {"ids": ids}
    for split, idx in ids.items():
        if not idx:
            raise ValueError(f"the {split} split of {prep} is empty: the {DATASET_STAGE} stage needs n_scenarios >= 3")
        paths = [root / DATA_DIR / scenario_file(i) for i in idx]
        missing = [str(p) for p in paths if not p.exists()]
        if missing:
            raise FileNotFoundError(f"scenario files {missing} are missing: run the {DATASET_STAGE} stage with "
                                    f"output_root={str(root)!r} first")
        out[split] = [load_run(p) for p in paths]
    runs = out["train"] + out["val"] + out["test"]
    robots = {r["x"].shape[1] for r in runs}
    if len(robots) != 1:
        raise ValueError(f"the scenarios have different robot counts {sorted(robots)}")
    out["n_robots"] = robots.pop()
    out["n_steps"] = min(len(r["t"]) for r in runs)
    out["track"] = scenario_from_dataset(runs[0]).track
    return out


def start_steps(n_steps_run: int, n_past: int, horizon: int, k: int, name: str = "closed_loop_steps") -> np.ndarray:
    """``k`` start steps (last history steps) spread over ``[n_past - 1, n_steps_run - 1 - horizon]``
    (duplicates removed); ValueError naming ``name`` if the horizon does not fit the run."""
    lo, hi = n_past - 1, n_steps_run - 1 - horizon
    if hi < lo:
        raise ValueError(f"{name}={horizon} does not fit runs of {n_steps_run} steps with n_past={n_past}: "
                         f"allowed {name} <= {n_steps_run - n_past}")
    return np.unique(np.linspace(lo, hi, k).round().astype(np.int64))


def scene_reference(runs: list, n_past: int, horizon: int, k: int, start_n_past: int | None = None,
                    name: str = "closed_loop_steps") -> dict:
    """True histories, poses and lanes (:func:`reference`) of ``k`` starts per run, all runs at once;
    starts are placed for ``start_n_past`` (default ``n_past``) so models of different n share them."""
    T = min(len(r["t"]) for r in runs)
    starts = start_steps(T, max(n_past, start_n_past or n_past), horizon, k, name)
    ref = reference([r for r in runs for _ in starts], np.tile(starts, len(runs)), n_past, horizon)
    ref["starts"] = starts
    return ref


# -- metrics ----------------------------------------------------------------------------------------
def open_metrics(model: Surrogate, windows: Windows) -> dict:
    """One-step ADE (m), m-th step FDE (m) and the stand-still one-step ADE of ``windows`` (true history)."""
    with np.errstate(all="ignore"):
        pred = open_loop(model, windows)
        future = windows.future[:, :, :model.n_future]
        still = baseline_open_loop("stand still", windows, 1)
        return {"open_ade_m": ade(pred[:, :, :1], future[:, :, :1]),
                "open_fde_m": fde(pred, future, time_axis=2),
                "open_still_ade_m": ade(still, future[:, :, :1])}


def open_baselines(windows: Windows, runs: list, n_future: int) -> dict:
    """``{kind: {"open_ade_m", "open_fde_m"}}`` of every kinematic baseline on ``windows`` (made from ``runs``):
    one-step ADE and ``n_future``-th step FDE (m), from 2-pose histories (:func:`padded_history`)."""
    past = padded_history(runs, windows.run, windows.step, 2)
    future = windows.future[:, :, :n_future]
    out = {}
    for kind in BASELINES:
        pred = baseline_open_loop(kind, past, n_future)
        out[kind] = {"open_ade_m": ade(pred[:, :, :1], future[:, :, :1]), "open_fde_m": fde(pred, future, time_axis=2)}
    return out


def with_open_ratios(row: dict, base: Mapping[str, dict]) -> dict:
    """``row`` plus ``open_<stem>_ade_m`` (each baseline's one-step ADE, m) and ``open_ade_over_<stem>`` (the row's
    ``open_ade_m`` over it) for every baseline of ``base`` (:func:`open_baselines`)."""
    out = dict(row)
    for kind, b in base.items():
        stem = BASELINE_STEMS[kind]
        out[f"open_{stem}_ade_m"] = b["open_ade_m"]
        out[f"open_ade_over_{stem}"] = _ratio(row["open_ade_m"], b["open_ade_m"])
    return out


def _ratio(a: float, b: float) -> float:
    return a / b if b > 0 else math.inf if a > 0 else math.nan


#: closed-loop columns from :func:`reprolib.lane.metrics.closed_loop_metrics`, each ``closed_<key>``
SEPARATING = ("lateral_offset_m", "lateral_err_m", "off_track_share", "near_collision_pairs", "speed_err_mps",
              "phase_err_m", "abs_phase_err_m")


def closed_metrics(poses: np.ndarray, ref: dict, track: Track, dt: float = STEP_S) -> dict:
    """Closed-loop ADE, FDE (m), lane accuracy (the lane-keeping share), heading error (rad), finite share and the
    failure-separating metrics of :func:`reprolib.lane.metrics.closed_loop_metrics` (``closed_<key>``; speeds
    over ``dt`` s steps) over steps 1..H of poses ``(B, H+1, N, 3)``; ``curve`` the per-step mean displacement
    error (m), ``(H+1,)``."""
    p, t = poses[:, 1:], ref["poses"][:, 1:]
    with np.errstate(all="ignore"):
        err = np.hypot(poses[..., 0] - ref["poses"][..., 0], poses[..., 1] - ref["poses"][..., 1])
        out = {"closed_ade_m": ade(p, t), "closed_fde_m": fde(p, t), "closed_lane_acc": lane_accuracy(p, ref["lane"][:, 1:], track),
               "closed_heading_err_rad": heading_error(p, t),
               "closed_finite_share": float(np.mean(np.all(np.isfinite(p), axis=-1)))}
        out.update({f"closed_{k}": v for k, v in closed_loop_metrics(poses, ref["poses"], track, dt).items()})
        out["curve"] = err.mean(axis=(0, 2))
        return out


def model_closed_loop(model: Surrogate, ref: dict, horizon: int) -> np.ndarray:
    with np.errstate(all="ignore"):
        return closed_loop(model, ref["history"], horizon)


def simulator_reference(data: dict, params: LaneSurrogatesParams, shift_m: float = SIM_SHIFT_M,
                        progress: bool = False) -> dict:
    """The ground truth's own closed-loop sensitivity: every test scenario rebuilt from its file with all
    start positions moved ``shift_m`` (m) along the track and re-simulated for ``closed_loop_steps``
    steps from step 0, compared with the recorded run (:func:`closed_metrics`). A faithful surrogate
    cannot be expected to track the recorded run better than the simulator tracks itself."""
    import dataclasses

    poses, truth, lanes = [], [], []
    H = params.closed_loop_steps
    for run in tqdm(data["test"], desc="perturbed simulator", disable=not progress):
        if len(run["t"]) <= H:
            raise ValueError(f"closed_loop_steps={H} must be < the run length {len(run['t'])}")
        sc = scenario_from_dataset(run)
        moved = simulate(dataclasses.replace(sc, s=(sc.s + shift_m) % sc.track.perimeter), H + 1)
        poses.append(run_poses(moved))
        truth.append(run_poses(run)[:H + 1])
        lanes.append(np.asarray(run["lane"])[:H + 1].astype(np.int64))
    ref = {"poses": np.stack(truth), "lane": np.stack(lanes)}
    out = closed_metrics(np.stack(poses), ref, data["track"])
    out["shift_m"] = shift_m
    return out


def open_loop_verdict(open_ade_m: float, still_ade_m: float, max_ratio: float = OPEN_LOOP_MAX_SKILL) -> str:
    """``"~"`` (R2's "approximately right") if the one-step ADE <= ``max_ratio`` x the reference's (default: the
    stand-still predictor's and OPEN_LOOP_MAX_SKILL; the stricter rule passes constant velocity's ADE and
    OPEN_LOOP_MAX_OVER_CONSTANT_VELOCITY), else ``"no"`` (NaN fails)."""
    return "~" if open_ade_m <= max_ratio * still_ade_m else "no"


def closed_loop_verdict(lane_acc: float, ade_m: float) -> str:
    """``"yes"`` if lane accuracy >= CLOSED_LOOP_MIN_LANE_ACC and ADE <= CLOSED_LOOP_MAX_ADE_M (m), ``"~"`` if
    exactly one holds, ``"no"`` otherwise (NaN fails)."""
    ok = [bool(lane_acc >= CLOSED_LOOP_MIN_LANE_ACC), bool(ade_m <= CLOSED_LOOP_MAX_ADE_M)]
    return "yes" if all(ok) else "~" if any(ok) else "no"


def _inf(v: float) -> float:
    return v if math.isfinite(v) else math.inf


# -- cross-validation -------------------------------------------------------------------------------
def cv_folds(params: LaneSurrogatesParams, data: dict) -> list[list[int]]:
    """Scenario-level folds over the train + val scenarios: lists of indices into ``data["train"] + data["val"]``."""
    pool = len(data["train"]) + len(data["val"])
    k = min(params.cv_folds, pool)
    if k < 2:
        raise ValueError(f"cross-validation needs >= 2 train + val scenarios, got {pool}")
    order = np.random.default_rng(params.seed).permutation(pool)
    return [sorted(int(i) for i in part) for part in np.array_split(order, k)]


def cross_validate(params: LaneSurrogatesParams, data: dict, progress: bool = True) -> pd.DataFrame:
    """One row per (n_past, n_future, fold): open/closed-loop scores of ``cv_model`` on the held-out fold."""
    pool = data["train"] + data["val"]
    folds = cv_folds(params, data)
    n_max = max(params.cv_n_past)
    grid = [(n, m, f) for n in params.cv_n_past for m in params.cv_n_future for f in range(len(folds))]
    rows = []
    for n, m, f in tqdm(grid, desc=f"CV ({params.cv_model})", disable=not progress):
        held = [pool[i] for i in folds[f]]
        fit = [r for i, r in enumerate(pool) if i not in folds[f]]
        train_w = make_windows(fit, n, m, stride=params.train_stride)
        scaler = Scaler.fit(train_w)
        model = make_surrogate(params.cv_model, n, m, data["n_robots"], scaler=scaler, seed=params.seed)
        rec = train_surrogate(model, train_w, None, params.cv_epochs, params.lr, params.batch_size, params.seed)
        ref = scene_reference(held, n, params.cv_steps, params.closed_loop_starts, n_max, "cv_steps")
        closed = closed_metrics(model_closed_loop(model, ref, params.cv_steps), ref, data["track"])
        opened = open_metrics(model, make_windows(held, n, m))
        rows.append({"model": params.cv_model, "n_past": n, "n_future": m, "fold": f,
                     "held_out_scenarios": " ".join(str(_pool_ids(data)[i]) for i in folds[f]),
                     "open_ade_m": opened["open_ade_m"], "closed_ade_m": closed["closed_ade_m"],
                     "closed_lane_acc": closed["closed_lane_acc"], "train_s": rec.seconds})
    return pd.DataFrame(rows)


def _pool_ids(data: dict) -> list[int]:
    return data["ids"]["train"] + data["ids"]["val"]


def cv_summary(cv: pd.DataFrame) -> pd.DataFrame:
    """Mean (and std) over folds per (n, m), ranked by the choice rule (module docstring); ``chosen`` marks the winner."""
    g = cv.groupby(["n_past", "n_future"], sort=True)
    s = g.agg(open_ade_m=("open_ade_m", "mean"), closed_ade_m=("closed_ade_m", "mean"),
              closed_ade_std_m=("closed_ade_m", "std"), closed_lane_acc=("closed_lane_acc", "mean"),
              folds=("fold", "count")).reset_index()
    key = s.assign(_c=s["closed_ade_m"].map(_inf), _o=s["open_ade_m"].map(_inf))
    order = key.sort_values(["_c", "_o", "n_past", "n_future"], kind="stable").index
    s["rank"] = 0
    s.loc[order, "rank"] = np.arange(1, len(s) + 1)
    s["chosen"] = s["rank"] == 1
    return s


def chosen_nm(summary: pd.DataFrame) -> tuple[int, int]:
    row = summary[summary["chosen"]].iloc[0]
    return int(row["n_past"]), int(row["n_future"])


# -- training and evaluation ------------------------------------------------------------------------
def seeds_of(params: LaneSurrogatesParams, n: int | None = None) -> list[int]:
    return [params.seed + k for k in range(params.n_seeds if n is None else n)]


def evaluate(model: Surrogate, data: dict, params: LaneSurrogatesParams, test_windows: Windows,
             refs: dict, with_val: bool = True, open_base: Mapping[str, dict] | None = None) -> dict:
    """Open loop on the test windows (with the ratios to the baselines' ``open_base``, :func:`open_baselines`, when
    given), closed loop on the test (and, ``with_val``, the val) scenes; ``curve`` and the first scene's ``poses``
    of the test closed loop."""
    out = with_open_ratios(open_metrics(model, test_windows), open_base or {})
    for split in ("test", "val") if with_val else ("test",):
        poses = model_closed_loop(model, refs[split], params.closed_loop_steps)
        c = closed_metrics(poses, refs[split], data["track"])
        if split == "test":
            out["curve"], out["poses"] = c.pop("curve"), poses[0]
        else:
            c.pop("curve")
        out.update({(k if split == "test" else f"val_{k}"): v for k, v in c.items()})
    return out


def train_and_evaluate(params: LaneSurrogatesParams, data: dict, n_past: int, n_future: int,
                       progress: bool = True) -> dict:
    """Every model x seed trained and evaluated. Returns ``models[(name, seed)]``, ``records``, ``results``
    (dicts of metrics, ``curve`` and the first test scene's closed-loop ``poses``), ``scaler``, ``refs``,
    ``test_windows``, ``n_past``, ``n_future``."""
    train_w = make_windows(data["train"], n_past, n_future, stride=params.train_stride)
    val_w = make_windows(data["val"], n_past, n_future, stride=params.train_stride)
    test_w = make_windows(data["test"], n_past, n_future)
    scaler = Scaler.fit(train_w)
    refs = {s: scene_reference(data[s], n_past, params.closed_loop_steps, params.closed_loop_starts) for s in ("test", "val")}
    open_base = open_baselines(test_w, data["test"], n_future)
    models, records, results = {}, {}, {}
    jobs = [(name, seed) for name in SURROGATES for seed in seeds_of(params)]
    for name, seed in tqdm(jobs, desc="surrogates x seeds", disable=not progress):
        model = make_surrogate(name, n_past, n_future, data["n_robots"], scaler=scaler, seed=seed)
        records[(name, seed)] = train_surrogate(model, train_w, val_w, params.epochs, params.lr, params.batch_size, seed)
        models[(name, seed)] = model
        # the validation closed loop only serves to pick the fix's non-graph model
        results[(name, seed)] = evaluate(model, data, params, test_w, refs, with_val=name in NON_GRAPH,
                                         open_base=open_base)
    return {"models": models, "records": records, "results": results, "scaler": scaler, "refs": refs,
            "test_windows": test_w, "train_windows": train_w, "val_windows": val_w, "open_baselines": open_base,
            "n_past": n_past, "n_future": n_future}


OPEN_RATIO_COLUMNS = tuple(c for stem in BASELINE_STEMS.values() for c in (f"open_{stem}_ade_m", f"open_ade_over_{stem}"))
SEPARATING_COLUMNS = tuple(f"closed_{k}" for k in SEPARATING)
METRIC_COLUMNS = ("open_ade_m", "open_fde_m", "open_still_ade_m", *OPEN_RATIO_COLUMNS, "closed_ade_m", "closed_fde_m",
                  "closed_lane_acc", "closed_heading_err_rad", "closed_finite_share", *SEPARATING_COLUMNS,
                  "val_closed_ade_m", "val_closed_lane_acc")
#: summary columns that get a 95 % confidence half-width over seeds (``<column>_ci95``, :func:`summarise`)
CI_COLUMNS = ("closed_ade_m", "closed_lane_acc", *SEPARATING_COLUMNS)


def per_seed_table(study: dict, variant: str = "baseline") -> pd.DataFrame:
    """One row per (model, seed): the metrics of :func:`evaluate` and the training seconds."""
    rows = []
    for (name, seed), res in study["results"].items():
        rec = study["records"][(name, seed)]
        rows.append({"surrogate": name, "model": MODEL_KEYS[name], "variant": variant, "seed": seed,
                     **{k: res[k] for k in METRIC_COLUMNS if k in res}, "train_s": rec.seconds, "adam_steps": rec.steps,
                     "final_train_loss": rec.train_loss[-1], "final_val_loss": rec.val_loss[-1] if rec.val_loss else np.nan})
    return pd.DataFrame(rows)


def summarise(per_seed: pd.DataFrame) -> pd.DataFrame:
    """Mean over seeds per (surrogate, variant) with the verdicts, the std of the closed-loop ADE and training time,
    and for :data:`CI_COLUMNS` the half-width ``<column>_ci95`` of the Student-t 95 % confidence interval of the
    mean over seeds (NaN for one seed)."""
    import scipy.stats

    cols = [c for c in METRIC_COLUMNS + ("train_s",) if c in per_seed]
    g = per_seed.groupby(["surrogate", "variant"], sort=False)
    s = g[cols].mean().reset_index()
    s["closed_ade_std_m"] = g["closed_ade_m"].std().to_numpy()
    s["train_s_std"] = g["train_s"].std().to_numpy()
    s["n_seeds"] = g["seed"].count().to_numpy()
    n = s["n_seeds"].to_numpy(float)
    with np.errstate(all="ignore"):
        t95 = np.where(n > 1, scipy.stats.t.ppf(0.975, np.maximum(n - 1, 1)), np.nan)
        for c in CI_COLUMNS:
            if c in per_seed:
                s[f"{c}_ci95"] = t95 * g[c].std().to_numpy() / np.sqrt(n)
    s.insert(1, "model", s["surrogate"].map(MODEL_KEYS))
    s["open_verdict"] = [open_loop_verdict(a, b) for a, b in zip(s["open_ade_m"], s["open_still_ade_m"])]
    if "open_constant_velocity_ade_m" in s:
        s["open_verdict_vs_constant_velocity"] = [open_loop_verdict(a, b, OPEN_LOOP_MAX_OVER_CONSTANT_VELOCITY)
                                                  for a, b in zip(s["open_ade_m"], s["open_constant_velocity_ade_m"])]
    s["closed_verdict"] = [closed_loop_verdict(a, b) for a, b in zip(s["closed_lane_acc"], s["closed_ade_m"])]
    return s


SIMULATOR_ROW = "simulator re-run: starts moved 1 mm"


def baselines_table(data: dict, study: dict, params: LaneSurrogatesParams, sim_ref: dict | None = None
                    ) -> tuple[pd.DataFrame, dict]:
    """Open- and closed-loop metrics of the kinematic baselines (:mod:`reprolib.lane.baselines`, rows ``"baseline:
    <kind>"``) on the test windows and scenes, from 2-pose histories at the same starts (:func:`padded_history`),
    the recorded ground truth (its own lateral offset and near collisions), and the perturbed simulator
    (:func:`simulator_reference`, from step 0 of the test scenarios) when given; with the curves of the baselines
    and the simulator."""
    rows, curves = [], {}
    ref = study["refs"]["test"]
    n_runs, k = len(data["test"]), len(ref["starts"])        # scene b: start b % k of test run b // k
    history = padded_history(data["test"], np.repeat(np.arange(n_runs), k), np.tile(ref["starts"], n_runs), 2)
    for kind in BASELINES:
        c = closed_metrics(baseline_closed_loop(kind, history, params.closed_loop_steps), ref, data["track"])
        curves[kind] = c.pop("curve")
        row = {"model": f"baseline: {kind}", "variant": "extrapolation", **study["open_baselines"][kind]}
        rows.append({**with_open_ratios(row, study["open_baselines"]), **c})
    truth = closed_metrics(ref["poses"], ref, data["track"])
    truth.pop("curve")
    rows.append({"model": GROUND_TRUTH_ROW, "variant": "reference", **truth})
    if sim_ref is not None:
        c = {k: v for k, v in sim_ref.items() if k not in ("curve", "shift_m")}
        curves[SIMULATOR_ROW] = sim_ref["curve"]
        rows.append({"model": SIMULATOR_ROW, "variant": "reference", **c})
    df = pd.DataFrame(rows)
    df["open_verdict"] = [open_loop_verdict(a, b) if np.isfinite(a) else np.nan
                          for a, b in zip(df["open_ade_m"], df["open_stand_still_ade_m"])]
    df["open_verdict_vs_constant_velocity"] = [
        open_loop_verdict(a, b, OPEN_LOOP_MAX_OVER_CONSTANT_VELOCITY) if np.isfinite(a) else np.nan
        for a, b in zip(df["open_ade_m"], df["open_constant_velocity_ade_m"])]
    df["closed_verdict"] = [closed_loop_verdict(a, b) for a, b in zip(df["closed_lane_acc"], df["closed_ade_m"])]
    return df, curves


OPEN_LOOP_COLUMNS = ["model", "variant", "n_seeds", "open_ade_m", "open_fde_m", *OPEN_RATIO_COLUMNS, "open_verdict",
                     "open_verdict_vs_constant_velocity"]
CLOSED_LOOP_COLUMNS = ["model", "variant", "n_seeds", "open_ade_m", "closed_ade_m", "closed_ade_std_m", "closed_ade_m_ci95",
                       "closed_fde_m", "closed_lane_acc", "closed_lane_acc_ci95", "closed_heading_err_rad",
                       "closed_finite_share", *[c for s in SEPARATING_COLUMNS for c in (s, f"{s}_ci95")],
                       "open_verdict", "open_verdict_vs_constant_velocity", "closed_verdict"]


def open_loop_table(summary: pd.DataFrame, baselines: pd.DataFrame) -> pd.DataFrame:
    """The models (means over seeds) and the kinematic baselines on the test windows: one-step ADE, m-th step FDE
    (m), each baseline's one-step ADE and the row's ADE over it, the two open-loop verdicts."""
    base = baselines[baselines["variant"] == "extrapolation"]
    return pd.concat([summary.reindex(columns=OPEN_LOOP_COLUMNS), base.reindex(columns=OPEN_LOOP_COLUMNS)],
                     ignore_index=True)


def closed_loop_table(summary: pd.DataFrame, baselines: pd.DataFrame) -> pd.DataFrame:
    """The models (means over seeds, 95 % half-widths ``_ci95`` over seeds) and the baselines and references of
    :func:`baselines_table` closed loop: ADE, FDE (m), lane accuracy, heading error (rad), finite share, the
    failure-separating metrics (:data:`SEPARATING_COLUMNS`) and the verdicts."""
    cols = CLOSED_LOOP_COLUMNS
    return pd.concat([summary.reindex(columns=cols), baselines.reindex(columns=cols)], ignore_index=True)


def mean_curves(results: dict) -> dict:
    """Per surrogate name: the per-step closed-loop error (m) averaged over seeds."""
    names = sorted({n for n, _ in results}, key=list(SURROGATES).index)
    return {n: np.mean([r["curve"] for (m, _), r in results.items() if m == n], axis=0) for n in names}


#: column stems of the curves that are not surrogates (:func:`error_growth_table`)
CURVE_COLUMNS = {**BASELINE_STEMS, SIMULATOR_ROW: "simulator_perturbed"}
#: legend labels of curves whose name is terse (:func:`plot_error_growth`)
CURVE_LABELS = {"constant turn rate": "constant speed + turn rate (CTRV)"}


def error_growth_table(curves: Mapping[str, np.ndarray], dt: float) -> pd.DataFrame:
    """The curves of :func:`plot_error_growth` as drawn, one wide table (for DVC plots): ``t_s`` (s since the
    closed-loop start, steps 1..H of ``dt`` s) and one ``<curve>_ade_m`` column (mean position error, m) per curve."""
    n = len(next(iter(curves.values())))
    table = {"t_s": (np.arange(n) * dt)[1:]}
    table.update({f"{CURVE_COLUMNS.get(name, name)}_ade_m": np.asarray(c)[1:] for name, c in curves.items()})
    return pd.DataFrame(table)


# -- the fix ----------------------------------------------------------------------------------------
def best_non_graph(summary: pd.DataFrame) -> str:
    """The non-graph surrogate with the smallest mean validation closed-loop ADE (then highest lane accuracy)."""
    s = summary[(summary["variant"] == "baseline") & summary["surrogate"].isin(NON_GRAPH)].copy()
    s["_ade"] = s["val_closed_ade_m"].map(_inf)
    s["_acc"] = -s["val_closed_lane_acc"].fillna(-1)
    return str(s.sort_values(["_ade", "_acc"], kind="stable").iloc[0]["surrogate"])


def fix_study(params: LaneSurrogatesParams, data: dict, study: dict, summary: pd.DataFrame,
              progress: bool = True) -> dict:
    """Retrain the best non-graph model and the GAT with the fix (module docstring, step 6) and evaluate them."""
    names = [best_non_graph(summary), "gat"]
    n, m, k = study["n_past"], study["n_future"], params.fix_rollout_steps
    train_w = make_windows(data["train"], n, m + k - 1, stride=params.train_stride)
    models, records, results = {}, {}, {}
    jobs = [(name, seed) for name in names for seed in seeds_of(params, params.fix_n_seeds)]
    for name, seed in tqdm(jobs, desc="fix: noise + rollout loss", disable=not progress):
        model = make_surrogate(name, n, m, data["n_robots"], scaler=study["scaler"], seed=seed)
        records[(name, seed)] = train_surrogate(model, train_w, study["val_windows"], params.epochs, params.lr,
                                                params.batch_size, seed, noise_std=params.fix_noise_std,
                                                rollout_steps=k)
        models[(name, seed)] = model
        results[(name, seed)] = evaluate(model, data, params, study["test_windows"], study["refs"], with_val=False,
                                         open_base=study.get("open_baselines"))
    return {"names": names, "models": models, "records": records, "results": results, "n_past": n, "n_future": m}


def fix_table(summary: pd.DataFrame, fix_summary: pd.DataFrame, params: LaneSurrogatesParams) -> pd.DataFrame:
    """Baseline against fixed model, per model retrained: test closed-loop metrics, verdicts and training time."""
    names = list(fix_summary["surrogate"])
    base = summary[summary["surrogate"].isin(names)].assign(noise_std=0.0, rollout_steps=1)
    fixed = fix_summary.assign(noise_std=params.fix_noise_std, rollout_steps=params.fix_rollout_steps)
    cols = ["model", "variant", "noise_std", "rollout_steps", "n_seeds", "open_ade_m", "closed_ade_m", "closed_fde_m",
            "closed_lane_acc", "closed_heading_err_rad", "closed_finite_share", "closed_verdict", "train_s"]
    out = pd.concat([base[cols], fixed[cols]], ignore_index=True)
    out["_o"] = out["model"].map({MODEL_KEYS[n]: i for i, n in enumerate(names)})
    return out.sort_values(["_o", "variant"], kind="stable").drop(columns="_o").reset_index(drop=True)


# -- timing -----------------------------------------------------------------------------------------
def timing(models: Mapping[str, Surrogate], n_steps: int, n_scenes: int, seed: int = 0, repeats: int = 1,
           progress: bool = False) -> pd.DataFrame:
    """Wall seconds of the PyBullet simulator running a ``n_steps``-step scenario (``LaneScenario.from_seed(seed)``,
    the models' robot count; control loop only, world building excluded) against each surrogate's closed loop of
    ``n_steps`` steps from histories of that run: one scenario and ``n_scenes`` scenes at once. Best of ``repeats``
    each, one torch thread. Rows: the simulator (``model`` "WeBots", our PyBullet stand-in), then the models in order.

    Columns: ``single_s``, ``single_graph_s`` (GNN graph building, 0 for the others), ``batched_s`` (all scenes),
    ``batched_graph_s``, ``batched_source`` ("measured"; the simulator runs no batch, its ``batched_s`` is
    computed as ``single_s`` x scenes), ``batched_per_scene_s``, ``speedup_single`` / ``speedup_batched`` (simulator seconds per
    scenario over the surrogate's), ``graph_share_single`` (graph over total seconds), ``ms_per_step_single``,
    ``single_forward_s`` / ``forward_share_single`` (bare forward passes alone, the rest of a closed loop being the
    toolkit's per-step features, scaling and feedback)."""
    for label, v in (("n_steps", n_steps), ("n_scenes", n_scenes), ("repeats", repeats)):
        if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1):
            raise ValueError(f"{label} must be an integer >= 1, got {v!r}")
    if not models:
        raise ValueError("no models to time")
    robots = {m.n_robots for m in models.values()}
    if len(robots) != 1:
        raise ValueError(f"the models expect different robot counts {sorted(robots)}")
    n_past = max(m.n_past for m in models.values())
    if n_steps < n_past:
        raise ValueError(f"n_steps must be >= the largest n_past {n_past}, got {n_steps}")
    scenario = LaneScenario.from_seed(seed, n_robots=robots.pop())
    sim_s, run = math.inf, None
    for _ in range(repeats):
        result = simulate(scenario, int(n_steps), progress=progress)
        if result["wall_time"] < sim_s:
            sim_s, run = result["wall_time"], result
    poses = run_poses(run)
    starts = np.linspace(n_past - 1, len(poses) - 1, n_scenes).round().astype(np.int64)
    rows = [{"model": SIMULATOR_KEY, "surrogate": "simulator (PyBullet)", "steps": int(n_steps), "scenes": int(n_scenes),
             "single_s": sim_s, "single_graph_s": 0.0, "batched_s": sim_s * n_scenes, "batched_graph_s": 0.0,
             "batched_source": "computed: single_s x scenes (not run)", "single_forward_s": np.nan}]
    with seeded_torch(seed, 1):
        for name, model in tqdm(models.items(), desc="timing surrogates", disable=not progress):
            hist = np.stack([poses[s - model.n_past + 1:s + 1].transpose(1, 0, 2) for s in starts])
            best = {}
            for scenes, key in ((hist[:1], "single"), (hist, "batched")):
                for _ in range(repeats):
                    with np.errstate(all="ignore"), torch.inference_mode():
                        _, t = time_closed_loop(model, scenes, int(n_steps))
                    if t["seconds"] < best.get(key, {"seconds": math.inf})["seconds"]:
                        best[key] = t
            forward_s = min(_forward_seconds(model, hist[:1], int(n_steps)) for _ in range(repeats))
            rows.append({"model": MODEL_KEYS.get(name, name), "surrogate": name, "steps": int(n_steps),
                         "scenes": int(n_scenes), "single_s": best["single"]["seconds"],
                         "single_graph_s": best["single"]["graph_seconds"], "batched_s": best["batched"]["seconds"],
                         "batched_graph_s": best["batched"]["graph_seconds"], "batched_source": "measured",
                         "single_forward_s": forward_s})
    df = pd.DataFrame(rows)
    df["batched_per_scene_s"] = df["batched_s"] / df["scenes"]
    df["speedup_single"] = sim_s / df["single_s"]
    df["speedup_batched"] = sim_s / df["batched_per_scene_s"]
    df["graph_share_single"] = df["single_graph_s"] / df["single_s"]
    df["graph_share_batched"] = df["batched_graph_s"] / df["batched_s"]
    df["ms_per_step_single"] = 1e3 * df["single_s"] / df["steps"]
    df["forward_share_single"] = df["single_forward_s"] / df["single_s"]
    return df


def _forward_seconds(model: Surrogate, history: np.ndarray, n_steps: int) -> float:
    """Seconds of ``n_steps`` bare forward passes (GNN graph building included) on one fixed scaled history: the
    network's share of a closed loop, without the feature, scaling and feedback steps around it."""
    from ..lane.windows import pose_features

    x = torch.as_tensor(model.scaler.transform_history(pose_features(history)), dtype=model.dtype)
    model.eval()
    with torch.inference_mode():
        t0 = time.perf_counter()
        for _ in range(n_steps):
            model(x)
        return time.perf_counter() - t0


#: the benchmark's goals (issue): speed-up >= goal, or for ``gnn_over_mlp`` a time ratio <= goal
SPEED_GOALS = {**{f"speedup_single_{n}": 50.0 for n in NON_GRAPH}, **{f"speedup_single_{n}": 10.0 for n in GRAPH},
               **{f"speedup_batched_{n}": 500.0 for n in SURROGATES}, **{f"gnn_over_mlp_{n}": 3.0 for n in GRAPH}}


def speed_goals(times: pd.DataFrame) -> dict:
    """Each goal of :data:`SPEED_GOALS` measured in ``times`` (:func:`timing`): ``{goal: {"value", "goal",
    "fraction" (value / goal, or goal / value for time ratios; >= 1 means met), "met"}}``."""
    t = times.set_index("surrogate")
    out = {}
    for key, goal in SPEED_GOALS.items():
        name = key.rsplit("_", 1)[1]
        if name not in t.index or (key.startswith("gnn_over_mlp") and "mlp" not in t.index):
            continue
        if key.startswith("gnn_over_mlp"):
            value = float(t.loc[name, "single_s"] / t.loc["mlp", "single_s"])
            fraction = goal / value
        else:
            value = float(t.loc[name, key.rsplit("_", 1)[0]])
            fraction = value / goal
        out[key] = {"value": value, "goal": goal, "fraction": fraction, "met": bool(fraction >= 1.0)}
    return out


# -- saved models -----------------------------------------------------------------------------------
def save_models(models: Mapping[str, Surrogate], root: Path | str, run=None, **extra) -> list[Path]:
    """``<root>/data/r2/surrogates/<name>.pt``: weights, sizes and scaler bounds (torch.save, atomic)."""
    paths = []
    for name, model in models.items():
        path = Path(root) / SURROGATE_DIR / f"{name}.pt"
        record = {"name": type(model).__name__, "surrogate": name.split("_")[0], "n_past": model.n_past,
                  "n_future": model.n_future, "n_robots": model.n_robots,
                  "scaler": {k: list(getattr(model.scaler, k)) for k in ("in_lo", "in_hi", "out_lo", "out_hi")},
                  "state_dict": model.state_dict()}
        with atomic_path(path) as tmp:
            torch.save(record, tmp)
        if run is not None:
            run.stamp(path, surrogate=name, n_past=model.n_past, n_future=model.n_future, **extra)
        paths.append(path)
    return paths


def load_models(root: Path | str, names=SURROGATES) -> dict[str, Surrogate]:
    """The surrogates saved by :func:`save_models` (FileNotFoundError naming the stage if missing)."""
    out = {}
    for name in names:
        path = Path(root) / SURROGATE_DIR / f"{name}.pt"
        if not path.exists():
            raise FileNotFoundError(f"{path} is missing: run the r2_20_lane_surrogates stage "
                                    f"(notebooks/r2/20_lane_surrogates.ipynb) with output_root={str(root)!r} first")
        rec = torch.load(path, weights_only=True)
        model = make_surrogate(rec["surrogate"], rec["n_past"], rec["n_future"], rec["n_robots"],
                               scaler=Scaler(**rec["scaler"]))
        model.load_state_dict(rec["state_dict"])
        out[name] = model.eval()
    return out


# -- Table 6.1 and metrics --------------------------------------------------------------------------
def table_6_1(summary: pd.DataFrame, times: pd.DataFrame, sim_ref: dict) -> pd.DataFrame:
    """Table 6.1 rows ``WeBots`` (our PyBullet simulator), MLP, CNN, LSTM, GNN: GCN, GNN: GAT: the paper's columns
    ``open_loop`` (our verdict against constant velocity; the laxer one against standing still is
    ``open_loop_vs_stand_still``), ``closed_loop`` (our verdicts; the simulator's closed loop is the verdict on its perturbed
    re-run, :func:`simulator_reference`, its open loop the "reference"), ``training_time_min`` (mean over seeds),
    ``simulation_time_s`` (one scenario of ``times``' steps) and our extras."""
    base = summary[summary["variant"] == "baseline"].set_index("surrogate")
    t = times.set_index("model")
    sim = t.loc[SIMULATOR_KEY]
    rows = [{"model": SIMULATOR_KEY, "open_loop": "reference",
             "closed_loop": closed_loop_verdict(sim_ref["closed_lane_acc"], sim_ref["closed_ade_m"]),
             "training_time_min": np.nan, "simulation_time_s": sim["single_s"], "closed_ade_m": sim_ref["closed_ade_m"],
             "closed_fde_m": sim_ref["closed_fde_m"], "closed_lane_acc": sim_ref["closed_lane_acc"],
             "closed_heading_err_rad": sim_ref["closed_heading_err_rad"], "batched_per_scene_s": sim["batched_per_scene_s"],
             "speedup_single": 1.0, "speedup_batched": 1.0, "graph_s": 0.0, "graph_share": 0.0, "timed_steps": int(sim["steps"])}]
    for name in SURROGATES:
        b, tm = base.loc[name], t.loc[MODEL_KEYS[name]]
        rows.append({"model": MODEL_KEYS[name], "open_loop": b["open_verdict_vs_constant_velocity"],
                     "open_loop_vs_stand_still": b["open_verdict"], "closed_loop": b["closed_verdict"],
                     "training_time_min": b["train_s"] / 60.0, "simulation_time_s": tm["single_s"],
                     "open_ade_m": b["open_ade_m"], "open_fde_m": b["open_fde_m"], "closed_ade_m": b["closed_ade_m"],
                     "closed_fde_m": b["closed_fde_m"], "closed_lane_acc": b["closed_lane_acc"],
                     "closed_heading_err_rad": b["closed_heading_err_rad"], "n_seeds": int(b["n_seeds"]),
                     "batched_per_scene_s": tm["batched_per_scene_s"], "speedup_single": tm["speedup_single"],
                     "speedup_batched": tm["speedup_batched"], "graph_s": tm["single_graph_s"],
                     "graph_share": tm["graph_share_single"], "timed_steps": int(tm["steps"])})
    cols = ["model", "open_loop", "closed_loop", "training_time_min", "simulation_time_s", "open_loop_vs_stand_still",
            "open_ade_m", "open_fde_m",
            "closed_ade_m", "closed_fde_m", "closed_lane_acc", "closed_heading_err_rad", "n_seeds", "batched_per_scene_s",
            "speedup_single", "speedup_batched", "graph_s", "graph_share", "timed_steps"]
    return pd.DataFrame(rows)[cols]


def metrics(params: LaneSurrogatesParams, summary: pd.DataFrame, fix_summary: pd.DataFrame, cv_sum: pd.DataFrame,
            baselines: pd.DataFrame, fix_names: list[str], sim_ref: dict) -> dict:
    """Result numbers (names used by data/claims/registry.csv; the wall-clock ones are :func:`timing_metrics`'s);
    verdicts as 0/1 flags. ``rl_il_open_loop_compared`` is 0: R2's comparison with RL / imitation learning
    (chapter 6) is not part of this stage."""
    b = summary[summary["variant"] == "baseline"].set_index("surrogate")
    n, mm = chosen_nm(cv_sum)
    m: dict = {"chosen_n_past": n, "chosen_n_future": mm, "cv_grid_points": len(cv_sum),
               "timed_steps": params.timing_steps, "timed_scenes": params.timing_scenes,
               "closed_loop_max_ade_bound_m": CLOSED_LOOP_MAX_ADE_M, "closed_loop_min_lane_acc": CLOSED_LOOP_MIN_LANE_ACC,
               "closed_loop_steps": params.closed_loop_steps, "closed_loop_seconds": params.closed_loop_steps * STEP_S,
               "n_seeds": params.n_seeds, "epochs": params.epochs, "rl_il_open_loop_compared": 0}
    for name in SURROGATES:
        r = b.loc[name]
        m.update({f"{name}_open_ade_m": r["open_ade_m"], f"{name}_open_fde_m": r["open_fde_m"],
                  f"{name}_open_still_ade_m": r["open_still_ade_m"],
                  f"{name}_closed_ade_m": r["closed_ade_m"], f"{name}_closed_fde_m": r["closed_fde_m"],
                  f"{name}_closed_lane_acc": r["closed_lane_acc"], f"{name}_closed_heading_err_rad": r["closed_heading_err_rad"],
                  f"{name}_closed_finite_share": r["closed_finite_share"],
                  f"{name}_closed_over_open_ade": r["closed_ade_m"] / r["open_ade_m"],
                  f"{name}_open_ok": int(r["open_verdict"] == "~"), f"{name}_faithful": int(r["closed_verdict"] == "yes")})
        for stem in BASELINE_STEMS.values():
            m[f"{name}_open_ade_over_{stem}"] = r[f"open_ade_over_{stem}"]
        m[f"{name}_open_ok_vs_constant_velocity"] = int(r["open_verdict_vs_constant_velocity"] == "~")
        m.update({f"{name}_{c}": r[c] for c in SEPARATING_COLUMNS})
    m["n_open_ok"] = sum(m[f"{n}_open_ok"] for n in SURROGATES)
    m["n_open_ok_vs_constant_velocity"] = sum(m[f"{n}_open_ok_vs_constant_velocity"] for n in SURROGATES)
    for stem in BASELINE_STEMS.values():
        m[f"min_open_ade_over_{stem}"] = min(m[f"{n}_open_ade_over_{stem}"] for n in SURROGATES)
    m["max_open_ade_over_constant_velocity"] = max(m[f"{n}_open_ade_over_constant_velocity"] for n in SURROGATES)
    m["n_closed_faithful"] = sum(m[f"{n}_faithful"] for n in SURROGATES)
    m["min_closed_over_open_ade"] = min(m[f"{n}_closed_over_open_ade"] for n in SURROGATES)
    m["max_closed_lane_acc"] = max(m[f"{n}_closed_lane_acc"] for n in SURROGATES)
    m["min_closed_ade_m"] = min(m[f"{n}_closed_ade_m"] for n in SURROGATES)
    m["gat_minus_gcn_closed_ade_m"] = m["gat_closed_ade_m"] - m["gcn_closed_ade_m"]
    m["gat_minus_gcn_closed_lane_acc"] = m["gat_closed_lane_acc"] - m["gcn_closed_lane_acc"]
    bl = baselines.set_index("model")
    for kind, key in BASELINE_STEMS.items():
        r = bl.loc[f"baseline: {kind}"]
        m[f"{key}_open_ade_m"] = r["open_ade_m"]
        m.update({f"{key}_{c}": r[c] for c in ("closed_ade_m", "closed_lane_acc", *SEPARATING_COLUMNS)})
        m[f"min_closed_ade_over_{key}"] = _ratio(m["min_closed_ade_m"], m[f"{key}_closed_ade_m"])
    m["best_baseline_closed_ade_m"] = min(m[f"{k}_closed_ade_m"] for k in BASELINE_STEMS.values())
    m["max_baseline_closed_lane_acc"] = max(m[f"{k}_closed_lane_acc"] for k in BASELINE_STEMS.values())
    m["min_closed_ade_over_best_baseline"] = _ratio(m["min_closed_ade_m"], m["best_baseline_closed_ade_m"])
    m["n_closed_ade_beats_best_baseline"] = sum(int(m[f"{n}_closed_ade_m"] < m["best_baseline_closed_ade_m"])
                                                for n in SURROGATES)
    m["min_closed_lateral_offset_m"] = min(m[f"{n}_closed_lateral_offset_m"] for n in SURROGATES)
    m["min_closed_abs_phase_err_m"] = min(m[f"{n}_closed_abs_phase_err_m"] for n in SURROGATES)
    m["truth_closed_lateral_offset_m"] = bl.loc[GROUND_TRUTH_ROW, "closed_lateral_offset_m"]
    m["truth_closed_near_collision_pairs"] = bl.loc[GROUND_TRUTH_ROW, "closed_near_collision_pairs"]
    m["simulator_perturbed_closed_ade_m"] = sim_ref["closed_ade_m"]
    m["simulator_perturbed_closed_lane_acc"] = sim_ref["closed_lane_acc"]
    m["simulator_faithful"] = int(closed_loop_verdict(sim_ref["closed_lane_acc"], sim_ref["closed_ade_m"]) == "yes")
    m["min_closed_ade_over_simulator"] = m["min_closed_ade_m"] / sim_ref["closed_ade_m"] if sim_ref["closed_ade_m"] > 0 else math.inf
    f = fix_summary.set_index("surrogate")
    m["fix_non_graph_model"] = fix_names[0]
    for name in fix_names:
        tag = "non_graph" if name in NON_GRAPH else name
        r = f.loc[name]
        m.update({f"fix_{tag}_closed_ade_m": r["closed_ade_m"], f"fix_{tag}_closed_lane_acc": r["closed_lane_acc"],
                  f"fix_{tag}_faithful": int(r["closed_verdict"] == "yes"),
                  f"fix_{tag}_base_closed_ade_m": b.loc[name, "closed_ade_m"],
                  f"fix_{tag}_base_closed_lane_acc": b.loc[name, "closed_lane_acc"],
                  f"fix_{tag}_closed_ade_ratio": r["closed_ade_m"] / b.loc[name, "closed_ade_m"]})
    m["fix_closed_lane_acc"] = max(f["closed_lane_acc"])
    m["fix_closed_ade_m"] = min(f["closed_ade_m"].map(_inf))
    m["fix_n_faithful"] = int((f["closed_verdict"] == "yes").sum())
    m["fix_improves_closed_ade"] = int(all(f.loc[n, "closed_ade_m"] < b.loc[n, "closed_ade_m"] for n in fix_names))
    # named after the registry's metrics (R2-11, 12)
    m["closed_loop_error_growth_mlp_cnn_lstm"] = min(m[f"{n}_closed_over_open_ade"] for n in NON_GRAPH)
    m["closed_loop_error_gat"] = m["gat_closed_ade_m"]
    m["closed_loop_ok_surrogates"] = m["n_closed_faithful"]
    return _plain(m)


def timing_metrics(summary: pd.DataFrame, times: pd.DataFrame) -> dict:
    """Wall-clock numbers for ``Run.timings`` (names used by data/claims/registry.csv): training seconds and minutes
    (mean over seeds), the simulator's and each surrogate's seconds per ``timing_steps`` scenario alone and batched,
    speed-ups (simulator s over surrogate s) and GNN graph-building seconds and shares, from :func:`timing`."""
    b = summary[summary["variant"] == "baseline"].set_index("surrogate")
    t = times.set_index("surrogate")
    m: dict = {"simulator_s_single": times.iloc[0]["single_s"]}
    for name in SURROGATES:
        r = t.loc[name]
        m.update({f"{name}_train_s": b.loc[name, "train_s"], f"{name}_train_min": b.loc[name, "train_s"] / 60.0,
                  f"{name}_sim_s_single": r["single_s"], f"{name}_sim_s_batched_per_scene": r["batched_per_scene_s"],
                  f"{name}_speedup_single": r["speedup_single"], f"{name}_speedup_batched": r["speedup_batched"],
                  f"{name}_graph_s_single": r["single_graph_s"], f"{name}_graph_share": r["graph_share_single"]})
    m["gnn_graph_share"] = float(np.mean([m[f"{n}_graph_share"] for n in GRAPH]))
    m["gnn_graph_share_min"] = min(m[f"{n}_graph_share"] for n in GRAPH)
    m["min_speedup_single_non_graph"] = min(m[f"{n}_speedup_single"] for n in NON_GRAPH)
    m["min_speedup_single_gnn"] = min(m[f"{n}_speedup_single"] for n in GRAPH)
    m["min_speedup_single"] = min(m[f"{n}_speedup_single"] for n in SURROGATES)
    m["max_speedup_single"] = max(m[f"{n}_speedup_single"] for n in SURROGATES)
    m["min_speedup_batched"] = min(m[f"{n}_speedup_batched"] for n in SURROGATES)
    m["gnn_over_mlp_time_max"] = max(m[f"{n}_sim_s_single"] for n in GRAPH) / m["mlp_sim_s_single"]
    # named after the registry's metrics (R2-10, 14, 28)
    m["train_time_s_mlp"] = m["mlp_train_s"]
    m["train_time_min_surrogates_max"] = max(m[f"{n}_train_min"] for n in SURROGATES)
    m["sim_time_s_surrogates_max"] = max(m[f"{n}_sim_s_single"] for n in SURROGATES)
    m["sim_time_s_gnn_with_graph_updates"] = max(m[f"{n}_sim_s_single"] for n in GRAPH)
    return _plain(m)


def _plain(m: dict) -> dict:
    """JSON-ready values: strings kept, integers and flags as int, the rest as float."""
    return {k: v if isinstance(v, str) else int(v) if isinstance(v, (bool, np.bool_, int, np.integer)) else float(v)
            for k, v in m.items()}


# -- figures ----------------------------------------------------------------------------------------
def plot_cv(axes, summary: pd.DataFrame, model: str):
    """Heatmaps over (n, m) of the CV closed-loop ADE and the one-step open-loop ADE (m); the chosen cell boxed."""
    from matplotlib.patches import Rectangle

    ns, ms = sorted(summary["n_past"].unique()), sorted(summary["n_future"].unique())
    chosen = chosen_nm(summary)
    for ax, col, title in zip(axes, ("closed_ade_m", "open_ade_m"), ("closed-loop ADE (m)", "one-step open-loop ADE (m)")):
        grid = summary.pivot(index="n_past", columns="n_future", values=col).reindex(index=ns, columns=ms).to_numpy(float)
        shown = np.where(np.isfinite(grid), grid, np.nan)
        im = ax.imshow(shown, origin="lower", cmap="viridis", aspect="auto")
        for i in range(len(ns)):
            for j in range(len(ms)):
                ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize=7, color="w")
        ci, cj = ns.index(chosen[0]), ms.index(chosen[1])
        ax.add_patch(Rectangle((cj - 0.5, ci - 0.5), 1, 1, fill=False, ec="red", lw=2))
        ax.set_xticks(range(len(ms)), ms)
        ax.set_yticks(range(len(ns)), ns)
        ax.set_xlabel("m (future deltas predicted)")
        ax.set_ylabel("n (past poses in)")
        ax.set_title(f"{model.upper()}: {title}", fontsize=10)
        ax.figure.colorbar(im, ax=ax, label=title)
    return axes


def plot_training(axes, records: Mapping[tuple, TrainingRecord]):
    """Training (solid) and validation (dashed) loss per epoch of every surrogate's first seed (scaled-target MSE)."""
    ax_models = {}
    for (name, seed), rec in records.items():
        if name in ax_models:
            continue
        ax_models[name] = rec
        ep = np.arange(1, len(rec.train_loss) + 1)
        axes.plot(ep, rec.train_loss, color=COLORS[name], label=f"{MODEL_KEYS[name]} train (seed {seed})")
        if rec.val_loss:
            axes.plot(ep, rec.val_loss, color=COLORS[name], ls="--", label=f"{MODEL_KEYS[name]} val")
    return _log_axes(axes, "epoch", "MSE of min-max scaled deltas (dimensionless)", ncol=2)


def plot_open_loop(axes, model: Surrogate, run: dict, track: Track, start: int, length: int, robots=(0, 1, 2),
                   title: str = ""):
    """Top: one-step predictions from the true history (dots) over the true paths (lines) of a few robots; bottom:
    their one-step position error (mm) against time (s)."""
    ax, ax_err = axes
    w = make_windows(run, model.n_past, model.n_future)
    sel = np.flatnonzero((w.step >= start) & (w.step < start + length))
    with np.errstate(all="ignore"):
        pred = open_loop(model, w.subset(sel))[:, :, 0]
    truth = run_poses(run)
    nxt = truth[w.step[sel] + 1]
    t = (w.step[sel] + 1) * float(run["control_dt"])
    draw_track(ax, track)
    for k, i in enumerate(robots):
        c = f"C{k}"
        ax.plot(truth[start:start + length + 1, i, 0], truth[start:start + length + 1, i, 1], color=c, lw=1.5,
                label="ground truth" if k == 0 else None)
        ax.plot(pred[:, i, 0], pred[:, i, 1], ".", color=c, ms=2.5, label="one-step prediction" if k == 0 else None)
        ax_err.plot(t, 1e3 * np.hypot(*(pred[:, i, :2] - nxt[:, i, :2]).T), color=c, lw=1, label=f"robot {i}")
    _frame(ax, track, title)
    ax_err.set_xlabel("time (s)")
    ax_err.set_ylabel("one-step position error (mm)")
    ax_err.grid(alpha=0.3)
    ax_err.legend(fontsize=7)
    return axes


def plot_closed_loop(axes, pred_poses: np.ndarray, true_poses: np.ndarray, track: Track, dt: float, robots=(0, 1, 2),
                     title: str = ""):
    """Top: closed-loop paths (dashed) against the ground truth (solid) of a few robots from one start (circle);
    bottom: their position error (m, log scale) against time since the start (s)."""
    ax, ax_err = axes
    draw_track(ax, track)
    t = np.arange(len(true_poses)) * dt
    for k, i in enumerate(robots):
        c = f"C{k}"
        ax.plot(true_poses[:, i, 0], true_poses[:, i, 1], color=c, lw=1.5, label="ground truth" if k == 0 else None)
        ax.plot(pred_poses[:, i, 0], pred_poses[:, i, 1], "--", color=c, lw=1.2, label="closed loop" if k == 0 else None)
        ax.plot(true_poses[0, i, 0], true_poses[0, i, 1], "o", color=c, ms=5)
        with np.errstate(all="ignore"):
            err = np.hypot(*(pred_poses[1:, i, :2] - true_poses[1:, i, :2]).T)
        ax_err.plot(t[1:], err, color=c, lw=1, label=f"robot {i}")
    ax_err.axhline(CLOSED_LOOP_MAX_ADE_M, color="k", lw=0.8, ls=":", label="one lane width")
    _log_axes(ax_err, "time since the start (s)", "position error (m)")
    _frame(ax, track, title)
    return axes


def _log_axes(ax, xlabel: str, ylabel: str, ncol: int = 1):
    """Log y axis, labels, grid and a small legend: the style of every error/loss panel here."""
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, ncol=ncol)
    return ax


def _frame(ax, track: Track, title: str):
    x0, x1, y0, y1 = track.bounds()
    pad = 0.4
    ax.set_xlim(x0 - pad, x1 + pad)
    ax.set_ylim(y0 - pad, y1 + pad)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="center")


def plot_error_growth(ax, curves: Mapping[str, np.ndarray], dt: float, styles: Mapping[str, str] | None = None,
                      labels: Mapping[str, str] | None = None):
    """Mean closed-loop position error (m) against time since the start (s), log scale."""
    styles, labels = styles or {}, {**CURVE_LABELS, **(labels or {})}
    for name, curve in curves.items():
        t = np.arange(len(curve)) * dt
        base = name.split(" ")[0] if name.split(" ")[0] in COLORS else name
        ax.plot(t[1:], curve[1:], color=COLORS.get(base, "k"), ls=styles.get(name, "-"),
                label=labels.get(name, MODEL_KEYS.get(name, name)))
    ax.axhline(CLOSED_LOOP_MAX_ADE_M, color="k", lw=0.8, ls=":", label=f"one lane width ({CLOSED_LOOP_MAX_ADE_M} m)")
    return _log_axes(ax, "time since the closed-loop start (s)", "mean position error (m)", ncol=2)


def pick_robots(lanes, k: int = 3) -> list[int]:
    """Up to ``k`` robot indices, the first robot of each lane in ``lanes (N,)`` first, then the next robots."""
    lanes = np.asarray(lanes)
    first = [int(np.flatnonzero(lanes == c)[0]) for c in np.unique(lanes)]
    rest = [i for i in range(len(lanes)) if i not in first]
    return (first + rest)[:k]


def plot_timing(ax, times: pd.DataFrame):
    """Measured wall seconds per scenario (log scale): one scenario alone and per scene of the batch, each bar
    labelled with its seconds and, for the GNNs, the graph-building share as a number. Rows whose batch was not
    run (``batched_source`` not "measured": the simulator's single time x scenes) get no batched bar."""
    x = np.arange(len(times))
    w = 0.38
    colors = [COLORS.get(s, "k") for s in times["surrogate"]]
    n_scenes = int(times["scenes"].iloc[0])
    measured = (times["batched_source"] == "measured").to_numpy() if "batched_source" in times else \
        (times["model"] != SIMULATOR_KEY).to_numpy()
    ax.bar(x - w / 2, times["single_s"], w, color=colors)
    ax.bar((x + w / 2)[measured], times["batched_per_scene_s"][measured], w, color=np.array(colors, dtype=object)[measured],
           alpha=0.45)
    ax.set_yscale("log")
    low = min(times["single_s"].min(), times["batched_per_scene_s"][measured].min() if measured.any() else np.inf)
    ax.set_ylim(low / 3, times["single_s"].max() * 8)
    for k, r in enumerate(times.itertuples()):
        bars = [(-w / 2, r.single_s, r.graph_share_single)]
        if measured[k]:
            bars.append((w / 2, r.batched_per_scene_s, r.graph_share_batched))
        else:
            ax.text(k + w / 2, low / 2.5, "batch\nnot run", ha="center", va="bottom", fontsize=6.5, color="0.4")
        for dx, seconds, share in bars:
            text = f"{seconds:.3g} s" + (f"\ngraph\n{100 * share:.0f} %" if share > 0 else "")
            ax.text(k + dx, seconds * 1.08, text, ha="center", va="bottom", fontsize=6.5)
    ax.set_xticks(x, [m if m != SIMULATOR_KEY else "simulator\n(PyBullet)" for m in times["model"]], fontsize=8)
    ax.set_ylabel(f"wall time per {int(times['steps'].iloc[0])}-step scenario (s)")
    ax.grid(alpha=0.3, axis="y", which="major")
    from matplotlib.patches import Patch

    handles = [Patch(color="0.25"), Patch(color="0.25", alpha=0.45), Patch(color="none")]
    labels = ["one scenario (measured)", f"per scenario of a batch of {n_scenes} (measured)",
              "graph N %: share of the bar spent building GNN graphs"]
    ax.legend(handles, labels, fontsize=7, loc="upper right")
    return ax
