"""R2 chapter 2: the lane-driving dataset, its ranges, distributions and section 2.4 preprocessing
(notebook ``r2/10_lane_dataset``).

R2's dataset comes from a Webots world of 20 robots on a multi-lane track (3712 steps of 32 ms). Ours
comes from the PyBullet stand-in :mod:`reprolib.lane`: ``n_scenarios`` independent scenarios (start
lanes, positions and per-robot behaviour drawn from one seed each), one ``.npz`` file per scenario
under ``data/r2/lane_runs/`` (format ``reprolib.lane/1``, see :mod:`reprolib.lane.dataset`).

- Table 2.1 / 2.2: min, max, range of x, y (m), theta (rad) and of the per-step changes delta_x,
  delta_y (m per 32 ms step), delta_theta (rad per step, wrapped), over every scenario, step and robot.
- Figures 2.2 / 2.3: histograms of the positions and of the deltas (plus the measured speed, m/s);
  "balanced" is measured by ``peak_to_mean`` (fullest of :data:`HIST_BINS` bins over the mean bin,
  1 = uniform) and ``normalized_entropy`` (Shannon entropy of the bins over log(bins), 1 = uniform).
- Section 2.4: scenario-level train/val/test split, min-max bounds of the training scenarios, and the
  FSM-state classes before/after :func:`~reprolib.lane.dataset.downsample_majority` (our reading of
  "classes": the report does not say which classes are skewed; the FSM state is the only label).
- Wall-clock numbers (PyBullet seconds, real-time factor) differ on every run, so they sit in the
  ``r2_dataset_scenarios_timing`` table and :func:`timing_metrics`, never in a result table or the
  results metrics (:func:`split_timing`): the same seed gives byte-identical results.

Seeds: scenario ``i`` uses ``SeedSequence([seed, 0, i])``, the split ``[seed, 2]``, the down-sampling
``[seed, 1]`` (see :func:`stream_seed`).
"""
from __future__ import annotations

import math
import os
import re
import time
from pathlib import Path
from typing import Annotated, Sequence

import numpy as np
import pandas as pd
from pydantic import Field, NonNegativeInt, PositiveInt

from ..lane.simulator import LaneScenario, real_time_factor, simulate
from ..lane.track import Track
from ..lane.dataset import (delta_ranges, deltas, downsample_majority, load_run, minmax_scale,
                            position_ranges, save_run, scenario_from_dataset, split_by_scenario)
from ..pipeline.artifacts import atomic_path
from ..pipeline.params import notebook_params
from ..pipeline.provenance import PROJECT_ROOT

DATA_DIR = "data/r2/lane_runs"
PREPROCESSING = "r2/lane_preprocessing"           # Run.arrays name -> data/r2/lane_preprocessing.npz
GIF = "reports/figures/r2_lane_scenario.gif"
SPLITS = ("train", "val", "test")
SPLIT_FRACTIONS = (0.7, 0.15, 0.15)
HIST_BINS = 50
BALANCED_PEAK_TO_MEAN = 2.0    # "balanced": no bin holds more than twice the uniform share
POSITION_VARIABLES = ("x", "y", "theta")          # spelled as in the paper CSVs (Table 2.1)
DELTA_VARIABLES = ("delta_x", "delta_y", "delta_theta")   # ... and Table 2.2
UNITS = {"x": "m", "y": "m", "theta": "rad", "delta_x": "m/step", "delta_y": "m/step",
         "delta_theta": "rad/step", "speed": "m/s"}
STATE_COLORS = {"CRUISE": "tab:blue", "FOLLOW": "tab:orange", "CHANGE_LEFT": "tab:green",
                "CHANGE_RIGHT": "tab:red", "RETURN": "tab:purple"}
MIN_SPACING = 0.4              # m, LaneScenario.from_seed's default start spacing
# every robot fits whatever lanes it draws: the shortest lane holds this many at MIN_SPACING
MAX_ROBOTS = int(min(Track().lane_length(d) for d in Track().lane_offsets) // MIN_SPACING)
_SCENARIO_FILE = re.compile(r"scenario_(\d+)\.npz(\.prov\.json)?")
#: wall-clock columns (s, or simulated over wall s) of the R2 tables; :func:`split_timing` moves them out
TIMING_COLUMNS = ("wall_time_s", "setup_s", "real_time_factor", "train_s", "train_s_std")
#: the metrics of Tables 2.1 / 2.2, Figure 2.2's balance and section 2.4's skew (claims R2-03..09, R2-34)
HEADLINE = ("x_range", "y_range", "delta_x_range", "delta_y_range", "x_peak_to_mean",
            "state_majority_over_minority_before")


@notebook_params
class LaneDatasetParams:
    seed: NonNegativeInt = 0                # root seed of every scenario, the split and the down-sampling
    n_scenarios: PositiveInt = 3            # independent scenarios (runs)
    n_steps: Annotated[int, Field(ge=2)] = 200   # control steps of 32 ms per scenario (paper: 3712)
    n_robots: Annotated[int, Field(ge=1, le=MAX_ROBOTS)] = 20   # robots per scenario (paper: 20)
    lane_changes: bool = True               # MOBIL lane changes on
    output_root: str = "scratch"            # "." in the DVC stage; interactive runs never overwrite data/


def stream_seed(seed: int, *stream: int) -> int:
    """A derived seed (uint32 as int) for one random stream of the stage: ``SeedSequence([seed, *stream])``."""
    return int(np.random.SeedSequence([int(seed), *map(int, stream)]).generate_state(1)[0])


def scenario_seed(seed: int, index: int) -> int:
    """The seed of scenario ``index`` (``LaneScenario.from_seed``)."""
    return stream_seed(seed, 0, index)


def scenario_file(index: int) -> str:
    return f"scenario_{index:03d}.npz"


def scenario_path(root: Path | str, index: int) -> Path:
    return Path(root) / DATA_DIR / scenario_file(index)


def scenario_split(params) -> dict:
    """``{"train"|"val"|"test": [scenario indices]}`` (whole scenarios, :data:`SPLIT_FRACTIONS`)."""
    return split_by_scenario(range(params.n_scenarios), SPLIT_FRACTIONS, seed=stream_seed(params.seed, 2))


def lane_change_count(run) -> int:
    """Lane changes started in a run: steps where a robot's target lane differs from the step before."""
    return int(np.count_nonzero(np.diff(np.asarray(run["target_lane"]), axis=0)))


def split_timing(df: pd.DataFrame, keys: Sequence[str]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``df`` without its wall-clock :data:`TIMING_COLUMNS` (the result table, the same bytes on every
    rerun) and those columns beside the identifying ``keys`` (its ``<name>_timing`` twin)."""
    timed = [c for c in df.columns if c in TIMING_COLUMNS]
    return df.drop(columns=timed), df[list(keys) + timed]


def generate(params, run=None, progress: bool = False) -> pd.DataFrame:
    """Simulate and save every scenario; return the scenarios table (one row per scenario, results and
    wall-clock columns: :func:`split_timing` separates them).

    Each scenario is written atomically to ``<output_root>/data/r2/lane_runs/scenario_XXX.npz`` (and
    stamped with ``run.stamp`` when a :class:`~reprolib.pipeline.Run` is given); scenario files left by
    an earlier, larger run are removed first. Columns: ``scenario, file, seed, split, n_steps,
    n_robots, sim_time_s, wall_time_s`` (the control loop), ``setup_s`` (PyBullet world building),
    ``real_time_factor`` (sim_time_s / wall_time_s) and ``n_lane_changes``.
    """
    data_dir = Path(params.output_root) / DATA_DIR
    data_dir.mkdir(parents=True, exist_ok=True)
    for stale in data_dir.iterdir():
        m = _SCENARIO_FILE.fullmatch(stale.name)
        if m and int(m.group(1)) >= params.n_scenarios:
            stale.unlink()
    split_of = {i: name for name, ids in scenario_split(params).items() for i in ids}
    rows = []
    for i in range(params.n_scenarios):
        seed = scenario_seed(params.seed, i)
        scenario = LaneScenario.from_seed(seed, n_robots=params.n_robots, lane_changes=params.lane_changes,
                                          min_spacing=MIN_SPACING)
        start = time.perf_counter()
        result = simulate(scenario, params.n_steps, progress=progress)
        total = time.perf_counter() - start
        path = save_run(scenario_path(params.output_root, i), result, scenario)
        if run is not None:
            run.stamp(path, scenario=i, scenario_seed=seed, wall_time_s=round(result["wall_time"], 3))
        rows.append({"scenario": i, "file": scenario_file(i), "seed": seed, "split": split_of[i],
                     "n_steps": params.n_steps, "n_robots": params.n_robots,
                     "sim_time_s": params.n_steps * result["control_dt"],
                     "wall_time_s": round(result["wall_time"], 3), "setup_s": round(total - result["wall_time"], 3),
                     "real_time_factor": round(real_time_factor(result, result["control_dt"]), 3),
                     "n_lane_changes": lane_change_count(result)})
    return pd.DataFrame(rows)


def load_runs(root: Path | str, scenarios: pd.DataFrame) -> list[dict]:
    """The scenario files listed in a scenarios table, schema-checked on load (:func:`load_run`)."""
    return [load_run(Path(root) / DATA_DIR / f) for f in scenarios["file"]]


# -- Tables 2.1 / 2.2 -------------------------------------------------------------------------------
def table_2_1(runs) -> pd.DataFrame:
    """Table 2.1 (``variable`` x, y, theta; ``min``, ``max``, ``range``; plus ``unit``)."""
    return position_ranges(runs).assign(unit=lambda d: d["variable"].map(UNITS))


def table_2_2(runs) -> pd.DataFrame:
    """Table 2.2 (``variable`` delta_x, delta_y, delta_theta per 32 ms step; plus ``unit``)."""
    return delta_ranges(runs).assign(unit=lambda d: d["variable"].map(UNITS))


def beside_paper(name: str, ours: pd.DataFrame) -> pd.DataFrame:
    """Our table beside the published one ``data/paper_values/<name>.csv`` (as the report shows it)."""
    import yaml

    from ..pipeline.paper_values import paper_beside_ours

    paper_dir = PROJECT_ROOT / "data/paper_values"
    spec = yaml.safe_load((paper_dir / "tables.yaml").read_text())[name]
    paper = pd.read_csv(paper_dir / f"{name}.csv", dtype=str, keep_default_na=False)
    return paper_beside_ours(paper, ours, spec["keys"], spec["metrics"])


# -- Figures 2.2 / 2.3 ------------------------------------------------------------------------------
def distribution_values(runs) -> dict:
    """Flattened samples of every variable of Figures 2.2 / 2.3: positions and speed over all steps,
    deltas over all consecutive step pairs (within each run)."""
    d = np.concatenate([deltas(r).reshape(-1, 3) for r in runs])
    values = {k: np.concatenate([np.ravel(r[k]) for r in runs]) for k in POSITION_VARIABLES}
    values.update({k: d[:, j] for j, k in enumerate(DELTA_VARIABLES)})
    values["speed"] = np.concatenate([np.ravel(r["speed"]) for r in runs])
    return values


def histogram_table(values: dict, bins: int = HIST_BINS) -> pd.DataFrame:
    """Long table ``variable, bin_lo, bin_hi, count, density`` (``bins`` equal bins over each
    variable's own min..max; theta over [-pi, pi))."""
    frames = []
    for name, v in values.items():
        rng = (-np.pi, np.pi) if name == "theta" else None
        counts, edges = np.histogram(v, bins=bins, range=rng)
        width = np.diff(edges)
        frames.append(pd.DataFrame({"variable": name, "bin_lo": edges[:-1], "bin_hi": edges[1:], "count": counts,
                                    "density": counts / (counts.sum() * np.where(width > 0, width, 1.0))}))
    return pd.concat(frames, ignore_index=True)


def balance_table(hist: pd.DataFrame) -> pd.DataFrame:
    """Per variable: ``peak_to_mean`` (fullest bin / mean bin, 1 = uniform), ``normalized_entropy``
    (1 = uniform) and ``balanced`` (peak_to_mean <= :data:`BALANCED_PEAK_TO_MEAN`)."""
    rows = []
    for name, g in hist.groupby("variable", sort=False):
        c = g["count"].to_numpy(dtype=float)
        p = c[c > 0] / c.sum()
        rows.append({"variable": name, "unit": UNITS.get(name, ""), "bins": len(c),
                     "peak_to_mean": float(c.max() / c.mean()),
                     "normalized_entropy": float(-(p * np.log(p)).sum() / np.log(len(c)))})
    df = pd.DataFrame(rows)
    df["balanced"] = df["peak_to_mean"] <= BALANCED_PEAK_TO_MEAN
    return df


def plot_histograms(axes, hist: pd.DataFrame, variables, balance: pd.DataFrame | None = None):
    """One density histogram per variable (labelled with its unit); titles give peak/mean."""
    peak = {} if balance is None else dict(zip(balance["variable"], balance["peak_to_mean"]))
    for ax, name in zip(np.ravel(axes), variables):
        g = hist[hist["variable"] == name]
        edges = np.append(g["bin_lo"].to_numpy(), g["bin_hi"].to_numpy()[-1])
        ax.stairs(g["density"].to_numpy(), edges, fill=True, color="tab:blue", alpha=0.7)
        ax.set_xlabel(f"{name} ({UNITS[name]})")
        ax.set_ylabel(f"density (per {UNITS[name]})")
        ax.set_title(name + (f": peak/mean {peak[name]:.2f}" if name in peak else ""), fontsize=10)
        ax.grid(alpha=0.3)
    return axes


# -- section 2.4 ------------------------------------------------------------------------------------
def _samples(runs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Model samples of the runs: position (x, y, theta) at step t, delta t -> t+1 and FSM state at t."""
    pos = np.concatenate([np.stack([r[k][:-1] for k in POSITION_VARIABLES], axis=-1).reshape(-1, 3) for r in runs])
    dl = np.concatenate([deltas(r).reshape(-1, 3) for r in runs])
    state = np.concatenate([np.asarray(r["state"][:-1]).ravel() for r in runs])
    return pos, dl, state


def class_balance(runs, state_names, seed: int) -> tuple[pd.DataFrame, np.ndarray]:
    """FSM-state classes of the samples of ``runs`` before and after :func:`downsample_majority`
    (``seed``): a table ``state, code, n_before, share_before, n_after, share_after`` and the kept
    sample indices. States that never occur have no sample to balance (0 before and after)."""
    _, _, labels = _samples(runs)
    keep = downsample_majority(labels, seed)
    before = np.bincount(labels, minlength=len(state_names))
    after = np.bincount(labels[keep], minlength=len(state_names))
    df = pd.DataFrame({"state": list(state_names), "code": np.arange(len(state_names)), "n_before": before,
                       "share_before": before / max(before.sum(), 1), "n_after": after,
                       "share_after": after / max(after.sum(), 1)})
    return df, keep


def minmax_bounds(runs) -> dict:
    """Section 2.4's min-max scaler fitted on ``runs`` (the training scenarios): per-feature ``lo``/``hi``
    of the positions (x, y in m, theta in rad) and of the deltas (per step)."""
    pos, dl, _ = _samples(runs)
    _, pos_lo, pos_hi = minmax_scale(pos)
    _, dl_lo, dl_hi = minmax_scale(dl)
    return {"position_lo": pos_lo[0], "position_hi": pos_hi[0], "delta_lo": dl_lo[0], "delta_hi": dl_hi[0]}


def share_outside_unit(runs, bounds: dict) -> float:
    """Share of the samples of ``runs`` with a feature outside [0, 1] under ``bounds``."""
    if not runs:
        return float("nan")
    pos, dl, _ = _samples(runs)
    a, _, _ = minmax_scale(pos, bounds["position_lo"], bounds["position_hi"])
    b, _, _ = minmax_scale(dl, bounds["delta_lo"], bounds["delta_hi"])
    outside = np.any((a < 0) | (a > 1), axis=1) | np.any((b < 0) | (b > 1), axis=1)
    return float(outside.mean())


# -- everything the notebook shows ------------------------------------------------------------------
def timing_metrics(scenarios: pd.DataFrame) -> dict:
    """Wall-clock numbers of :func:`generate`'s table (``Run.timings``): real-time factors (simulated over
    wall s of the control loop), the stand-in's wall s for R2's "180 s simulation" (Webots: ~90 s, other
    hardware) and the total wall s of every scenario (world building included)."""
    rtf = scenarios["real_time_factor"]
    return {"real_time_factor_min": float(rtf.min()), "real_time_factor_mean": float(rtf.mean()),
            "real_time_factor_max": float(rtf.max()), "pybullet_wall_s_per_180s_run": float(180.0 / rtf.mean()),
            "wall_time_s_total": float(scenarios["wall_time_s"].sum() + scenarios["setup_s"].sum())}


def analyse(params, scenarios: pd.DataFrame) -> dict:
    """Load the scenarios written by :func:`generate` and build the tables, histograms, class balance,
    min-max bounds and the result metrics (no wall-clock numbers: :func:`timing_metrics`)."""
    runs = load_runs(params.output_root, scenarios)
    state_names = runs[0]["state_names"]
    t21, t22 = table_2_1(runs), table_2_2(runs)
    values = distribution_values(runs)
    hist = histogram_table(values)
    balance = balance_table(hist)
    by_split = {s: [r for r, sp in zip(runs, scenarios["split"]) if sp == s] for s in SPLITS}
    train = by_split["train"] or runs
    classes, keep = class_balance(train, state_names, stream_seed(params.seed, 1))
    bounds = minmax_bounds(train)

    states = np.concatenate([np.ravel(r["state"]) for r in runs])
    counts = np.bincount(states, minlength=len(state_names))
    present = classes[classes["n_before"] > 0]
    n_changes = int(scenarios["n_lane_changes"].sum())
    robot_minutes = float(sum(r["x"].shape[1] * len(r["t"]) * float(r["control_dt"]) for r in runs) / 60.0)
    metrics = {
        "n_scenarios": len(runs),
        "n_steps_per_scenario": int(min(len(r["t"]) for r in runs)),
        "n_robots": int(runs[0]["x"].shape[1]),
        "control_dt_s": float(runs[0]["control_dt"]),
        "scenario_duration_s": float(len(runs[0]["t"]) * float(runs[0]["control_dt"])),
        "n_samples_per_scenario": int(runs[0]["x"].size),
        "n_samples_dataset": int(sum(r["x"].size for r in runs)),
        "n_train_scenarios": len(by_split["train"]), "n_val_scenarios": len(by_split["val"]),
        "n_test_scenarios": len(by_split["test"]),
        "n_lane_changes": n_changes,
        "lane_changes_per_robot_minute": n_changes / robot_minutes,
        "speed_max_m_s": float(values["speed"].max()),
        **{f"share_state_{n.lower()}": float(c / counts.sum()) for n, c in zip(state_names, counts)},
        "state_majority_over_minority_before": float(present["n_before"].max() / present["n_before"].min()),
        "state_majority_over_minority_after": float(present["n_after"].max() / present["n_after"].min()),
        "n_per_class_balanced": int(present["n_after"].min()),
        "balanced_share_kept": float(len(keep) / present["n_before"].sum()),
        "minmax_val_test_share_outside_unit": share_outside_unit(by_split["val"] + by_split["test"], bounds),
    }
    for table in (t21, t22):
        for _, r in table.iterrows():
            metrics.update({f"{r.variable}_min": r["min"], f"{r.variable}_max": r["max"],
                            f"{r.variable}_range": r["range"]})
    for _, r in balance.iterrows():
        metrics[f"{r.variable}_peak_to_mean"] = r.peak_to_mean
        metrics[f"{r.variable}_normalized_entropy"] = r.normalized_entropy
    metrics = {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in metrics.items()}
    preprocessing = {**bounds, "feature_names": np.array(POSITION_VARIABLES),
                     "delta_names": np.array(DELTA_VARIABLES),
                     **{f"{s}_scenarios": np.array([int(i) for i, sp in zip(scenarios["scenario"], scenarios["split"])
                                                    if sp == s], dtype=np.int64) for s in SPLITS}}
    return {"runs": runs, "state_names": state_names, "table_2_1": t21, "table_2_2": t22, "values": values,
            "histograms": hist, "balance": balance, "class_balance": classes, "balanced_index": keep,
            "preprocessing": preprocessing, "metrics": metrics}


# -- rendering --------------------------------------------------------------------------------------
def draw_track(ax, track: Track, n: int = 400):
    """The track: outer/inner edges (solid), lane separators (dotted), equal axes in m."""
    s = np.linspace(0.0, track.perimeter, n)
    w = 0.5 * track.lane_width
    offsets = track.lane_offsets
    for k, d in enumerate(np.concatenate([[offsets[0] - w], offsets + w])):
        x, y, _ = track.pose(s, d)
        edge = k in (0, len(offsets))
        ax.plot(x, y, color="0.3" if edge else "0.7", lw=1.2 if edge else 0.8, ls="-" if edge else ":")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    return ax


def state_colors(codes, state_names) -> list:
    return [STATE_COLORS.get(state_names[int(c)], "black") for c in np.ravel(codes)]


def _legend(ax, state_names):
    for name in state_names:
        ax.scatter([], [], s=25, color=STATE_COLORS.get(name, "black"), label=name.lower().replace("_", " "))
    ax.legend(loc="center", fontsize=7, frameon=False, ncol=1, title="FSM state", title_fontsize=7)


def snapshot(ax, run, step: int):
    """The robots of a loaded run at ``step`` on the track, coloured by FSM state, with heading arrows."""
    T = len(run["t"])
    if not 0 <= step < T:
        raise ValueError(f"step must be in 0..{T - 1}, got {step}")
    draw_track(ax, scenario_from_dataset(run).track)
    x, y, th = run["x"][step], run["y"][step], run["theta"][step]
    colors = state_colors(run["state"][step], run["state_names"])
    ax.quiver(x, y, np.cos(th), np.sin(th), color=colors, scale=30, width=0.004, zorder=3)
    ax.scatter(x, y, s=30, color=colors, edgecolors="k", linewidths=0.4, zorder=4)
    for i in range(len(x)):
        ax.annotate(str(i), (x[i], y[i]), xytext=(3, 3), textcoords="offset points", fontsize=6)
    _legend(ax, run["state_names"])
    ax.set_title(f"t = {float(run['t'][step]):.2f} s (step {step})")
    return ax


def gif_stride(n_steps: int, frames: int) -> int:
    """Steps between two GIF frames: ``ceil(n_steps / frames)``."""
    return max(1, math.ceil(n_steps / frames))


def write_gif(path: Path | str, run, frames: int = 100, fps: int = 10, dpi: int = 80) -> Path:
    """An animated GIF of a loaded run (every ``ceil(T / frames)``-th step, robots coloured by FSM
    state), written atomically with matplotlib's PillowWriter. Returns ``path``."""
    from matplotlib.animation import FuncAnimation, PillowWriter
    from matplotlib.figure import Figure

    if frames < 1 or fps < 1:
        raise ValueError(f"frames and fps must be >= 1, got {frames}, {fps}")
    path = Path(path)
    T = len(run["t"])
    steps = np.arange(0, T, gif_stride(T, frames))
    names = run["state_names"]
    fig = Figure(figsize=(6.4, 3.4))
    ax = fig.add_subplot()
    draw_track(ax, scenario_from_dataset(run).track)
    dots = ax.scatter(run["x"][0], run["y"][0], s=18, color=state_colors(run["state"][0], names),
                      edgecolors="k", linewidths=0.3, zorder=3)
    label = ax.set_title(" ")
    _legend(ax, names)
    fig.tight_layout()

    def update(k):
        dots.set_offsets(np.column_stack([run["x"][k], run["y"][k]]))
        dots.set_color(state_colors(run["state"][k], names))
        dots.set_edgecolor("k")
        label.set_text(f"lane scenario (seed {int(run['seed'])}): t = {float(run['t'][k]):5.1f} s")
        return dots, label

    anim = FuncAnimation(fig, update, frames=steps, blit=False, repeat=False)
    with atomic_path(path) as tmp:
        staged = tmp.with_name(tmp.name + ".gif")      # PIL picks the format from the extension
        try:
            anim.save(staged, writer=PillowWriter(fps=fps), dpi=dpi)
            os.replace(staged, tmp)
        finally:
            staged.unlink(missing_ok=True)
    return path
