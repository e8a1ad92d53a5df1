"""R1 reacher, a declared variant: the CMA-ES search budget against the share of stable policies and the time
of R1's NN data (notebook ``r1/62_reacher_search_budget``).

r1/60 searches every NN policy with the cartpole stage's budget (population 32 x 100 generations = 3 200
rollouts per policy, a cap; R1 states no budget). Its R1 NN data -- depths 0/1/3/5, 100 training + 100
test stable trajectories each -- took 33 min on the 2 cores (``primary_nn_data_s``), against the 20-minute
goal of the reacher issue, which allows a lower budget if its effect on the share of stable policies is
shown. This stage shows it: it regenerates the same four classes with the same dataset seeds (so draw k
starts from the same state and seeds the same CMA-ES run), the same stability rule and the same PyBullet
ground truth (:func:`reprolib.experiments.r1_reacher_trajectories.generate_classes`), under a lowered budget
(paper profile: 32 x 25 = 800 rollouts, a quarter of the generations; an earlier run at 32 x 50 kept the stable
share but missed the goal), and puts draws needed, stable shares,
median cost and final distance beside r1/60's (:func:`budget_table`) and its wall seconds beside the goal
(:func:`budget_timing_table`; r1/60's own are in its timing table and ``primary_nn_data_s``, not read here, so
that a rerun of r1/60, whose timings always change, does not rerun this stage). r1/65 and every R1 claim keep
reading r1/60's datasets.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Callable

import numpy as np
import pandas as pd
from pydantic import Field, NonNegativeInt, PositiveInt

from ..pipeline.params import notebook_params
from . import r1_reacher_trajectories as primary

NN_CLASSES = primary.NN_DATA_CLASSES                   # R1's NN data: the classes of the 20-minute goal
DATA_DIR = "data/r1/reacher_trajectories_lowered_budget"
PRIMARY_TABLE = "reports/tables/r1_reacher_trajectory_datasets.csv"
GOAL_S = 20 * 60                                        # the issue's goal for R1's NN data on 2 cores
PAIRED = ("seed", "n_train", "n_test")                  # must equal r1/60's for draw k to be the same draw
COMPARED = ("n_drawn", "share_stable_drawn", "share_stable_all_joints_drawn", "median_cost", "median_final_distance_m")


@notebook_params
class ReacherSearchBudgetParams:
    seed: NonNegativeInt = 0           # r1/60's root seed (checked: the same draws)
    n_train: PositiveInt = 3           # r1/60's counts (checked); paper 100
    n_test: PositiveInt = 3
    popsize: Annotated[int, Field(ge=2)] = 32   # CMA-ES population of the lowered budget
    max_iter: PositiveInt = 2          # its generations at most; paper profile 25 (r1/60: 100)
    chunk_size: PositiveInt = 50       # CMA-ES runs stepped in lockstep
    n_workers: PositiveInt = 2         # > 1: datasets in parallel, one per CPU (1: one after another, in this process)
    output_root: str = "scratch"       # where r1/60 wrote its tables; the DVC stage passes the project root


def primary_run(root: Path | str) -> tuple[pd.DataFrame, dict]:
    """r1/60's datasets table and the parameters it ran with (its provenance); a clear error if r1/60 has not
    run into ``root``."""
    table = Path(root) / PRIMARY_TABLE
    prov = table.with_name(table.name + ".prov.json")
    for path in (table, prov):
        if not path.exists():
            raise FileNotFoundError(f"{path} is missing: run notebooks/r1/60_reacher_trajectories.ipynb into "
                                    f"output_root={str(root)!r} first")
    return pd.read_csv(table), json.loads(prov.read_text())["parameters"]


def check_paired(params: ReacherSearchBudgetParams, primary_params: dict) -> None:
    """The lowered budget must differ from r1/60's only in the budget, and be lower."""
    differ = {k: (getattr(params, k), primary_params[k]) for k in PAIRED if getattr(params, k) != primary_params[k]}
    if differ:
        raise ValueError("the budget comparison pairs draws with r1/60's, so " + ", ".join(
            f"{k}={ours!r} must equal r1/60's {theirs!r}" for k, (ours, theirs) in differ.items()))
    ours, theirs = params.popsize * params.max_iter, primary_params["popsize"] * primary_params["max_iter"]
    if ours >= theirs:
        raise ValueError(f"the lowered budget popsize x max_iter = {params.popsize} x {params.max_iter} = {ours} "
                         f"rollouts must be below r1/60's {primary_params['popsize']} x {primary_params['max_iter']} "
                         f"= {theirs}")


def trajectory_params(params: ReacherSearchBudgetParams) -> primary.ReacherTrajectoriesParams:
    """r1/60's parameters with the lowered budget (primary classes only; the NN classes are taken from them)."""
    return primary.ReacherTrajectoriesParams(
        seed=params.seed, n_train=params.n_train, n_test=params.n_test, popsize=params.popsize,
        max_iter=params.max_iter, chunk_size=params.chunk_size, n_workers=params.n_workers, extra_classes=False,
        output_root=params.output_root)


def generate_lowered(params: ReacherSearchBudgetParams, save: Callable[[str, dict], object]
                     ) -> tuple[dict, pd.DataFrame, pd.DataFrame, float]:
    """Both splits of :data:`NN_CLASSES` under the lowered budget, as r1/60 draws them
    (:func:`~reprolib.experiments.r1_reacher_trajectories.generate_classes`), each passed to ``save(relative_path,
    dataset)``: the datasets, their rows of r1/60's datasets table, the timing rows (one worker's seconds per
    dataset) and the batch's wall seconds. Resumable as r1/60 (its partial folder, files named after the budget);
    this stage's partial files are removed at the end."""
    rt_params = trajectory_params(params)
    data, rows, timing, wall_s = primary.generate_classes(rt_params, NN_CLASSES, save, DATA_DIR)
    for name in NN_CLASSES:
        for split in primary.SPLITS:
            path = primary.partial_file(rt_params, name, split)
            path.unlink(missing_ok=True)
            path.with_suffix(".json").unlink(missing_ok=True)
    return data, pd.DataFrame(rows), pd.DataFrame(timing), wall_s


def _stable(share: pd.Series, drawn: pd.Series) -> float:
    """Stable draws summed over datasets: share x draws per dataset is a count (rounded back from the CSV's
    six significant digits)."""
    return float(np.rint(share * drawn).sum())


def budget_table(primary_table: pd.DataFrame, primary_params: dict, lowered: pd.DataFrame,
                 params: ReacherSearchBudgetParams) -> pd.DataFrame:
    """Per class and split, then pooled over :data:`NN_CLASSES` (row ``R1 NN data``): :data:`COMPARED` under
    r1/60's budget (``_primary``) and the lowered one (``_lowered``), and ``share_stable_ratio`` (lowered /
    primary). Pooled shares are stable draws over all draws; pooled medians are the median of the medians."""
    keys = ["dataset", "split"]
    a = primary_table[primary_table.dataset.isin(NN_CLASSES)].set_index(keys)[list(COMPARED)]
    b = lowered.set_index(keys)[list(COMPARED)]
    missing = sorted(set(b.index) - set(a.index))
    if missing:
        raise ValueError(f"r1/60's datasets table has no rows for {missing}: rerun r1/60 with the primary classes")
    rows = []
    for key in b.index:
        rows.append({"dataset": key[0], "split": key[1], **{f"{c}_primary": a.loc[key, c] for c in COMPARED},
                     **{f"{c}_lowered": b.loc[key, c] for c in COMPARED}})
    out = pd.DataFrame(rows)
    pooled = {"dataset": "R1 NN data", "split": "both"}
    for side, t in (("primary", a.loc[b.index]), ("lowered", b)):
        drawn = t["n_drawn"].sum()
        pooled[f"n_drawn_{side}"] = drawn
        for c in ("share_stable_drawn", "share_stable_all_joints_drawn"):
            pooled[f"{c}_{side}"] = _stable(t[c], t["n_drawn"]) / drawn
        for c in ("median_cost", "median_final_distance_m"):
            pooled[f"{c}_{side}"] = float(t[c].median())
    out = pd.concat([out, pd.DataFrame([pooled])], ignore_index=True)
    out["share_stable_ratio"] = out["share_stable_drawn_lowered"] / out["share_stable_drawn_primary"]
    out.insert(2, "rollouts_primary", primary_params["popsize"] * primary_params["max_iter"])
    out.insert(3, "rollouts_lowered", params.popsize * params.max_iter)
    return out


def budget_timing_table(lowered_timing: pd.DataFrame, wall_s: float, params: ReacherSearchBudgetParams) -> pd.DataFrame:
    """Seconds of R1's NN data under the lowered budget: per dataset one worker's searches, PyBullet re-simulation
    and their sum (the datasets run in parallel, one per CPU), and row ``R1 NN data``: those summed, and the
    batch's wall seconds ``wall_s`` beside the 20-minute goal."""
    t = lowered_timing[lowered_timing.dataset.isin(NN_CLASSES)].assign(total_s=lambda d: d.search_s + d.pybullet_s)
    total = {"dataset": "R1 NN data", "split": "both", **{c: t[c].sum() for c in ("search_s", "pybullet_s", "total_s")}}
    out = pd.concat([t, pd.DataFrame([total])], ignore_index=True).round({"search_s": 2, "pybullet_s": 2, "total_s": 2})
    out.insert(2, "popsize_x_generations", f"{params.popsize} x {params.max_iter}")
    out["wall_s"] = [""] * len(t) + [round(float(wall_s), 2)]     # the goal is for the batch's wall clock only
    out["goal_s"] = [""] * len(t) + [GOAL_S]
    out["goal_met"] = [""] * len(t) + [bool(wall_s <= GOAL_S)]
    return out


def metrics(table: pd.DataFrame) -> dict:
    """``share_stable_lowered_<class>`` and ``share_stable_ratio_<class>`` per class (pooled over the splits)
    and ``..._r1_nn_data`` over all four; ``median_cost_ratio_r1_nn_data`` (lowered / primary)."""
    out = {}
    for name in (*NN_CLASSES, "R1 NN data"):
        rows = table[table.dataset == name]
        key = "r1_nn_data" if name == "R1 NN data" else name
        share = {side: _stable(rows[f"share_stable_drawn_{side}"], rows[f"n_drawn_{side}"])
                 / rows[f"n_drawn_{side}"].sum() for side in ("primary", "lowered")}
        out[f"share_stable_lowered_{key}"] = share["lowered"]
        out[f"share_stable_primary_{key}"] = share["primary"]
        out[f"share_stable_ratio_{key}"] = share["lowered"] / share["primary"]
    pooled = table[table.dataset == "R1 NN data"].iloc[0]
    out["median_cost_ratio_r1_nn_data"] = float(pooled.median_cost_lowered / pooled.median_cost_primary)
    return out


def plot_budget(axes, table: pd.DataFrame):
    """Left: share of stable draws per class and split under each budget (bars); right: median reacher cost.
    ``table`` is :func:`budget_table`'s (its pooled row is left out of the bars)."""
    rows = table[table.dataset != "R1 NN data"]
    labels = [f"{d}\n{s}" for d, s in zip(rows.dataset, rows.split)]
    x = np.arange(len(rows))
    budgets = (("primary", f"{int(rows.rollouts_primary.iloc[0])} rollouts (r1/60)", "0.45"),
               ("lowered", f"{int(rows.rollouts_lowered.iloc[0])} rollouts (lowered)", "tab:orange"))
    for ax, column, ylabel in ((axes[0], "share_stable_drawn", "share of draws stable in PyBullet"),
                               (axes[1], "median_cost", "median reacher cost (sum over 250 steps)")):
        for k, (side, label, color) in enumerate(budgets):
            ax.bar(x + (k - 0.5) * 0.4, rows[f"{column}_{side}"], 0.4, color=color, label=label)
        ax.set_xticks(x, labels, fontsize=8)
        ax.set_ylabel(ylabel)
        ax.grid(axis="y", alpha=0.3)
    axes[0].set_ylim(0, 1)
    axes[0].legend(fontsize=8)
    return axes
