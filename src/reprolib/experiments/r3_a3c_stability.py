"""Beyond R3: why A3C with Table 1's settings often collapses here -- a one-factor ablation
(notebook ``r3/60_a3c_stability``; stages ``r3_60_a3c_stability`` (Mariner) and
``r3_60_a3c_stability_car`` (car)).

With the report's Table 1 settings about half of our runs end with the tanh mean of the actor saturated
(the vehicle circling at full lock) instead of following the path (``r3_a3c_run_diagnosis``, r3/70). This
stage trains one task, by default the cheapest (the Mariner on the straight path at 10 s, r3/30's
``ship_straight``), with the same seeds under one-factor changes of the A3C settings:

- ``table1``: the report's settings (the control);
- ``actor_lr_1e-4``: actor learning rate 1e-4 instead of Table 1's 1e-3 (the declared variant profile);
- ``lock_updates``: the shared-Adam steps serialised (no Hogwild race on the optimiser state);
- ``one_worker``: one worker process (no asynchrony at all; such a run is bit-for-bit repeatable).

With ``n_workers = 1`` every variant runs one worker and the whole stage is deterministic; with several
workers the same seeds give different runs (Hogwild, see :mod:`reprolib.rl.a3c`).

Everything else is the base run's configuration (:func:`~reprolib.experiments.r3_path_following.config_for`).
Each run is one :func:`reprolib.rl.a3c.train` call (no chunks or actor snapshots: only the curves and
the logged actor state are compared, so the control has r3/30's configuration but is not its run). The
verdict per run is :func:`~reprolib.experiments.r3_results.run_diagnosis`: success (the fixed 0.8
level) and the one collapse rule (:func:`reprolib.rl.diagnostics.collapsed`).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Literal

import pandas as pd
from pydantic import Field, NonNegativeInt, PositiveInt, field_validator

from ..pipeline.artifacts import atomic_path
from ..pipeline.executor import run_tasks
from ..pipeline.params import notebook_params
from ..rl import a3c
from . import r3_path_following as rpf
from .r3_results import FIXED_LEVEL, run_diagnosis

# base run -> where its records go and the suffix of its stage and artifacts (reprolib.pipeline.Run)
BASE_RUNS = {"ship_straight": ("data/r3/a3c_stability", ""), "car_straight": ("data/r3/a3c_stability_car", "_car")}
RECORD_KEYS = ("variant", "seed", "episode")
RUN_KEYS = ("variant", "seed")
# variant -> A3CConfig fields that differ from Table 1 (n_workers replaces the stage's worker count)
VARIANTS = {
    "table1": {},
    "actor_lr_1e-4": dict(rpf.PROFILES["actor_lr_1e-4"].a3c),
    "lock_updates": {"lock_updates": True},
    "one_worker": {"n_workers": 1},
}
LABELS = {"table1": "Table 1", "actor_lr_1e-4": rpf.PROFILES["actor_lr_1e-4"].label,
          "lock_updates": "serialised optimiser steps (ablation)", "one_worker": "1 worker (declared variant)"}


@notebook_params
class StabilityParams:
    """``r3/60_a3c_stability``."""
    seed: NonNegativeInt = 0
    n_seeds: PositiveInt = 1
    episodes: PositiveInt = 12
    n_workers: PositiveInt = 2
    base_run: Literal[tuple(BASE_RUNS)] = "ship_straight"
    variants: list[str] = Field(default_factory=lambda: list(VARIANTS))
    output_root: str = "scratch"

    @field_validator("variants")
    @classmethod
    def _known(cls, value):
        unknown = [v for v in value if v not in VARIANTS]
        if unknown or not value:
            raise ValueError(f"unknown variant(s) {unknown or '(none given)'}; allowed: {', '.join(VARIANTS)}")
        return value


def variant_config(variant: str, seed: int, episodes: int, n_workers: int, base_run: str = "ship_straight") -> a3c.A3CConfig:
    """``base_run``'s configuration (r3/20, r3/30) with ``variant``'s changes."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; allowed: {', '.join(VARIANTS)}")
    if base_run not in BASE_RUNS:
        raise ValueError(f"unknown base run {base_run!r}; allowed: {', '.join(BASE_RUNS)}")
    return dataclasses.replace(rpf.config_for(rpf.SPECS[base_run], seed, n_workers, episodes), **VARIANTS[variant])


def train_variants(params: StabilityParams, progress: bool = True) -> pd.DataFrame:
    """Episode records of every variant and seed (columns ``variant``, ``seed``, then
    :data:`reprolib.rl.a3c.RECORD_COLUMNS`); each run one task of :func:`reprolib.pipeline.executor.run_tasks`
    needing ``n_workers`` CPUs, the frames in (variant, seed) order."""
    runs = [(v, s) for v in params.variants for s in rpf.seeds_of(params)]
    configs = [variant_config(variant, seed, params.episodes, params.n_workers, params.base_run) for variant, seed in runs]
    results = run_tasks(_variant_task, configs, cpus_per_task=params.n_workers,
                        desc=f"A3C stability runs ({params.base_run})", progress=progress)
    frames = []
    for (variant, seed), records in zip(runs, results):
        records.insert(0, "seed", seed)
        records.insert(0, "variant", variant)
        frames.append(records)
    return pd.concat(frames, ignore_index=True)


def _variant_task(config: a3c.A3CConfig) -> pd.DataFrame:
    """One run of :func:`train_variants`: its episode records."""
    return a3c.train(config).episodes.copy()


def records_files(root: Path | str, base_run: str = "ship_straight") -> tuple[Path, Path]:
    """``episodes.csv`` (results) and ``episodes_timing.csv`` (wall clock) of a base run's ablation."""
    folder = Path(root) / BASE_RUNS[base_run][0]
    return folder / "episodes.csv", folder / "episodes_timing.csv"


def save_records(records: pd.DataFrame, root: Path | str, base_run: str = "ship_straight") -> tuple[Path, Path]:
    """Write the episode records without their wall-clock columns, and those keyed by variant, seed and
    episode to the timing twin (:func:`records_files`, atomically); return both paths."""
    paths = records_files(root, base_run)
    for path, table in zip(paths, rpf.split_timing(records, a3c.TIMING_COLUMNS, RECORD_KEYS)):
        with atomic_path(path) as tmp:              # creates the directory
            table.to_csv(tmp, index=False, lineterminator="\n")
    return paths


def load_records(root: Path | str, base_run: str = "ship_straight") -> pd.DataFrame:
    """The records :func:`save_records` wrote (results only, no wall-clock columns)."""
    path = records_files(root, base_run)[0]
    if not path.exists():
        raise FileNotFoundError(f"no A3C stability records at {path}: run notebooks/r3/60_a3c_stability.ipynb "
                                f"(base_run {base_run}) first")
    return pd.read_csv(path)


def run_table(records: pd.DataFrame) -> pd.DataFrame:
    """One row per run: :func:`run_diagnosis` (``variant`` in place of ``run``) and, wall clock (for the
    ``_timing`` table, see :func:`~reprolib.experiments.r3_path_following.split_timing`),
    :func:`~reprolib.experiments.r3_path_following.cpu_share`."""
    runs = {(v, s): r for (v, s), r in records.groupby(list(RUN_KEYS), sort=False)}
    table = run_diagnosis({("", v, s): r for (v, s), r in runs.items()}).drop(columns="profile")
    table = table.rename(columns={"run": "variant"})
    table["cpu_share"] = [rpf.cpu_share(r) for r in runs.values()]
    return table


def variant_summary(runs: pd.DataFrame) -> pd.DataFrame:
    """Per variant: runs, how many reach the fixed level / collapse, the mean and sd of the plateau and
    of the best moving average, the median update sizes (early and late) and the median episodes to the
    level."""
    level = f"episodes_to_{FIXED_LEVEL:g}"
    g = runs.groupby("variant", sort=False)
    return pd.DataFrame({
        "runs": g.size(),
        "reach_level": g.reaches_level.sum().astype(int),
        "collapsed": g.collapsed.sum().astype(int),
        "plateau_mean": g.plateau.mean(), "plateau_sd": g.plateau.std(ddof=1),
        "peak_mean": g.peak_moving_average.mean(),
        "early_update_shift_median": g.early_update_shift.median(),
        "late_update_shift_median": g.late_update_shift.median(),
        f"median_{level}": g[level].median(),
    }).reset_index()
