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
   models (the extensions read ``max(n, 2)`` poses, step 8).
2. **Training** (section 3.1, open loop; issue 13 item 2): every model of :data:`MODELS` (R2's five with
   the LSTM read as R2 section 3.2 does, ``lstm_matrix``: the 20-robot matrix per step; the per-robot
   ``lstm`` as an extra row; the declared extensions of step 8) with ``n_seeds`` seeds (model init and
   minibatch seed ``seed + k``), on the training scenarios' windows (every ``train_stride``-th step),
   Adam (``lr``, ``batch_size`` scenes), validation loss on the validation scenarios' windows.

   - MLP, CNN, both LSTMs, GCN and the extensions: **early stopping** on the validation scenarios (held
     out, never trained on): at most ``epochs`` epochs, stopped once ``patience`` epochs in a row brought
     the validation loss no lower than ``best * (1 - min_rel_improvement)``; the best-validation weights
     are restored (:func:`reprolib.lane.training.train_surrogate`). R2 states no epoch count for these.
   - GAT: R2 section 3.3's **200 epochs** (``gat_epochs``) with its adaptive learning rate "lr = 0.1 t / 40"
     (t the iteration). **Declared reading**: read literally the rate grows without bound (0.5 at t = 200
     epochs, 1e3 at t = 400 000 Adam steps), which no optimiser survives, so we read ``0.1`` and ``40`` as
     the two arguments of PyTorch's ``StepLR(step_size=40, gamma=0.1)``, the usual "adaptive learning
     rate" of PyG examples: the rate of epoch ``t`` is ``gat_lr * 0.1 ** (t // 40)`` (t in **epochs**: at 80
     Adam steps per epoch an iteration-based step would divide the rate by 100 every epoch and stop
     training within two). R2 gives no starting rate; ``gat_lr`` (paper profile: 1e-3, the others' rate)
     is ours. The GAT keeps its final (epoch-200) weights, as a fixed budget does; its best validation
     epoch is recorded beside. ``gat_n_seeds`` (<= ``n_seeds``) bounds its seeds if the budget needs it.

   Every model's epochs run and best epoch sit in the per-seed table and ``r2_surrogate_training``, its
   training time beside R2's minutes (Table 6.1) in ``r2_surrogate_training_timing``.
3. **Open loop** on every window of the test scenarios: ``open_ade`` = ADE (m) of the one-step-ahead
   prediction from the true history, ``open_fde`` = displacement error (m) at the m-th predicted
   step (equal to ``open_ade`` when m = 1). References: the kinematic baselines of
   :mod:`reprolib.lane.baselines` (stand still, constant velocity, constant speed and turn rate) on the
   same windows, from the last two true poses (:func:`~reprolib.lane.baselines.padded_history`: a run's
   first window repeats its start pose, where the robots are at rest), and the model's ADE over each.
4. **Closed loop** (Figure 3.2): from true histories at ``closed_loop_starts`` start steps of every
   test scenario (and of the validation scenarios for the non-graph models and every fix cell: the
   validation closed loop selects the fix grid's cell, step 6), all robots of all scenes at once, the model's first predicted delta is fed back for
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
6. **The fix** (beyond R2, after section 3.4's diagnosis; issue 13 item 5) at sensible scales, as a
   bounded **grid**: every model of ``fix_models`` (paper profile: the MLP and the GAT) x noise level
   (``fix_noise_m`` m on x, y with ``fix_noise_rad`` rad on theta, paired: paper 0.02 m / 0.05 rad and
   0.05 m / 0.1 rad) x rollout horizon (``fix_horizons``, paper 20 and 40 steps = 0.64 and 1.28 s), for
   ``fix_n_seeds`` seeds. Each cell **fine-tunes** the seed's trained baseline model (warm start: the cell
   asks what the fix adds to an open-loop model, and it fits the budget) for ``fix_epochs`` epochs of Adam
   (``fix_lr``, no schedule) on every ``fix_train_stride``-th training window with noise injection and the
   multi-step rollout loss, its horizon growing linearly to the cell's over the first ``fix_ramp_epochs``
   epochs (a curriculum; :func:`reprolib.lane.training.rollout_horizons`). Every cell is evaluated on the
   test and validation scenarios with the metrics of step 4; per model the **selected** cell is the one
   with the smallest mean validation closed-loop lateral offset (then ADE), so the test rows are not
   chosen on the test scenarios.
7. **Timing** (section 3.4, Table 6.1): :func:`timing` runs the ground-truth PyBullet simulator
   (unchanged) for one ``timing_steps``-step, 20-robot scenario (5625 steps = 180 s) and each
   surrogate's closed loop of the same length, single scenario and batched over ``timing_scenes``
   scenes, one torch thread, GNN graph-building seconds separately. Speed-ups are ratios measured
   side by side on this machine (R2's absolute times come from other hardware).

Wall-clock numbers (training seconds, the timing) differ on every run: they sit in the ``_timing``
tables (:func:`~reprolib.experiments.r2_lane_dataset.split_timing`), ``r2_surrogate_timing``, Table 6.1's
time columns and :func:`timing_metrics`, never in the other result tables or :func:`metrics`, so the
same seed gives byte-identical results.

8. **Declared extension** (beyond R2, issue 13 item 3; rows labelled ``ext:``, beside the thesis rows, never
   instead): ``residual_mlp``, the targets as residuals over constant velocity with robot-frame pose
   differences as inputs, and ``knn_residual_mlp``, the same plus the relative positions of the ``knn_k``
   nearest robots (:mod:`reprolib.lane.extensions` says why). Trained, evaluated and early-stopped like the
   MLP, with ``max(n, 2)`` past poses (constant velocity needs two; histories before a run's first step
   repeat its start pose, where the robots are at rest, as for the baselines), on the same windows and
   scenes. Reported: whether each beats constant velocity open loop (``<name>_open_ok_vs_constant_velocity``)
   and its closed-loop metrics (lateral offset, lane keeping, phase error, ...).

Seeds: CV fits use ``seed``; model k uses ``seed + k`` for its weights and minibatches (the fix the
same); the timing scenario is ``LaneScenario.from_seed(seed)``.
"""
from __future__ import annotations

import copy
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
from ..lane.extensions import DEFAULT_K, EXTENSIONS
from ..lane.metrics import closed_loop_metrics
from ..lane.simulator import LaneScenario, simulate
from ..lane.track import Track
from ..lane.dataset import load_run, scenario_from_dataset
from ..lane.rollout import ade, closed_loop, fde, heading_error, lane_accuracy, open_loop, reference, time_closed_loop
from ..lane.surrogates import Surrogate, make_surrogate, surrogate_name
from ..lane.training import TrainingRecord, step_decay_lr, train_surrogate
from ..lane.windows import Scaler, Windows, make_windows, run_poses
from ..common.torch_training import seeded_torch
from ..pipeline.artifacts import atomic_path
from ..pipeline.params import notebook_params
from ..pipeline.provenance import PROJECT_ROOT
from .r2_lane_dataset import DATA_DIR, PREPROCESSING, SPLITS, draw_track, scenario_file

DATASET_STAGE = "r2_10_lane_dataset (notebooks/r2/10_lane_dataset.ipynb)"
SURROGATE_DIR = "data/r2/surrogates"
#: Table 6.1's surrogate rows in its order, R2's five models with its LSTM read as R2 section 3.2 does (the 20-robot
#: matrix per step, ``lstm_matrix``); r2/50 maps Table 6.1's rows to these names
THESIS = ("mlp", "cnn", "lstm_matrix", "gcn", "gat")
SURROGATES = THESIS
#: the five rows before issue 13 (the per-robot LSTM as "LSTM"): the aggregate metrics of that time keep these members
LEGACY = ("mlp", "cnn", "lstm", "gcn", "gat")
#: every model trained in the main study, in table order: the thesis rows, the per-robot LSTM (extra), the extensions
MODELS = ("mlp", "cnn", "lstm_matrix", "lstm", "gcn", "gat", *EXTENSIONS)
NON_GRAPH = ("mlp", "cnn", "lstm")              # the legacy non-graph rows (speed goals, R2-11's old aggregate)
THESIS_NON_GRAPH = ("mlp", "cnn", "lstm_matrix")
GRAPH = ("gcn", "gat")
#: Table 6.1's ``model`` spelling (the paper CSV's keys) for the thesis rows, labels for the others; the simulator
#: row keeps "WeBots" so the report puts the paper's Webots beside our PyBullet stand-in
MODEL_KEYS = {"mlp": "MLP", "cnn": "CNN", "lstm_matrix": "LSTM", "lstm": "LSTM (per robot, extra)", "gcn": "GNN: GCN",
              "gat": "GNN: GAT", "residual_mlp": "ext: MLP residual over CV (robot frame)",
              "knn_residual_mlp": "ext: MLP residual over CV + k nearest robots"}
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
COLORS = {"mlp": "tab:blue", "cnn": "tab:orange", "lstm_matrix": "tab:cyan", "lstm": "tab:green", "gcn": "tab:purple",
          "gat": "tab:red", "residual_mlp": "tab:pink", "knn_residual_mlp": "tab:olive",
          "stand still": "0.5", "constant velocity": "0.2", "constant turn rate": "tab:brown", "simulator": "k"}

Grid = Annotated[list[PositiveInt], Field(min_length=1)]     # a list of distinct ints, e.g. [1, 2, 4, 8]
ModelName = Literal["mlp", "cnn", "lstm_matrix", "lstm", "gcn", "gat", "residual_mlp", "knn_residual_mlp"]
CVModel = Literal["mlp", "cnn", "lstm_matrix", "lstm", "gcn", "gat"]          # the extensions need n >= 2
Noise = Annotated[list[NonNegativeFloat], Field(min_length=1)]


@notebook_params
class LaneSurrogatesParams:
    seed: NonNegativeInt = 0                 # CV fits use seed; model k uses seed + k
    n_seeds: PositiveInt = 1                 # trained models per surrogate (paper profile: 3)
    epochs: PositiveInt = 2                  # maximum Adam epochs of the early-stopped models (all but the GAT)
    patience: PositiveInt = 1                # early stopping: epochs without a validation improvement
    min_rel_improvement: Annotated[float, Field(ge=0, lt=1)] = 0.001   # an improvement must beat best x (1 - this)
    batch_size: PositiveInt = 64             # scenes (of all robots) per Adam step
    lr: PositiveFloat = 1e-3                 # Adam learning rate
    gat_epochs: PositiveInt = 2              # R2 3.3: 200 epochs
    gat_lr: PositiveFloat = 1e-3             # the GAT's rate of epoch 0 (R2 states none)
    gat_lr_step_epochs: PositiveInt = 1      # StepLR step (epochs): our reading of "lr = 0.1 t / 40", 40
    gat_lr_gamma: Annotated[float, Field(gt=0, le=1)] = 0.1   # StepLR factor: 0.1
    gat_n_seeds: PositiveInt = 1             # seeds of the GAT (<= n_seeds; bounds its 200-epoch budget)
    knn_k: PositiveInt = DEFAULT_K           # nearest robots of the neighbour-aware extension (<= robots - 1)
    train_stride: PositiveInt = 1            # training windows every k-th step (consecutive 32 ms steps are near copies)
    cv_n_past: Grid = Field(default_factory=lambda: [1, 4])     # CV grid of n (past poses in)
    cv_n_future: Grid = Field(default_factory=lambda: [1, 3])   # CV grid of m (future deltas out)
    cv_folds: Annotated[int, Field(ge=2)] = 2    # scenario-level folds over the train + val scenarios
    cv_epochs: PositiveInt = 2               # epochs of each CV fit
    cv_model: CVModel = "mlp"
    cv_steps: PositiveInt = 30               # closed-loop steps of the CV score
    closed_loop_steps: PositiveInt = 60      # closed-loop horizon (steps of 32 ms) on the test scenarios
    closed_loop_starts: PositiveInt = 2      # start steps per scenario (true histories)
    fix_models: Annotated[list[ModelName], Field(min_length=1)] = Field(default_factory=lambda: ["mlp", "gat"])
    fix_noise_m: Noise = Field(default_factory=lambda: [0.02])      # m on x, y per noise level of the fix grid
    fix_noise_rad: Noise = Field(default_factory=lambda: [0.05])    # rad on theta, paired with fix_noise_m
    fix_horizons: Grid = Field(default_factory=lambda: [2, 3])      # rollout-loss horizons (steps) of the grid
    fix_epochs: PositiveInt = 1              # fine-tuning epochs of each cell (from the trained baseline)
    fix_ramp_epochs: NonNegativeInt = 0      # curriculum: the horizon grows to the cell's over these epochs (0: off)
    fix_lr: PositiveFloat = 1e-3             # Adam rate of the fine-tuning
    fix_train_stride: PositiveInt = 1        # training windows of the fix every k-th step
    fix_n_seeds: PositiveInt = 1             # seeds of each cell (<= n_seeds, and <= gat_n_seeds with the GAT)
    timing_steps: PositiveInt = 100          # steps of the timed scenario (5625 = 180 s)
    timing_scenes: PositiveInt = 100         # scenes of the batched timing
    timing_repeats: PositiveInt = 1          # best of this many timings, simulator and surrogates alike
    output_root: str = "scratch"             # where r2/10 wrote its data; "." in the DVC stage

    @field_validator("cv_n_past", "cv_n_future", "fix_horizons", "fix_models")
    @classmethod
    def _unique(cls, v):
        if len(set(v)) != len(v):
            raise ValueError(f"grid values must be unique, got {v}")
        return v

    @field_validator("gat_n_seeds")
    @classmethod
    def _gat_seeds(cls, v, info):
        n = info.data.get("n_seeds")
        if n is not None and v > n:
            raise ValueError(f"gat_n_seeds must be <= n_seeds = {n}, got {v}")
        return v

    @field_validator("fix_noise_rad")
    @classmethod
    def _paired_noise(cls, v, info):
        m = info.data.get("fix_noise_m")
        if m is not None and len(m) != len(v):
            raise ValueError(f"fix_noise_rad must pair with fix_noise_m: {len(m)} value(s) allowed, got {len(v)} ({v})")
        return v

    @field_validator("fix_horizons")
    @classmethod
    def _fix_does_something(cls, v, info):
        m, r = info.data.get("fix_noise_m"), info.data.get("fix_noise_rad")
        if 1 in v and m is not None and r is not None and any(a == 0 and b == 0 for a, b in zip(m, r)):
            raise ValueError("a fix cell with noise 0 m / 0 rad and horizon 1 trains the baseline again: allowed are "
                             "fix_horizons > 1 or noise levels with fix_noise_m > 0 or fix_noise_rad > 0")
        return v

    @field_validator("fix_n_seeds")
    @classmethod
    def _fix_seeds(cls, v, info):
        n = info.data.get("n_seeds")
        if n is not None and v > n:
            raise ValueError(f"fix_n_seeds must be <= n_seeds = {n}, got {v}")
        g = info.data.get("gat_n_seeds")
        if "gat" in (info.data.get("fix_models") or ()) and g is not None and v > g:
            raise ValueError(f"fix_n_seeds must be <= gat_n_seeds = {g} with the GAT in fix_models, got {v}")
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


def model_n_past(name: str, n_past: int) -> int:
    """Past poses model ``name`` reads: the chosen ``n_past``, at least 2 for the extensions (constant velocity)."""
    return max(n_past, 2) if name in EXTENSIONS else n_past


def with_n_past(windows: Windows, runs: list, n_past: int) -> Windows:
    """``windows`` with ``n_past`` past poses, the same samples (run, step) and targets: histories before a run's
    first step repeat its start pose (:func:`padded_history`, where the robots are at rest)."""
    if n_past == windows.n_past:
        return windows
    return Windows(past=padded_history(runs, windows.run, windows.step, n_past), target=windows.target,
                   future=windows.future, run=windows.run, step=windows.step)


def refs_with_n_past(refs: dict, data: dict, n_past: int) -> dict:
    """``refs`` (:func:`scene_reference` per split) with ``n_past``-pose histories from the same starts (scene ``b``:
    start ``b % k`` of run ``b // k``), padded as :func:`with_n_past`."""
    out = {}
    for split, ref in refs.items():
        if ref["history"].shape[2] == n_past:
            out[split] = ref
            continue
        n_runs, k = len(data[split]), len(ref["starts"])
        hist = padded_history(data[split], np.repeat(np.arange(n_runs), k), np.tile(ref["starts"], n_runs), n_past)
        out[split] = {**ref, "history": hist}
    return out


def training_kwargs(name: str, params: LaneSurrogatesParams) -> dict:
    """:func:`train_surrogate`'s budget for model ``name`` (module docstring, step 2): the GAT's 200 epochs with the
    StepLR reading of R2's schedule, early stopping on the validation scenarios for every other model."""
    if name == "gat":
        return {"epochs": params.gat_epochs, "lr": params.gat_lr, "lr_step_epochs": params.gat_lr_step_epochs,
                "lr_gamma": params.gat_lr_gamma}
    return {"epochs": params.epochs, "lr": params.lr, "patience": params.patience,
            "min_rel_improvement": params.min_rel_improvement}


def model_kwargs(name: str, params: LaneSurrogatesParams, n_robots: int) -> dict:
    """Constructor arguments beyond the sizes (the neighbour count of the kNN extension, checked against the robots)."""
    if name == "knn_residual_mlp":
        if not params.knn_k <= n_robots - 1:
            raise ValueError(f"knn_k={params.knn_k} needs scenes of more robots: allowed knn_k in 1..{n_robots - 1} "
                             f"for the dataset's {n_robots} robots")
        return {"k": params.knn_k}
    return {}


def model_seeds(name: str, params: LaneSurrogatesParams) -> list[int]:
    """Seeds of model ``name``: ``n_seeds`` (the GAT: ``gat_n_seeds``)."""
    return seeds_of(params, params.gat_n_seeds if name == "gat" else None)


def train_and_evaluate(params: LaneSurrogatesParams, data: dict, n_past: int, n_future: int,
                       progress: bool = True, names: tuple[str, ...] = MODELS) -> dict:
    """Every model of ``names`` x seed trained (:func:`training_kwargs`) and evaluated. Returns ``models[(name, seed)]``,
    ``records``, ``results`` (dicts of metrics, ``curve`` and the first test scene's closed-loop ``poses``),
    ``scaler``, ``refs``, ``test_windows``, ``train_windows``, ``val_windows`` (of ``n_past``), ``n_past``,
    ``n_future``; the extensions read ``max(n_past, 2)`` poses (:func:`model_n_past`) of the same windows and scenes."""
    train_w = make_windows(data["train"], n_past, n_future, stride=params.train_stride)
    val_w = make_windows(data["val"], n_past, n_future, stride=params.train_stride)
    test_w = make_windows(data["test"], n_past, n_future)
    scaler = Scaler.fit(train_w)
    refs = {s: scene_reference(data[s], n_past, params.closed_loop_steps, params.closed_loop_starts) for s in ("test", "val")}
    open_base = open_baselines(test_w, data["test"], n_future)
    models, records, results = {}, {}, {}
    jobs = [(name, seed) for name in names for seed in model_seeds(name, params)]
    for name, seed in tqdm(jobs, desc="surrogates x seeds", disable=not progress):
        n = model_n_past(name, n_past)
        model = make_surrogate(name, n, n_future, data["n_robots"], scaler=scaler, seed=seed,
                               **model_kwargs(name, params, data["n_robots"]))
        records[(name, seed)] = train_surrogate(model, with_n_past(train_w, data["train"], n),
                                                with_n_past(val_w, data["val"], n), batch_size=params.batch_size,
                                                seed=seed, **training_kwargs(name, params))
        models[(name, seed)] = model
        # the validation closed loop picks nothing here for the GNNs (the fix grid selects on its own cells)
        results[(name, seed)] = evaluate(model, data, params, with_n_past(test_w, data["test"], n),
                                         refs_with_n_past(refs, data, n), with_val=name not in GRAPH,
                                         open_base=open_base)
    return {"models": models, "records": records, "results": results, "scaler": scaler, "refs": refs,
            "test_windows": test_w, "train_windows": train_w, "val_windows": val_w, "open_baselines": open_base,
            "n_past": n_past, "n_future": n_future}


OPEN_RATIO_COLUMNS = tuple(c for stem in BASELINE_STEMS.values() for c in (f"open_{stem}_ade_m", f"open_ade_over_{stem}"))
SEPARATING_COLUMNS = tuple(f"closed_{k}" for k in SEPARATING)
METRIC_COLUMNS = ("open_ade_m", "open_fde_m", "open_still_ade_m", *OPEN_RATIO_COLUMNS, "closed_ade_m", "closed_fde_m",
                  "closed_lane_acc", "closed_heading_err_rad", "closed_finite_share", *SEPARATING_COLUMNS,
                  "val_closed_ade_m", "val_closed_lane_acc", "val_closed_lateral_offset_m")
#: summary columns that get a 95 % confidence half-width over seeds (``<column>_ci95``, :func:`summarise`)
CI_COLUMNS = ("closed_ade_m", "closed_lane_acc", *SEPARATING_COLUMNS)
#: training columns of the per-seed table (deterministic; :func:`record_columns`)
TRAINING_COLUMNS = ("max_epochs", "patience", "epochs_run", "best_epoch", "stopped_early", "lr_schedule", "lr_first",
                    "lr_last", "adam_steps", "final_train_loss", "final_val_loss", "best_val_loss")
#: the fix grid's cell columns (:func:`fix_cells`)
FIX_KEYS = ("cell", "noise_m", "noise_rad", "horizon")


def record_columns(rec: TrainingRecord) -> dict:
    """The per-seed training columns (:data:`TRAINING_COLUMNS`) and ``train_s`` of one :class:`TrainingRecord`."""
    return {"max_epochs": rec.max_epochs, "patience": rec.patience if rec.patience is not None else np.nan,
            "epochs_run": rec.epochs_run, "best_epoch": rec.best_epoch, "stopped_early": int(rec.stopped_early),
            "lr_schedule": rec.lr_schedule, "lr_first": rec.lrs[0] if rec.lrs else np.nan,
            "lr_last": rec.lrs[-1] if rec.lrs else np.nan, "adam_steps": rec.steps,
            "final_train_loss": rec.train_loss[-1], "final_val_loss": rec.val_loss[-1] if rec.val_loss else np.nan,
            "best_val_loss": rec.best_val_loss, "train_s": rec.seconds}


def per_seed_table(study: dict, variant: str = "baseline") -> pd.DataFrame:
    """One row per (model, seed): the metrics of :func:`evaluate`, the training columns (epochs run, best epoch,
    schedule, losses) and the training seconds. Results keyed ``(name, seed, cell)`` (the fix grid) add the cell's
    :data:`FIX_KEYS` from ``study["cells"]``."""
    rows = []
    for key, res in study["results"].items():
        name, seed = key[0], key[1]
        cell = study["cells"][key[2]] if len(key) > 2 else {}
        rec = study["records"][key]
        rows.append({"surrogate": name, "model": MODEL_KEYS[name], "variant": variant, **{k: cell[k] for k in FIX_KEYS if k in cell},
                     "seed": seed, **{k: res[k] for k in METRIC_COLUMNS if k in res}, **record_columns(rec)})
    return pd.DataFrame(rows)


def summarise(per_seed: pd.DataFrame) -> pd.DataFrame:
    """Mean over seeds per (surrogate, variant[, fix cell]) with the verdicts, the std of the closed-loop ADE and training time,
    and for :data:`CI_COLUMNS` the half-width ``<column>_ci95`` of the Student-t 95 % confidence interval of the
    mean over seeds (NaN for one seed)."""
    import scipy.stats

    keys = ["surrogate", "variant", *[c for c in FIX_KEYS if c in per_seed]]
    cols = [c for c in METRIC_COLUMNS + ("epochs_run", "best_epoch", "stopped_early", "train_s") if c in per_seed]
    g = per_seed.groupby(keys, sort=False)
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
    names = sorted({key[0] for key in results}, key=list(MODELS).index)
    return {n: np.mean([r["curve"] for key, r in results.items() if key[0] == n], axis=0) for n in names}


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


# -- training budget and the extension rows ---------------------------------------------------------
def paper_training_minutes() -> dict[str, float]:
    """R2 Table 6.1's training minutes by our model name (thesis rows only), from ``data/paper_values``."""
    paper = pd.read_csv(PROJECT_ROOT / "data/paper_values" / f"{TABLE_6_1}.csv")
    minutes = dict(zip(paper["model"], paper["training_time_min"]))
    return {n: float(minutes[MODEL_KEYS[n]]) for n in THESIS if MODEL_KEYS[n] in minutes}


def training_table(per_seed: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per model (``variant`` baseline): the budget and what was used, mean (min, max) over seeds: maximum epochs,
    patience, epochs run, best (lowest validation loss) epoch, the share stopped early, the schedule and its first
    and last rates, Adam steps, best validation loss; and its timing twin: training seconds, minutes, seconds per
    epoch and R2 Table 6.1's minutes beside (thesis rows; the simulator and other hardware: compare the budget,
    not the clock)."""
    d = per_seed[per_seed["variant"] == "baseline"]
    g = d.groupby("surrogate", sort=False)
    res = pd.DataFrame({"model": g["model"].first(), "n_seeds": g["seed"].count(), "max_epochs": g["max_epochs"].first(),
                        "patience": g["patience"].first(), "epochs_run": g["epochs_run"].mean(),
                        "epochs_run_min": g["epochs_run"].min(), "epochs_run_max": g["epochs_run"].max(),
                        "best_epoch": g["best_epoch"].mean(), "stopped_early_share": g["stopped_early"].mean(),
                        "lr_schedule": g["lr_schedule"].first(), "lr_first": g["lr_first"].first(),
                        "lr_last": g["lr_last"].mean(), "adam_steps": g["adam_steps"].mean(),
                        "best_val_loss": g["best_val_loss"].mean()}).reset_index()
    paper = paper_training_minutes()
    tim = pd.DataFrame({"model": g["model"].first(), "train_s": g["train_s"].mean(),
                        "train_min": g["train_s"].mean() / 60.0,
                        "train_s_per_epoch": (g["train_s"].sum() / g["epochs_run"].sum())}).reset_index()
    tim["paper_training_time_min"] = tim["surrogate"].map(paper)
    return res, tim


EXTENSION_COLUMNS = ["model", "variant", "n_seeds", "epochs_run", "open_ade_m", "open_ade_over_constant_velocity",
                     "open_verdict_vs_constant_velocity", "closed_ade_m", "closed_lane_acc", "closed_lane_acc_ci95",
                     "closed_lateral_offset_m", "closed_lateral_offset_m_ci95", "closed_off_track_share",
                     "closed_speed_err_mps", "closed_abs_phase_err_m", "closed_near_collision_pairs", "closed_verdict"]


def extension_table(summary: pd.DataFrame, baselines: pd.DataFrame) -> pd.DataFrame:
    """The declared extension's rows (labelled ``ext:``) beside the thesis MLP and the constant-velocity and CTRV
    baselines: whether each beats constant velocity open loop (``open_verdict_vs_constant_velocity``) and how far it
    gets closed loop (the same metrics as every other row)."""
    rows = summary[summary["surrogate"].isin(("mlp", *EXTENSIONS)) & (summary["variant"] == "baseline")]
    base = baselines[baselines["model"].isin(("baseline: constant velocity", "baseline: constant turn rate"))]
    return pd.concat([rows.reindex(columns=EXTENSION_COLUMNS), base.reindex(columns=EXTENSION_COLUMNS)],
                     ignore_index=True)


# -- the fix ----------------------------------------------------------------------------------------
def cell_tag(noise_m: float, noise_rad: float, horizon: int) -> str:
    """A metric-safe name of a fix cell: ``"<noise mm>mm_<noise mrad>mrad_h<horizon>"`` (e.g. ``20mm_50mrad_h20``)."""
    return f"{round(noise_m * 1e3):d}mm_{round(noise_rad * 1e3):d}mrad_h{int(horizon)}"


def fix_cells(params: LaneSurrogatesParams) -> dict[str, dict]:
    """The fix grid's cells by tag (:func:`cell_tag`), in the order noise level x horizon: ``{"cell", "noise_m",
    "noise_rad", "horizon"}``; every model of ``fix_models`` gets every cell. ValueError if two cells share a tag."""
    cells = {}
    for m, r in zip(params.fix_noise_m, params.fix_noise_rad):
        for h in params.fix_horizons:
            tag = cell_tag(m, r, h)
            if tag in cells:
                raise ValueError(f"fix noise levels {cells[tag]['noise_m']} and {m} m round to the same cell {tag!r}: "
                                 "allowed are levels that differ by >= 1 mm and 1 mrad")
            cells[tag] = {"cell": tag, "noise_m": float(m), "noise_rad": float(r), "horizon": int(h)}
    return cells


def fix_jobs(params: LaneSurrogatesParams) -> list[tuple[str, int, str]]:
    """``(model, seed, cell)`` of every fine-tuning of the grid: ``fix_models`` x cells x ``fix_n_seeds`` seeds."""
    cells = fix_cells(params)
    return [(name, seed, tag) for name in params.fix_models for tag in cells for seed in seeds_of(params, params.fix_n_seeds)]


def fix_study(params: LaneSurrogatesParams, data: dict, study: dict, progress: bool = True) -> dict:
    """The fix grid (module docstring, step 6): every job of :func:`fix_jobs` fine-tunes a copy of the study's trained
    model of that seed and is evaluated on the test and validation scenarios. Returns ``names`` (``fix_models``),
    ``cells``, ``models`` / ``records`` / ``results`` keyed ``(name, seed, cell)``, ``n_past``, ``n_future``."""
    cells = fix_cells(params)
    n, m = study["n_past"], study["n_future"]
    windows = {}
    models, records, results = {}, {}, {}
    for name, seed, tag in tqdm(fix_jobs(params), desc="fix grid: noise x rollout horizon", disable=not progress):
        if (name, seed) not in study["models"]:
            raise ValueError(f"the fix grid needs the study's {name} of seed {seed}: train it with n_seeds >= "
                             f"{seed - params.seed + 1}" + (" (gat_n_seeds for the GAT)" if name == "gat" else ""))
        c, k = cells[tag], cells[tag]["horizon"]
        n_model = model_n_past(name, n)
        if (n_model, k) not in windows:
            w = make_windows(data["train"], n, m + k - 1, stride=params.fix_train_stride)
            windows[(n_model, k)] = with_n_past(w, data["train"], n_model)
        model = copy.deepcopy(study["models"][(name, seed)])
        records[(name, seed, tag)] = train_surrogate(
            model, windows[(n_model, k)], with_n_past(study["val_windows"], data["val"], n_model), params.fix_epochs, params.fix_lr,
            params.batch_size, seed, noise_std=c["noise_m"], noise_heading_std=c["noise_rad"], rollout_steps=k,
            rollout_ramp_epochs=min(params.fix_ramp_epochs, params.fix_epochs))
        models[(name, seed, tag)] = model
        results[(name, seed, tag)] = evaluate(model, data, params, with_n_past(study["test_windows"], data["test"], n_model),
                                              refs_with_n_past(study["refs"], data, n_model), with_val=True,
                                              open_base=study.get("open_baselines"))
    return {"names": list(params.fix_models), "cells": cells, "models": models, "records": records, "results": results,
            "n_past": n, "n_future": m}


def selected_cells(fix_summary: pd.DataFrame) -> dict[str, str]:
    """Per fixed model, the cell with the smallest mean **validation** closed-loop lateral offset (then validation
    ADE, then grid order): the test rows are not chosen on the test scenarios."""
    out = {}
    for name, g in fix_summary.groupby("surrogate", sort=False):
        key = g.assign(_l=g["val_closed_lateral_offset_m"].map(_inf), _a=g["val_closed_ade_m"].map(_inf))
        out[name] = str(key.sort_values(["_l", "_a"], kind="stable").iloc[0]["cell"])
    return out


FIX_COLUMNS = ["model", "variant", "cell", "noise_m", "noise_rad", "horizon", "n_seeds", "epochs_run", "open_ade_m",
               "open_ade_over_constant_velocity", "open_verdict_vs_constant_velocity", "closed_ade_m", "closed_ade_m_ci95",
               "closed_fde_m", "closed_lane_acc", "closed_lane_acc_ci95", "closed_lateral_offset_m",
               "closed_lateral_offset_m_ci95", "closed_off_track_share", "closed_speed_err_mps", "closed_abs_phase_err_m",
               "closed_heading_err_rad", "closed_finite_share", "val_closed_ade_m", "val_closed_lateral_offset_m",
               "closed_verdict", "selected", "closed_lateral_offset_over_base", "train_s"]


def fix_table(summary: pd.DataFrame, fix_summary: pd.DataFrame, params: LaneSurrogatesParams | None = None) -> pd.DataFrame:
    """Per model of the grid: its baseline (no noise, horizon 1, the study's means) and every cell (means over the
    cell's seeds): test closed-loop metrics, the validation ones the selection uses, ``selected`` (1 for the cell of
    :func:`selected_cells`), ``closed_lateral_offset_over_base`` (the cell's over the baseline's) and training seconds."""
    names = list(dict.fromkeys(fix_summary["surrogate"]))
    chosen = selected_cells(fix_summary)
    base = summary[summary["surrogate"].isin(names) & (summary["variant"] == "baseline")].assign(
        cell="baseline", noise_m=0.0, noise_rad=0.0, horizon=1, selected=0)
    fixed = fix_summary.assign(selected=[int(chosen[n] == c) for n, c in zip(fix_summary["surrogate"], fix_summary["cell"])])
    out = pd.concat([base, fixed], ignore_index=True)
    b = base.set_index("surrogate")["closed_lateral_offset_m"]
    out["closed_lateral_offset_over_base"] = [_ratio(v, b[n]) for n, v in zip(out["surrogate"], out["closed_lateral_offset_m"])]
    out["_o"] = out["surrogate"].map({n: i for i, n in enumerate(names)})
    out["_v"] = (out["variant"] != "baseline").astype(int)
    out = out.sort_values(["_o", "_v"], kind="stable").reset_index(drop=True)
    return out.reindex(columns=FIX_COLUMNS)


def fix_curves(fix: dict) -> dict[str, np.ndarray]:
    """``"<name> <cell>"``: the per-step closed-loop error (m) of every fix cell, averaged over its seeds."""
    out: dict[str, list] = {}
    for (name, _, tag), r in fix["results"].items():
        out.setdefault(f"{name} {tag}", []).append(r["curve"])
    return {k: np.mean(v, axis=0) for k, v in out.items()}


# -- timing -----------------------------------------------------------------------------------------
def timing(models: Mapping[str, Surrogate], n_steps: int, n_scenes: int, seed: int = 0, repeats: int = 1,
           progress: bool = False) -> pd.DataFrame:
    """Wall seconds of the PyBullet simulator running a ``n_steps``-step scenario (``LaneScenario.from_seed(seed)``,
    the models' robot count; control loop only, world building excluded) against each surrogate's closed loop of
    ``n_steps`` steps from histories of that run: one scenario and ``n_scenes`` scenes at once. Best of ``repeats``
    each, one torch thread, in rounds: each round times the simulator and then every model once, so that a slow
    phase of the machine (this VM's speed drifts up to 3x over minutes) does not fall on one model's repeats
    only. Rows: the simulator (``model`` "WeBots", our PyBullet stand-in), then the models in order.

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
    run = simulate(scenario, int(n_steps), progress=progress)     # deterministic: every round's poses are these
    sim_s = run["wall_time"]
    poses = run_poses(run)
    starts = np.linspace(n_past - 1, len(poses) - 1, n_scenes).round().astype(np.int64)
    hists = {name: np.stack([poses[s - m.n_past + 1:s + 1].transpose(1, 0, 2) for s in starts])
             for name, m in models.items()}
    best = {name: {"single": {"seconds": math.inf}, "batched": {"seconds": math.inf}, "forward": math.inf}
            for name in models}
    with seeded_torch(seed, 1):
        for r in tqdm(range(repeats), desc="timing rounds (simulator + surrogates)", disable=not progress):
            if r > 0:
                sim_s = min(sim_s, simulate(scenario, int(n_steps))["wall_time"])
            for name, model in models.items():
                hist, b = hists[name], best[name]
                for scenes, key in ((hist[:1], "single"), (hist, "batched")):
                    with np.errstate(all="ignore"), torch.inference_mode():
                        _, t = time_closed_loop(model, scenes, int(n_steps))
                    if t["seconds"] < b[key]["seconds"]:
                        b[key] = t
                b["forward"] = min(b["forward"], _forward_seconds(model, hist[:1], int(n_steps)))
    rows = [{"model": SIMULATOR_KEY, "surrogate": "simulator (PyBullet)", "steps": int(n_steps), "scenes": int(n_scenes),
             "single_s": sim_s, "single_graph_s": 0.0, "batched_s": sim_s * n_scenes, "batched_graph_s": 0.0,
             "batched_source": "computed: single_s x scenes (not run)", "single_forward_s": np.nan}]
    for name, b in best.items():
        rows.append({"model": MODEL_KEYS.get(name, name), "surrogate": name, "steps": int(n_steps),
                     "scenes": int(n_scenes), "single_s": b["single"]["seconds"],
                     "single_graph_s": b["single"]["graph_seconds"], "batched_s": b["batched"]["seconds"],
                     "batched_graph_s": b["batched"]["graph_seconds"], "batched_source": "measured",
                     "single_forward_s": b["forward"]})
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
#: Speed goals (issue 13 item 6): one scenario, non-graph models (R2's LSTM reading, ``lstm_matrix``, included)
#: >= 50x and GNNs >= 20x the simulator; >= 500x per scenario batched; the GNN rollout <= 3x the MLP's.
#: Keys ``<metric>_<model>``, ``metric`` one of :data:`SPEED_METRICS`.
SPEED_METRICS = ("speedup_single", "speedup_batched", "gnn_over_mlp")
SPEED_MODELS = LEGACY + ("lstm_matrix",)
SPEED_GOALS = {**{f"speedup_single_{n}": 50.0 for n in NON_GRAPH + ("lstm_matrix",)},
               **{f"speedup_single_{n}": 20.0 for n in GRAPH},
               **{f"speedup_batched_{n}": 500.0 for n in SPEED_MODELS}, **{f"gnn_over_mlp_{n}": 3.0 for n in GRAPH}}


def _split_goal(key: str) -> tuple[str, str]:
    """``"speedup_single_lstm_matrix"`` -> ``("speedup_single", "lstm_matrix")`` (model names hold underscores)."""
    metric = next(m for m in SPEED_METRICS if key.startswith(m + "_"))
    return metric, key[len(metric) + 1:]


def speed_goals(times: pd.DataFrame) -> dict:
    """Each goal of :data:`SPEED_GOALS` measured in ``times`` (:func:`timing`): ``{goal: {"value", "goal",
    "fraction" (value / goal, or goal / value for time ratios; >= 1 means met), "met"}}``; goals of models not
    in ``times`` are left out."""
    t = times.set_index("surrogate")
    out = {}
    for key, goal in SPEED_GOALS.items():
        metric, name = _split_goal(key)
        if name not in t.index or (metric == "gnn_over_mlp" and "mlp" not in t.index):
            continue
        if metric == "gnn_over_mlp":
            value = float(t.loc[name, "single_s"] / t.loc["mlp", "single_s"])
            fraction = goal / value
        else:
            value = float(t.loc[name, metric])
            fraction = value / goal
        out[key] = {"value": value, "goal": goal, "fraction": fraction, "met": bool(fraction >= 1.0)}
    return out


# -- saved models -----------------------------------------------------------------------------------
def save_models(models: Mapping[str, Surrogate], root: Path | str, run=None, **extra) -> list[Path]:
    """``<root>/data/r2/surrogates/<name>.pt``: weights, sizes, constructor ``config`` (the extensions' ``k``) and
    scaler bounds (torch.save, atomic); the record's ``surrogate`` is the model's :func:`make_surrogate` name."""
    paths = []
    for name, model in models.items():
        path = Path(root) / SURROGATE_DIR / f"{name}.pt"
        record = {"name": type(model).__name__, "surrogate": surrogate_name(model), "n_past": model.n_past,
                  "n_future": model.n_future, "n_robots": model.n_robots, "config": dict(getattr(model, "config", {})),
                  "scaler": {k: list(getattr(model.scaler, k)) for k in ("in_lo", "in_hi", "out_lo", "out_hi")},
                  "state_dict": model.state_dict()}
        with atomic_path(path) as tmp:
            torch.save(record, tmp)
        if run is not None:
            run.stamp(path, surrogate=name, n_past=model.n_past, n_future=model.n_future, **extra)
        paths.append(path)
    return paths


def load_models(root: Path | str, names=SPEED_MODELS) -> dict[str, Surrogate]:
    """The surrogates saved by :func:`save_models` (FileNotFoundError naming the stage if missing); ``names``
    defaults to the six the speed benchmark rewrites (:data:`SPEED_MODELS`)."""
    out = {}
    for name in names:
        path = Path(root) / SURROGATE_DIR / f"{name}.pt"
        if not path.exists():
            raise FileNotFoundError(f"{path} is missing: run the r2_20_lane_surrogates stage "
                                    f"(notebooks/r2/20_lane_surrogates.ipynb) with output_root={str(root)!r} first")
        rec = torch.load(path, weights_only=True)
        model = make_surrogate(rec["surrogate"], rec["n_past"], rec["n_future"], rec["n_robots"],
                               scaler=Scaler(**rec["scaler"]), **rec.get("config", {}))
        model.load_state_dict(rec["state_dict"])
        out[name] = model.eval()
    return out


# -- Table 6.1 and metrics --------------------------------------------------------------------------
def table_6_1(summary: pd.DataFrame, times: pd.DataFrame, sim_ref: dict) -> pd.DataFrame:
    """Table 6.1 rows ``WeBots`` (our PyBullet simulator), MLP, CNN, LSTM (R2's reading: ``lstm_matrix``), GNN: GCN,
    GNN: GAT (:data:`THESIS`): the paper's columns
    ``open_loop`` (our verdict against constant velocity; the laxer one against standing still is
    ``open_loop_vs_stand_still``), ``closed_loop`` (our verdicts; the simulator's closed loop is the verdict on its perturbed
    re-run, :func:`simulator_reference`, its open loop the "reference"), ``training_time_min`` (mean over seeds),
    ``simulation_time_s`` (one scenario of ``times``' steps) and our extras (epochs run and best epoch, means over seeds)."""
    base = summary[summary["variant"] == "baseline"].set_index("surrogate")
    t = times.set_index("model")
    sim = t.loc[SIMULATOR_KEY]
    rows = [{"model": SIMULATOR_KEY, "open_loop": "reference",
             "closed_loop": closed_loop_verdict(sim_ref["closed_lane_acc"], sim_ref["closed_ade_m"]),
             "training_time_min": np.nan, "simulation_time_s": sim["single_s"], "closed_ade_m": sim_ref["closed_ade_m"],
             "closed_fde_m": sim_ref["closed_fde_m"], "closed_lane_acc": sim_ref["closed_lane_acc"],
             "closed_heading_err_rad": sim_ref["closed_heading_err_rad"], "batched_per_scene_s": sim["batched_per_scene_s"],
             "speedup_single": 1.0, "speedup_batched": 1.0, "graph_s": 0.0, "graph_share": 0.0, "timed_steps": int(sim["steps"])}]
    for name in THESIS:
        b, tm = base.loc[name], t.loc[MODEL_KEYS[name]]
        rows.append({"model": MODEL_KEYS[name], "open_loop": b["open_verdict_vs_constant_velocity"],
                     "open_loop_vs_stand_still": b["open_verdict"], "closed_loop": b["closed_verdict"],
                     "training_time_min": b["train_s"] / 60.0, "simulation_time_s": tm["single_s"],
                     "open_ade_m": b["open_ade_m"], "open_fde_m": b["open_fde_m"], "closed_ade_m": b["closed_ade_m"],
                     "closed_fde_m": b["closed_fde_m"], "closed_lane_acc": b["closed_lane_acc"],
                     "closed_heading_err_rad": b["closed_heading_err_rad"], "n_seeds": int(b["n_seeds"]),
                     "batched_per_scene_s": tm["batched_per_scene_s"], "speedup_single": tm["speedup_single"],
                     "speedup_batched": tm["speedup_batched"], "graph_s": tm["single_graph_s"],
                     "graph_share": tm["graph_share_single"], "timed_steps": int(tm["steps"]),
                     "epochs_run": b["epochs_run"], "best_epoch": b["best_epoch"],
                     "closed_lateral_offset_m": b["closed_lateral_offset_m"]})
    cols = ["model", "open_loop", "closed_loop", "training_time_min", "simulation_time_s", "open_loop_vs_stand_still",
            "epochs_run", "best_epoch", "open_ade_m", "open_fde_m", "closed_lateral_offset_m",
            "closed_ade_m", "closed_fde_m", "closed_lane_acc", "closed_heading_err_rad", "n_seeds", "batched_per_scene_s",
            "speedup_single", "speedup_batched", "graph_s", "graph_share", "timed_steps"]
    return pd.DataFrame(rows)[cols]


def _aggregates(m: dict, names, suffix: str) -> None:
    """The counts and extremes over the rows ``names`` into ``m`` (``<aggregate><suffix>``)."""
    m[f"n_open_ok{suffix}"] = sum(m[f"{n}_open_ok"] for n in names)
    m[f"n_open_ok_vs_constant_velocity{suffix}"] = sum(m[f"{n}_open_ok_vs_constant_velocity"] for n in names)
    for stem in BASELINE_STEMS.values():
        m[f"min_open_ade_over_{stem}{suffix}"] = min(m[f"{n}_open_ade_over_{stem}"] for n in names)
    m[f"max_open_ade_over_constant_velocity{suffix}"] = max(m[f"{n}_open_ade_over_constant_velocity"] for n in names)
    m[f"n_closed_faithful{suffix}"] = sum(m[f"{n}_faithful"] for n in names)
    m[f"min_closed_over_open_ade{suffix}"] = min(m[f"{n}_closed_over_open_ade"] for n in names)
    m[f"max_closed_lane_acc{suffix}"] = max(m[f"{n}_closed_lane_acc"] for n in names)
    m[f"min_closed_ade_m{suffix}"] = min(m[f"{n}_closed_ade_m"] for n in names)
    m[f"min_closed_lateral_offset_m{suffix}"] = min(m[f"{n}_closed_lateral_offset_m"] for n in names)
    m[f"min_closed_abs_phase_err_m{suffix}"] = min(m[f"{n}_closed_abs_phase_err_m"] for n in names)


def metrics(params: LaneSurrogatesParams, summary: pd.DataFrame, fix_summary: pd.DataFrame, cv_sum: pd.DataFrame,
            baselines: pd.DataFrame, fix_names: list[str], sim_ref: dict) -> dict:
    """Result numbers (names used by data/claims/registry.csv; the wall-clock ones are :func:`timing_metrics`'s);
    verdicts as 0/1 flags. ``rl_il_open_loop_compared`` is 0: R2's comparison with RL / imitation learning
    (chapter 6) is not part of this stage.

    Per model of :data:`MODELS`: ``<name>_<metric>`` (``lstm_*`` is the per-robot LSTM, as before issue 13;
    ``lstm_matrix_*`` R2's LSTM). Aggregates without a suffix run over :data:`LEGACY` (their members before issue
    13), ``*_thesis`` over :data:`THESIS` (Table 6.1's rows), ``extensions_*`` over the extensions. Training:
    ``<name>_epochs_run`` / ``_best_epoch`` / ``_stopped_early_share`` (means over seeds) and the GAT schedule.
    The fix grid: :func:`fix_metrics`."""
    b = summary[summary["variant"] == "baseline"].set_index("surrogate")
    n, mm = chosen_nm(cv_sum)
    m: dict = {"chosen_n_past": n, "chosen_n_future": mm, "cv_grid_points": len(cv_sum),
               "timed_steps": params.timing_steps, "timed_scenes": params.timing_scenes,
               "closed_loop_max_ade_bound_m": CLOSED_LOOP_MAX_ADE_M, "closed_loop_min_lane_acc": CLOSED_LOOP_MIN_LANE_ACC,
               "closed_loop_steps": params.closed_loop_steps, "closed_loop_seconds": params.closed_loop_steps * STEP_S,
               "n_seeds": params.n_seeds, "epochs": params.epochs, "max_epochs": params.epochs,
               "patience": params.patience, "min_rel_improvement": params.min_rel_improvement,
               "gat_epochs": params.gat_epochs, "gat_n_seeds": params.gat_n_seeds, "gat_lr": params.gat_lr,
               "gat_lr_step_epochs": params.gat_lr_step_epochs, "gat_lr_gamma": params.gat_lr_gamma,
               "gat_lr_final": step_decay_lr(params.gat_lr, params.gat_epochs - 1, params.gat_lr_step_epochs,
                                             params.gat_lr_gamma),
               "gat_lr_schedule": f"StepLR(step_size={params.gat_lr_step_epochs} epochs, gamma={params.gat_lr_gamma:g})",
               "knn_k": params.knn_k, "extension_n_past": model_n_past(EXTENSIONS[0], n), "rl_il_open_loop_compared": 0}
    for name in MODELS:
        r = b.loc[name]
        m.update({f"{name}_open_ade_m": r["open_ade_m"], f"{name}_open_fde_m": r["open_fde_m"],
                  f"{name}_open_still_ade_m": r["open_still_ade_m"],
                  f"{name}_closed_ade_m": r["closed_ade_m"], f"{name}_closed_fde_m": r["closed_fde_m"],
                  f"{name}_closed_lane_acc": r["closed_lane_acc"], f"{name}_closed_heading_err_rad": r["closed_heading_err_rad"],
                  f"{name}_closed_finite_share": r["closed_finite_share"],
                  f"{name}_closed_over_open_ade": r["closed_ade_m"] / r["open_ade_m"],
                  f"{name}_open_ok": int(r["open_verdict"] == "~"), f"{name}_faithful": int(r["closed_verdict"] == "yes"),
                  f"{name}_epochs_run": r["epochs_run"], f"{name}_best_epoch": r["best_epoch"],
                  f"{name}_stopped_early_share": r["stopped_early"]})
        for stem in BASELINE_STEMS.values():
            m[f"{name}_open_ade_over_{stem}"] = r[f"open_ade_over_{stem}"]
        m[f"{name}_open_ok_vs_constant_velocity"] = int(r["open_verdict_vs_constant_velocity"] == "~")
        m.update({f"{name}_{c}": r[c] for c in SEPARATING_COLUMNS})
    _aggregates(m, LEGACY, "")
    _aggregates(m, THESIS, "_thesis")
    m["min_epochs_run_thesis"] = min(m[f"{n}_epochs_run"] for n in THESIS)
    m["n_extensions_open_ok_vs_constant_velocity"] = sum(m[f"{n}_open_ok_vs_constant_velocity"] for n in EXTENSIONS)
    m["extensions_min_open_ade_over_constant_velocity"] = min(m[f"{n}_open_ade_over_constant_velocity"] for n in EXTENSIONS)
    m["extensions_min_closed_lateral_offset_m"] = min(m[f"{n}_closed_lateral_offset_m"] for n in EXTENSIONS)
    m["extensions_max_closed_lane_acc"] = max(m[f"{n}_closed_lane_acc"] for n in EXTENSIONS)
    m["extensions_min_closed_abs_phase_err_m"] = min(m[f"{n}_closed_abs_phase_err_m"] for n in EXTENSIONS)
    m["extension_beats_thesis_closed_lateral_offset"] = int(m["extensions_min_closed_lateral_offset_m"]
                                                            < m["min_closed_lateral_offset_m_thesis"])
    m["knn_minus_residual_closed_lateral_offset_m"] = (m["knn_residual_mlp_closed_lateral_offset_m"]
                                                       - m["residual_mlp_closed_lateral_offset_m"])
    m["gat_minus_gcn_closed_ade_m"] = m["gat_closed_ade_m"] - m["gcn_closed_ade_m"]
    m["gat_minus_gcn_closed_lane_acc"] = m["gat_closed_lane_acc"] - m["gcn_closed_lane_acc"]
    m["gat_minus_gcn_closed_lateral_offset_m"] = m["gat_closed_lateral_offset_m"] - m["gcn_closed_lateral_offset_m"]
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
                                                for n in LEGACY)
    m["n_closed_ade_beats_best_baseline_thesis"] = sum(int(m[f"{n}_closed_ade_m"] < m["best_baseline_closed_ade_m"])
                                                       for n in THESIS)
    m["truth_closed_lateral_offset_m"] = bl.loc[GROUND_TRUTH_ROW, "closed_lateral_offset_m"]
    m["truth_closed_near_collision_pairs"] = bl.loc[GROUND_TRUTH_ROW, "closed_near_collision_pairs"]
    m["simulator_perturbed_closed_ade_m"] = sim_ref["closed_ade_m"]
    m["simulator_perturbed_closed_lane_acc"] = sim_ref["closed_lane_acc"]
    m["simulator_faithful"] = int(closed_loop_verdict(sim_ref["closed_lane_acc"], sim_ref["closed_ade_m"]) == "yes")
    m["min_closed_ade_over_simulator"] = m["min_closed_ade_m"] / sim_ref["closed_ade_m"] if sim_ref["closed_ade_m"] > 0 else math.inf
    m.update(fix_metrics(fix_summary, summary, fix_names))
    # named after the registry's metrics (R2-11, 12); the thesis twin reads R2's LSTM (lstm_matrix)
    m["closed_loop_error_growth_mlp_cnn_lstm"] = min(m[f"{n}_closed_over_open_ade"] for n in NON_GRAPH)
    m["closed_loop_error_growth_mlp_cnn_lstm_matrix"] = min(m[f"{n}_closed_over_open_ade"] for n in THESIS_NON_GRAPH)
    m["closed_loop_error_gat"] = m["gat_closed_ade_m"]
    m["closed_loop_ok_surrogates"] = m["n_closed_faithful"]
    return _plain(m)


#: per-cell metrics of the fix grid (``fix_<name>_<cell>_<key>``)
FIX_METRICS = ("closed_ade_m", "closed_lane_acc", "closed_lateral_offset_m", "closed_off_track_share",
               "closed_abs_phase_err_m", "closed_speed_err_mps", "open_ade_over_constant_velocity")


def fix_metrics(fix_summary: pd.DataFrame, summary: pd.DataFrame, fix_names: list[str]) -> dict:
    """The fix grid's numbers: per cell ``fix_<name>_<cell>_<metric>`` (:func:`cell_tag`); per model the selected
    cell's (:func:`selected_cells`) ``fix_<name>_*`` beside its baseline's ``fix_<name>_base_*`` (the first non-graph
    model also as the legacy ``fix_non_graph_*``); the aggregates of the selected cells (``fix_closed_lane_acc``,
    ``fix_n_faithful``, ...) and of the whole grid (``fix_grid_*``)."""
    b = summary[summary["variant"] == "baseline"].set_index("surrogate")
    chosen = selected_cells(fix_summary)
    f = fix_summary.set_index(["surrogate", "cell"])
    non_graph = [n for n in fix_names if n not in GRAPH]
    m: dict = {"fix_non_graph_model": non_graph[0] if non_graph else "", "fix_grid_cells": len(fix_summary),
               "fix_grid_models": len(fix_names), "fix_horizon_max": int(fix_summary["horizon"].max()),
               "fix_horizon_min": int(fix_summary["horizon"].min()), "fix_noise_m_max": float(fix_summary["noise_m"].max()),
               "fix_noise_rad_max": float(fix_summary["noise_rad"].max())}
    for (name, tag), r in f.iterrows():
        pre = f"fix_{name}_{tag}"
        m.update({f"{pre}_{k}": r[k] for k in FIX_METRICS})
        m[f"{pre}_faithful"] = int(r["closed_verdict"] == "yes")
        m[f"{pre}_open_ok_vs_constant_velocity"] = int(r["open_verdict_vs_constant_velocity"] == "~")
        m[f"{pre}_closed_lateral_offset_over_base"] = _ratio(r["closed_lateral_offset_m"], b.loc[name, "closed_lateral_offset_m"])
    for name in fix_names:
        r = f.loc[(name, chosen[name])]
        for tag in [name] + (["non_graph"] if non_graph and name == non_graph[0] else []):
            m.update({f"fix_{tag}_closed_ade_m": r["closed_ade_m"], f"fix_{tag}_closed_lane_acc": r["closed_lane_acc"],
                      f"fix_{tag}_closed_lateral_offset_m": r["closed_lateral_offset_m"],
                      f"fix_{tag}_faithful": int(r["closed_verdict"] == "yes"),
                      f"fix_{tag}_base_closed_ade_m": b.loc[name, "closed_ade_m"],
                      f"fix_{tag}_base_closed_lane_acc": b.loc[name, "closed_lane_acc"],
                      f"fix_{tag}_base_closed_lateral_offset_m": b.loc[name, "closed_lateral_offset_m"],
                      f"fix_{tag}_closed_ade_ratio": _ratio(r["closed_ade_m"], b.loc[name, "closed_ade_m"]),
                      f"fix_{tag}_closed_lateral_offset_ratio": _ratio(r["closed_lateral_offset_m"],
                                                                       b.loc[name, "closed_lateral_offset_m"])})
        m[f"fix_{name}_selected_cell"] = chosen[name]
        m[f"fix_{name}_selected_noise_m"] = float(r["noise_m"])
        m[f"fix_{name}_selected_horizon"] = int(r["horizon"])
    sel = {n: f.loc[(n, chosen[n])] for n in fix_names}
    m["fix_closed_lane_acc"] = max(r["closed_lane_acc"] for r in sel.values())
    m["fix_closed_ade_m"] = min(_inf(r["closed_ade_m"]) for r in sel.values())
    m["fix_closed_lateral_offset_m"] = min(_inf(r["closed_lateral_offset_m"]) for r in sel.values())
    m["fix_n_faithful"] = sum(int(r["closed_verdict"] == "yes") for r in sel.values())
    m["fix_improves_closed_ade"] = int(all(r["closed_ade_m"] < b.loc[n, "closed_ade_m"] for n, r in sel.items()))
    m["fix_improves_closed_lateral_offset"] = int(all(r["closed_lateral_offset_m"] < b.loc[n, "closed_lateral_offset_m"]
                                                      for n, r in sel.items()))
    lat = fix_summary["closed_lateral_offset_m"].to_numpy(float)
    base_lat = fix_summary["surrogate"].map(b["closed_lateral_offset_m"]).to_numpy(float)
    m["fix_grid_n_improves_lateral_offset"] = int(np.sum(lat < base_lat))
    m["fix_grid_best_closed_lane_acc"] = float(fix_summary["closed_lane_acc"].max())
    m["fix_grid_min_closed_lateral_offset_m"] = float(np.min(np.where(np.isfinite(lat), lat, np.inf)))
    m["fix_grid_n_faithful"] = int((fix_summary["closed_verdict"] == "yes").sum())
    return m


#: the models :func:`timing_metrics` reports (R2's rows and the per-robot LSTM; the extensions are not timed)
TIMED = ("mlp", "cnn", "lstm_matrix", "lstm", "gcn", "gat")


def timing_metrics(summary: pd.DataFrame, times: pd.DataFrame) -> dict:
    """Wall-clock numbers for ``Run.timings`` (names used by data/claims/registry.csv): training seconds, minutes and
    seconds per epoch (mean over seeds; every trained model, the extensions included), the simulator's and each timed
    surrogate's (:data:`TIMED`) seconds per ``timing_steps`` scenario alone and batched, speed-ups (simulator s over
    surrogate s) and GNN graph-building seconds and shares, from :func:`timing`. Aggregates without a suffix run over
    :data:`LEGACY`, ``*_thesis`` over :data:`THESIS`."""
    b = summary[summary["variant"] == "baseline"].set_index("surrogate")
    t = times.set_index("surrogate")
    m: dict = {"simulator_s_single": times.iloc[0]["single_s"]}
    for name in b.index:
        m.update({f"{name}_train_s": b.loc[name, "train_s"], f"{name}_train_min": b.loc[name, "train_s"] / 60.0,
                  f"{name}_train_s_per_epoch": b.loc[name, "train_s"] / b.loc[name, "epochs_run"]})
    for name in TIMED:
        r = t.loc[name]
        m.update({f"{name}_sim_s_single": r["single_s"], f"{name}_sim_s_batched_per_scene": r["batched_per_scene_s"],
                  f"{name}_speedup_single": r["speedup_single"], f"{name}_speedup_batched": r["speedup_batched"],
                  f"{name}_graph_s_single": r["single_graph_s"], f"{name}_graph_share": r["graph_share_single"]})
    m["gnn_graph_share"] = float(np.mean([m[f"{n}_graph_share"] for n in GRAPH]))
    m["gnn_graph_share_min"] = min(m[f"{n}_graph_share"] for n in GRAPH)
    m["min_speedup_single_non_graph"] = min(m[f"{n}_speedup_single"] for n in NON_GRAPH)
    m["min_speedup_single_gnn"] = min(m[f"{n}_speedup_single"] for n in GRAPH)
    for names, suffix in ((LEGACY, ""), (THESIS, "_thesis")):
        m[f"min_speedup_single{suffix}"] = min(m[f"{n}_speedup_single"] for n in names)
        m[f"max_speedup_single{suffix}"] = max(m[f"{n}_speedup_single"] for n in names)
        m[f"min_speedup_batched{suffix}"] = min(m[f"{n}_speedup_batched"] for n in names)
        m[f"train_time_min_surrogates_max{suffix}"] = max(m[f"{n}_train_min"] for n in names)
        m[f"sim_time_s_surrogates_max{suffix}"] = max(m[f"{n}_sim_s_single"] for n in names)
    m["gnn_over_mlp_time_max"] = max(m[f"{n}_sim_s_single"] for n in GRAPH) / m["mlp_sim_s_single"]
    # named after the registry's metrics (R2-10, 14, 28); train_time_min_thesis_max is R2-28's thesis twin
    m["train_time_s_mlp"] = m["mlp_train_s"]
    m["train_time_min_thesis_max"] = m["train_time_min_surrogates_max_thesis"]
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
    """Training (solid) and validation (dashed) loss per epoch of every surrogate's first seed (scaled-target MSE);
    a dot marks the best validation epoch (the weights kept by early stopping)."""
    seen = set()
    for (name, seed, *_), rec in records.items():
        if name in seen:
            continue
        seen.add(name)
        ep = np.arange(1, len(rec.train_loss) + 1)
        label = MODEL_KEYS.get(name, name)
        axes.plot(ep, rec.train_loss, color=COLORS.get(name, "k"), label=f"{label} train (seed {seed})")
        if rec.val_loss:
            axes.plot(ep, rec.val_loss, color=COLORS.get(name, "k"), ls="--", label=f"{label} val")
            if rec.best_epoch:
                axes.plot(rec.best_epoch, rec.val_loss[rec.best_epoch - 1], "o", color=COLORS.get(name, "k"), ms=4)
    axes.set_xscale("log")
    return _log_axes(axes, "epoch (log scale)", "MSE of min-max scaled deltas (dimensionless)", ncol=2)


def plot_extensions(axes, open_tab: pd.DataFrame, closed: pd.DataFrame):
    """Left: one-step open-loop ADE over constant velocity's (log scale; 1 = constant velocity) of every model row and
    the baselines (:func:`open_loop_table`); right: their closed-loop lateral offset from the lane centre (m) with 95 %
    half-widths over seeds (:func:`closed_loop_table`). The extension rows (``ext:``) are hatched."""
    names = {v: k for k, v in MODEL_KEYS.items()}
    ax_o, ax_c = axes
    for ax, tab, col, err in ((ax_o, open_tab, "open_ade_over_constant_velocity", None),
                              (ax_c, closed, "closed_lateral_offset_m", "closed_lateral_offset_m_ci95")):
        rows = tab[tab["variant"].isin(("baseline", "extrapolation"))].reset_index(drop=True)
        x = np.arange(len(rows))
        colors = [COLORS.get(names.get(m, m.removeprefix("baseline: ")), "0.5") for m in rows["model"]]
        yerr = np.nan_to_num(rows[err].to_numpy(float)) if err in rows else None
        bars = ax.bar(x, rows[col].to_numpy(float), color=colors, yerr=yerr, capsize=2)
        for bar, m in zip(bars, rows["model"]):
            if str(m).startswith("ext:"):
                bar.set_hatch("//")
        ax.set_xticks(x, [str(m).replace("baseline: ", "").replace(" (", "\n(") for m in rows["model"]], rotation=60,
                      ha="right", fontsize=7)
        ax.grid(alpha=0.3, axis="y")
    ax_o.axhline(1.0, color="k", lw=0.8, ls=":", label="constant velocity")
    ax_o.set_yscale("log")
    ax_o.set_ylabel("one-step ADE / constant velocity's")
    ax_o.legend(fontsize=7)
    ax_c.set_ylabel("closed-loop lateral offset from the lane centre (m)")
    return axes


def plot_fix_grid(axes, fix_tab: pd.DataFrame):
    """Per fixed model (one panel each): the closed-loop lateral offset (m) of its baseline and every grid cell
    (noise level x rollout horizon), 95 % half-widths over seeds, the validation-selected cell outlined, and the
    closed-loop lane accuracy written above each bar."""
    for ax, (model, g) in zip(np.atleast_1d(axes), fix_tab.groupby("model", sort=False)):
        g = g.reset_index(drop=True)
        x = np.arange(len(g))
        err = np.nan_to_num(g["closed_lateral_offset_m_ci95"].to_numpy(float))
        bars = ax.bar(x, g["closed_lateral_offset_m"], yerr=err, capsize=2,
                      color=["0.6" if v == "baseline" else "tab:green" for v in g["variant"]])
        for bar, sel, acc in zip(bars, g["selected"], g["closed_lane_acc"]):
            if sel:
                bar.set_edgecolor("k")
                bar.set_linewidth(1.8)
            ax.text(bar.get_x() + bar.get_width() / 2, bar.get_height() * 1.02, f"lane\n{acc:.2f}", ha="center",
                    va="bottom", fontsize=6.5)
        labels = ["baseline" if v == "baseline" else f"{1e3 * a:.0f} mm / {1e3 * b:.0f} mrad\n{int(h)} steps"
                  for v, a, b, h in zip(g["variant"], g["noise_m"], g["noise_rad"], g["horizon"])]
        ax.set_xticks(x, labels, fontsize=7)
        top = np.nanmax(np.where(np.isfinite(g["closed_lateral_offset_m"]), g["closed_lateral_offset_m"] + err, np.nan))
        if np.isfinite(top) and top > 0:
            ax.set_ylim(0, 1.25 * top)                     # room for the lane-accuracy labels
        ax.set_ylabel("closed-loop lateral offset (m)")
        ax.set_title(f"{model}: noise x rollout horizon (outlined: selected on val)", fontsize=9)
        ax.grid(alpha=0.3, axis="y")
    return axes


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
