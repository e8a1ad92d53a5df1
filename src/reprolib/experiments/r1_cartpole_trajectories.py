"""R1 section 5.2.1 and Figure 5b: the trajectory datasets of the cartpole study (notebook
``r1/20_cartpole_trajectories``).

For each policy class -- perturbed LQR gains and NN policies of depth 0, 1, 3, 5 -- a training and
a test set, each trajectory from its own CMA-ES run (NN, objective: eq. 17 LQR cost) or its own
perturbed gain (LQR). Figure 5b: CMA-ES on R1's default cartpole reward (steps survived) finds
policies that survive 250 steps without being asymptotically stable; we measure how often.
"""
from __future__ import annotations

import shutil
import time
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np
import pandas as pd
from pydantic import Field, NonNegativeFloat, NonNegativeInt, PositiveInt
from typing import Annotated

from ..envs.cartpole import rollout
from ..pipeline.params import notebook_params
from ..policies.cmaes import search_policies, steps_survived
from ..policies.nn import DEPTHS, make_policy, n_params
from ..policies.trajectories import (
    ARRAY_KEYS, generate_lqr_dataset, generate_nn_dataset, is_asymptotically_stable, load_dataset, long_run_stable, run_seeds,
)

SPLITS = ("train", "test")
CLASSES = ("lqr",) + tuple(f"nn_d{d}" for d in DEPTHS)
DATA_DIR = "data/r1/trajectories"
# Chunk cache of interrupted generations. Outside the stage's DVC output folder on purpose: `dvc repro`
# deletes a stage's outputs before running it, which would throw the finished chunks away.
PARTIAL = "data/.partial"


@notebook_params
class CartpoleTrajectoriesParams:
    seed: NonNegativeInt = 0            # root seed of every dataset and search
    n_train: PositiveInt = 8            # trajectories per class in the training set (paper: 100)
    n_test: PositiveInt = 8             # ... and in the test set (paper: 100)
    popsize: Annotated[int, Field(ge=2)] = 32   # CMA-ES population
    max_iter: PositiveInt = 40          # CMA-ES generations per run (paper profile: 100)
    n_survival_runs: PositiveInt = 8    # Figure 5b: CMA-ES runs on the steps-survived objective
    n_workers: PositiveInt = 2          # processes for independent CMA-ES runs
    lqr_gain_low: NonNegativeFloat = 0.5   # LQR gains K* x F, F_ij ~ U(low, high): our choice (the reference
    lqr_gain_high: NonNegativeFloat = 1.5  # code draws U(1, 1.5), "chaotic" U(0, 0.75); see policies.lqr)
    output_root: str = "scratch"        # "." in the DVC stage; interactive runs never overwrite data/

    def __post_init__(self):
        if not self.lqr_gain_low <= self.lqr_gain_high:
            raise ValueError(f"need lqr_gain_low <= lqr_gain_high, got {self.lqr_gain_low} > {self.lqr_gain_high}")


def class_seed(seed: int, name: str, split: str, stream: int = 0) -> int:
    """A dataset's own seed, derived from the root seed, the class, the split and a stream number
    (0: the paper-scale datasets of this stage; 1: section 7.1's larger datasets)."""
    return int(np.random.SeedSequence([seed, stream, CLASSES.index(name), SPLITS.index(split)]).generate_state(1)[0])


def class_depth(name: str) -> int:
    return -1 if name == "lqr" else int(name.removeprefix("nn_d"))


class Draws(NamedTuple):
    """How many trajectories a dataset drew in all its rounds, and how many of those were stable."""
    drawn: int
    stable: int


class TooFewStable(RuntimeError):
    """:func:`generate` ran out of rounds or draws before it had ``n`` stable trajectories.

    ``draws``: the :class:`Draws` of every round it ran (``draws.stable < n``), so a caller can record the
    stable share of a dataset that could not be built instead of losing it."""

    def __init__(self, message: str, draws: Draws):
        super().__init__(message)
        self.draws = draws

    def __reduce__(self):
        return type(self), (str(self), self.draws)


def generate(params, name: str, split: str, stream: int = 0, max_rounds: int = 10,
             cache_dir: Path | str | None = None, search: dict | None = None,
             max_draws: int | None = None) -> tuple[dict, float, Draws]:
    """One dataset of asymptotically stable trajectories, the wall-clock seconds it took and its :class:`Draws`.

    R1 trains and evaluates on asymptotically stable trajectories only (section 5.2.1). Trajectories
    are drawn in rounds (round r uses its own seed, derived from the dataset seed), each one judged
    by :func:`long_run_stable` (100 s re-roll); the first ``n`` stable ones in draw order are kept.
    ``params`` has seed, n_train, n_test, popsize, max_iter, n_workers and (for LQR) lqr_gain_low and
    lqr_gain_high (the element-wise gain factor range). ``cache_dir``: the CMA-ES
    chunk cache of :func:`~reprolib.policies.trajectories.generate_nn_dataset` (every round's chunks
    are keyed by the round's seed, so they share it); LQR rounds are one cheap rollout, not cached.
    ``search``: the NN searches' settings (``generate_nn_dataset``'s keywords, e.g. ``policy="nn_anchor"``)
    in place of ``params``' popsize and max_iter. ``max_draws``: a cap on the trajectories drawn over all
    rounds (None: only ``max_rounds`` limits them). Raises :class:`TooFewStable` when either limit is hit first.
    """
    if max_draws is not None and max_draws < 1:
        raise ValueError(f"max_draws must be None or >= 1, got {max_draws}")
    n = params.n_train if split == "train" else params.n_test
    seed = class_seed(params.seed, name, split, stream)
    start = time.perf_counter()
    kept, drawn, stable = [], 0, 0
    for round_ in range(max_rounds):
        missing = n - sum(len(k["theta"]) for k in kept)
        if missing <= 0:
            break
        count = n if round_ == 0 else missing + missing // 2 + 1  # over-draw later rounds a little
        if max_draws is not None:
            if drawn >= max_draws:
                break
            count = min(count, max_draws - drawn)
        round_seed = run_seeds(seed, round_ + 1)[round_]
        if name == "lqr":
            ds = generate_lqr_dataset(count, round_seed, low=params.lqr_gain_low, high=params.lqr_gain_high)
        else:
            settings = dict(popsize=params.popsize, max_iter=params.max_iter) if search is None else search
            ds = generate_nn_dataset(class_depth(name), count, round_seed, n_workers=params.n_workers,
                                     cache_dir=cache_dir, **settings)
        is_stable = long_run_stable(ds)
        drawn += count
        stable += int(is_stable.sum())
        kept.append(select(ds, is_stable))
    if stable < n:
        limit = f"{max_rounds} rounds" if max_draws is None or drawn < max_draws else f"{drawn} draws (max_draws)"
        raise TooFewStable(f"{name} {split}: {stable} of the {n} stable trajectories needed after {limit}",
                           Draws(drawn, stable))
    ds = {k: np.concatenate([part[k] for part in kept])[:n] if k in ARRAY_KEYS else kept[0][k] for k in kept[0]}
    ds["seed"] = seed
    return ds, time.perf_counter() - start, Draws(drawn, stable)


def select(ds: dict, mask) -> dict:
    """The trajectories of ``ds`` where ``mask`` is true (metadata kept)."""
    return {k: np.asarray(v)[mask] if k in ARRAY_KEYS else v for k, v in ds.items()}


def dataset_row(name: str, split: str, ds: dict, draws: Draws) -> dict:
    """One row of the datasets table; ``share_stable_drawn`` counts the stable runs among ALL draws
    (surplus stable runs of the last round included, though only the first ``n`` are kept)."""
    depth = class_depth(name)
    return {
        "dataset": name, "split": split, "policy": ds["policy"], "depth": depth if depth >= 0 else "",
        "n_params": 4 if name == "lqr" else n_params(depth), "n": len(ds["theta"]), "n_drawn": draws.drawn,
        "share_stable_drawn": draws.stable / draws.drawn,
        "share_settled_250": float(is_asymptotically_stable(ds["states"]).mean()),
        "median_cost": float(np.median(ds["cost"])),
    }


def generate_datasets(params, save: Callable[[str, dict], object], classes=CLASSES, data_dir: str = DATA_DIR,
                      stream: int = 0) -> tuple[dict, pd.DataFrame, pd.DataFrame]:
    """Generate and ``save(relative_path, dataset)`` both splits of every class in ``classes``.

    Returns the datasets ``{name: {split: ds}}``, the datasets table (:func:`dataset_row`) and its
    timing table (``generation_s``: wall clock, s; a resumed dataset's is only the resumed part).
    Resumable: completed CMA-ES chunks are kept in ``<output_root>/data/.partial/<data folder>/<name>_<split>/``
    and that folder is removed only once the LAST dataset is saved, so that a rerun
    after an interruption rebuilds the datasets saved before it from their chunks, not by CMA-ES again.
    """
    partial = Path(params.output_root) / PARTIAL / Path(data_dir).name
    data, rows, timing = {}, [], []
    for name in classes:
        data[name] = {}
        for split in SPLITS:
            ds, seconds, draws = generate(params, name, split, stream, cache_dir=partial / f"{name}_{split}")
            save(f"{data_dir}/{name}_{split}.npz", ds)
            data[name][split] = ds
            rows.append(dataset_row(name, split, ds, draws))
            timing.append({"dataset": name, "split": split, "generation_s": round(seconds, 2)})
    shutil.rmtree(partial, ignore_errors=True)
    return data, pd.DataFrame(rows), pd.DataFrame(timing)


def survival_study(params: CartpoleTrajectoriesParams, depth: int = 1) -> dict:
    """Figure 5b: CMA-ES runs on the steps-survived objective versus this stage's LQR objective."""
    seeds = run_seeds(params.seed + 10_000, params.n_survival_runs)
    out = {}
    for objective in ("survival", "lqr_cost_to_go"):
        results = search_policies(depth, seeds, objective=objective, popsize=params.popsize, max_iter=params.max_iter)
        theta = np.stack([r.theta for r in results])
        s0 = np.stack([r.s0 for r in results])
        with np.errstate(over="ignore", invalid="ignore"):
            states, forces = rollout(s0, make_policy(theta, depth), 250)
            long, _ = rollout(s0, make_policy(theta, depth), 5000)
        survived = steps_survived(states) == 250
        stable = is_asymptotically_stable(long, tol=0.05)
        out[objective] = {"theta": theta, "states": states, "forces": forces, "survived": survived, "stable": stable}
    return out


def survival_table(study: dict) -> pd.DataFrame:
    return pd.DataFrame([
        {"objective": objective, "n_runs": len(r["survived"]), "share_survived_250": float(r["survived"].mean()),
         "share_asymptotically_stable": float(r["stable"].mean()),
         "share_survived_not_stable": float((r["survived"] & ~r["stable"]).mean())}
        for objective, r in study.items()
    ])


def load_split(root: Path | str, name: str, split: str, data_dir: str = DATA_DIR) -> dict:
    """A dataset written by this stage (or section 7.1's, ``data_dir``), schema-checked on load."""
    return load_dataset(Path(root) / data_dir / f"{name}_{split}.npz")
