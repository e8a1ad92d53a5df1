"""Beyond R3: why A3C with Table 1's settings often collapses here -- a one-factor ablation
(notebook ``r3/60_a3c_stability``).

The runs of r3/20-r3/40 (table ``r3_a3c_run_diagnosis``) show that with the report's Table 1 settings
about half of the runs end with the tanh mean of the actor saturated (mean |a| -> 1, the vehicle circling
at full lock) instead of following the path. This stage trains the cheapest of those tasks, the Mariner on
the straight path at 10 s (r3/30's ``ship_straight``), with the same seeds under one-factor changes of the
A3C settings, to narrow the cause down:

- ``table1``: the report's settings, as r3/30 (the control);
- ``actor_lr_1e-4``: actor learning rate 1e-4 instead of Table 1's 1e-3 (Adam moves every weight of the
  400-wide last layer by up to ~lr per update, which can push the tanh pre-activation far in a few updates);
- ``lock_updates``: the shared-Adam steps serialised (no Hogwild race on the optimiser state);
- ``one_worker``: one worker process (no asynchrony at all; such a run is bit-for-bit repeatable).

With ``n_workers = 1`` every variant runs one worker and the whole stage is deterministic; with several
workers the same seeds give different runs (Hogwild, see :mod:`reprolib.rl.a3c`).

Everything else is r3/30's configuration (:func:`~reprolib.experiments.r3_path_following.config_for`).
Each run is one :func:`reprolib.rl.a3c.train` call (no chunks or actor snapshots, unlike r3/30: only the
curves are compared, so the control is r3/30's configuration but not its exact run). Verdicts per run
use :func:`~reprolib.experiments.r3_results.collapse_table` (saturation, the fixed 0.8 level).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import pandas as pd
from pydantic import NonNegativeInt, PositiveInt
from tqdm.auto import tqdm

from ..pipeline.artifacts import atomic_path
from ..pipeline.params import notebook_params
from ..rl import a3c
from . import r3_path_following as rpf
from .r3_results import FIXED_LEVEL, SATURATED, collapse_table

BASE_RUN = "ship_straight"
RECORDS_FILE = "data/r3/a3c_stability/episodes.csv"
TIMING_FILE = "data/r3/a3c_stability/episodes_timing.csv"   # the records' wall-clock columns
RECORD_KEYS = ("variant", "seed", "episode")
RUN_KEYS = ("variant", "seed")
# variant -> A3CConfig fields that differ from Table 1 (n_workers replaces the stage's worker count)
VARIANTS = {
    "table1": {},
    "actor_lr_1e-4": {"actor_lr": 1e-4},
    "lock_updates": {"lock_updates": True},
    "one_worker": {"n_workers": 1},
}


@notebook_params
class StabilityParams:
    """``r3/60_a3c_stability``."""
    seed: NonNegativeInt = 0
    n_seeds: PositiveInt = 1
    episodes: PositiveInt = 12
    n_workers: PositiveInt = 2
    output_root: str = "scratch"


def variant_config(variant: str, seed: int, episodes: int, n_workers: int) -> a3c.A3CConfig:
    """r3/30's ``ship_straight`` configuration with ``variant``'s changes."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; allowed: {', '.join(VARIANTS)}")
    return dataclasses.replace(rpf.config_for(rpf.SPECS[BASE_RUN], seed, n_workers, episodes), **VARIANTS[variant])


def train_variants(params: StabilityParams, progress: bool = True) -> pd.DataFrame:
    """Episode records of every variant and seed (columns ``variant``, ``seed``, then
    :data:`reprolib.rl.a3c.RECORD_COLUMNS`)."""
    frames = []
    runs = [(v, s) for v in VARIANTS for s in rpf.seeds_of(params)]
    for variant, seed in tqdm(runs, desc="A3C stability runs", unit="run", disable=not progress):
        records = a3c.train(variant_config(variant, seed, params.episodes, params.n_workers)).episodes.copy()
        records.insert(0, "seed", seed)
        records.insert(0, "variant", variant)
        frames.append(records)
    return pd.concat(frames, ignore_index=True)


def save_records(records: pd.DataFrame, root: Path | str) -> tuple[Path, Path]:
    """Write the episode records to ``<root>/`` :data:`RECORDS_FILE` without their wall-clock columns,
    and those keyed by variant, seed and episode to :data:`TIMING_FILE` (atomically); return both paths."""
    paths = (Path(root) / RECORDS_FILE, Path(root) / TIMING_FILE)
    for path, table in zip(paths, rpf.split_timing(records, a3c.TIMING_COLUMNS, RECORD_KEYS)):
        with atomic_path(path) as tmp:              # creates the directory
            table.to_csv(tmp, index=False, lineterminator="\n")
    return paths


def run_table(records: pd.DataFrame) -> pd.DataFrame:
    """One row per run: :func:`collapse_table`'s columns plus ``saturated`` (last-100 mean |a| >=
    :data:`SATURATED`, whatever the reward) and, wall clock (for the ``_timing`` table, see
    :func:`~reprolib.experiments.r3_path_following.split_timing`), :func:`~reprolib.experiments.r3_path_following.cpu_share`."""
    runs = {(v, s): r for (v, s), r in records.groupby(list(RUN_KEYS), sort=False)}
    table = collapse_table(runs, FIXED_LEVEL).rename(columns={"run": "variant"})
    table["saturated"] = table.final_mean_abs_action >= SATURATED
    table["cpu_share"] = [rpf.cpu_share(r) for r in runs.values()]
    return table


def variant_summary(runs: pd.DataFrame) -> pd.DataFrame:
    """Per variant: runs, how many reach the fixed level / end saturated / collapse, and the mean and sd
    of the plateau and of the best moving average."""
    level = f"episodes_to_{FIXED_LEVEL:g}"
    g = runs.groupby("variant", sort=False)
    return pd.DataFrame({
        "runs": g.size(),
        "reach_level": g[level].apply(lambda v: int(v.notna().sum())),
        "saturated": g.saturated.sum().astype(int),
        "collapsed": g.collapsed.sum().astype(int),
        "plateau_mean": g.plateau.mean(), "plateau_sd": g.plateau.std(ddof=1),
        "peak_mean": g.peak_moving_average.mean(),
        f"median_{level}": g[level].median(),
    }).reset_index()
