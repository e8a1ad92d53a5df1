"""R1 sections 5.1.2 and 5.2.1 on the 5-joint reacher: the trajectory datasets (notebook
``r1/60_reacher_trajectories``).

For each policy class a training and a test set of stable 250-step trajectories, simulated in
PyBullet (the ground truth; :mod:`reprolib.policies.reacher_trajectories` has the policies, the
search, the stability rule and the schema):

- ``pid``: the lineage's joint-space PD reading ``q`` (15 parameters) -- R1's "PID" row;
- ``nn_d0``, ``nn_d1``, ``nn_d3``, ``nn_d5``: R1's NN policies (ReLU, width 5, one output driving all
  five torques: 116 / 146 / 206 / 266 parameters), each from its own CMA-ES run;
- declared extra rows (``EXTRA_CLASSES``): ``pid_cos_q`` (the lineage's PD fed cos q) and ``nn5_d1``
  (five outputs, 170 parameters).

Protocol: ``data/r1_protocol.csv``'s recorded decision (R1's text where it speaks, the anchor code
where it is silent). Resumable: each finished dataset is kept under
``<output_root>/data/.partial/r1_reacher/`` (named after a hash of what determines it) until the
last one is saved.
"""
from __future__ import annotations

import hashlib
import json
import shutil
import sys
import time
from pathlib import Path
from typing import Annotated, Callable

import numpy as np
import pandas as pd
from pydantic import Field, NonNegativeInt, PositiveInt

from ..envs.reacher import JOINT_LOWER, JOINT_UPPER, N_JOINTS
from ..pipeline.executor import run_tasks
from ..pipeline.params import notebook_params
from ..policies import reacher_trajectories as rt

SPLITS = ("train", "test")
PRIMARY_CLASSES = ("pid", "nn_d0", "nn_d1", "nn_d3", "nn_d5")
EXTRA_CLASSES = ("pid_cos_q", "nn5_d1")
CLASSES = PRIMARY_CLASSES + EXTRA_CLASSES
NN_DATA_CLASSES = ("nn_d0", "nn_d1", "nn_d3", "nn_d5")   # R1's NN data: the reacher issue's 20-minute goal
DATA_DIR = "data/r1/reacher_trajectories"
PARTIAL = "data/.partial/r1_reacher"
Q_DOT = slice(13, 18)     # q_dot in R1's 21-dim state [cos q, sin q, goal, q_dot, goal - tip]
LIMIT_TOL = 1e-3          # rad: a joint within this of a limit at the end "rests on its limit"
_CODE = ("reprolib.policies.reacher_trajectories", "reprolib.policies.pid", "reprolib.policies.nn",
         "reprolib.policies.cmaes", "reprolib.envs.arm_dynamics", "reprolib.envs.reacher")


@notebook_params
class ReacherTrajectoriesParams:
    seed: NonNegativeInt = 0           # root seed of every dataset and search
    n_train: PositiveInt = 3           # trajectories per class in the training set (paper: 100)
    n_test: PositiveInt = 3            # ... and in the test set (paper: 100)
    popsize: Annotated[int, Field(ge=2)] = 32   # CMA-ES population (the cartpole's)
    max_iter: PositiveInt = 4          # CMA-ES generations at most (paper profile: 100, the cartpole's)
    chunk_size: PositiveInt = 50       # CMA-ES runs stepped in lockstep (one batched rollout per generation)
    n_workers: PositiveInt = 2         # > 1: datasets in parallel, one per CPU (1: one after another, in this process)
    extra_classes: bool = True         # also the declared extra rows pid_cos_q and nn5_d1
    output_root: str = "scratch"       # "." in the DVC stage; interactive runs never overwrite data/


def class_spec(name: str) -> tuple[str, int]:
    """``(policy, depth)`` of a class name: ``"pid"`` -> ``("pid", -1)``, ``"nn5_d1"`` -> ``("nn5", 1)``."""
    if name not in CLASSES:
        raise ValueError(f"unknown reacher class {name!r}; allowed: {', '.join(CLASSES)}")
    if name.startswith("pid"):
        return name, -1
    policy, depth = name.split("_d")
    return policy, int(depth)


def classes(params: ReacherTrajectoriesParams) -> tuple[str, ...]:
    return CLASSES if params.extra_classes else PRIMARY_CLASSES


def class_seed(seed: int, name: str, split: str) -> int:
    """A dataset's own seed from the root seed, the class and the split."""
    return int(np.random.SeedSequence([seed, 60, CLASSES.index(name), SPLITS.index(split)]).generate_state(1)[0])


def _search(params: ReacherTrajectoriesParams, name: str) -> dict:
    return {} if name.startswith("pid") else dict(popsize=params.popsize, max_iter=params.max_iter,
                                                  chunk_size=params.chunk_size)


def partial_file(params: ReacherTrajectoriesParams, name: str, split: str) -> Path:
    """Where a finished dataset waits for the rest (hash of its settings and of the code computing it)."""
    n = params.n_train if split == "train" else params.n_test
    key = hashlib.sha256(json.dumps([name, split, n, class_seed(params.seed, name, split), _search(params, name)],
                                    sort_keys=True).encode())
    for module in _CODE:
        __import__(module)
        key.update(Path(sys.modules[module].__file__).read_bytes())
    return Path(params.output_root) / PARTIAL / f"{name}_{split}_{key.hexdigest()[:16]}.npz"


def generate(params: ReacherTrajectoriesParams, name: str, split: str, n_workers: int | None = None,
             progress: bool = True) -> tuple[dict, dict]:
    """One dataset and its draw record (reused from the partial folder when finished before); its CMA-ES chunks
    and PyBullet re-rolls over ``n_workers`` processes (default ``params.n_workers``; the data do not depend on it)."""
    path = partial_file(params, name, split)
    record_path = path.with_suffix(".json")
    if path.exists() and record_path.exists():
        return rt.load_dataset(path), json.loads(record_path.read_text())
    policy, depth = class_spec(name)
    n = params.n_train if split == "train" else params.n_test
    ds, record = rt.generate_dataset(policy, depth, n, class_seed(params.seed, name, split),
                                     n_workers=params.n_workers if n_workers is None else n_workers, progress=progress,
                                     **_search(params, name))
    rt.save_dataset(path, ds)
    tmp = record_path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record))
    tmp.replace(record_path)
    return ds, record


def resting_on_limit(q_final) -> np.ndarray:
    """``(n, 5)`` bools: joint j ends within LIMIT_TOL of (or past) one of its limits."""
    q_final = np.asarray(q_final, dtype=float)
    return (q_final <= JOINT_LOWER + LIMIT_TOL) | (q_final >= JOINT_UPPER - LIMIT_TOL)


def dataset_row(name: str, split: str, ds: dict, record: dict) -> dict:
    """One row of the datasets table (distances in m; ``mean_state_norm`` over all steps, raw units)."""
    policy, depth = class_spec(name)
    distance = np.linalg.norm(ds["states"][:, :, -3:], axis=-1)
    row = {
        "dataset": name, "split": split, "policy": policy, "depth": depth if depth >= 0 else "",
        "n_params": rt.policy_n_params(policy, depth), "n": len(ds["theta"]), "n_drawn": record["n_drawn"],
        "share_stable_drawn": record["n_stable"] / record["n_drawn"],
        "share_stable_all_joints_drawn": record["n_stable_all_joints"] / record["n_drawn"],
        "median_cost": float(np.median(ds["cost"])),
        "median_final_distance_m": float(np.median(distance[:, -1])),
        "mean_state_norm": float(np.linalg.norm(ds["states"], axis=-1).mean()),
        "share_joints_on_limit_end": float(resting_on_limit(ds["q"][:, -1]).mean()),
        "median_forearm_roll_speed_end_rad_s": float(np.median(np.abs(ds["states"][:, -1, Q_DOT][:, 4]))),
    }
    if policy.startswith("pid"):
        target = ds["theta"][:, 2 * N_JOINTS:]
        row["share_targets_outside_range"] = float(((target < JOINT_LOWER) | (target > JOINT_UPPER)).mean())
    return row


def _generate_task(spec: tuple) -> tuple[dict, dict]:
    """One executor task of :func:`generate_classes`: a whole dataset in one worker (top level, so workers can
    import it)."""
    params, name, split = spec
    return generate(params, name, split, n_workers=1, progress=False)


def generate_classes(params: ReacherTrajectoriesParams, names, save: Callable[[str, dict], object],
                     data_dir: str = DATA_DIR) -> tuple[dict, list[dict], list[dict], float]:
    """Both splits of each class in ``names``, each passed to ``save(relative_path, dataset)`` under ``data_dir``:
    the datasets, their :func:`dataset_row` rows, timing rows (s) and the wall seconds of the whole batch.

    One dataset per executor task, the datasets in parallel (``params.n_workers`` > 1; one CPU each), each one
    drawn round after round in its own worker. Parallel chunks within a dataset would start a fresh process pool
    per draw round, for the searches and again for the PyBullet re-rolls: about 4-5 rounds per NN dataset, and each
    search pool paid its imports (cma alone pulls in scipy.stats and matplotlib) and compiled the limit-step
    kernel anew, about 11 s a round measured beside another job, against 0.08 s for the same tiny round in a warm
    process. The data do not depend on the split of the work (tested). Timing rows: one worker's seconds per
    dataset (``search_s``, ``pybullet_s``).
    """
    specs = [(params, name, split) for name in names for split in SPLITS]
    start = time.perf_counter()
    if params.n_workers == 1 or len(specs) == 1:
        results = [generate(*spec, n_workers=1) for spec in specs]
    else:
        results = run_tasks(_generate_task, specs, cpus_per_task=1, desc="reacher datasets")
    wall_s = time.perf_counter() - start
    data, rows, timing = {}, [], []
    for (_, name, split), (ds, record) in zip(specs, results):
        save(f"{data_dir}/{name}_{split}.npz", ds)
        data.setdefault(name, {})[split] = ds
        rows.append(dataset_row(name, split, ds, record))
        timing.append({"dataset": name, "split": split, "search_s": round(record["search_s"], 2),
                       "pybullet_s": round(record["pybullet_s"], 2)})
    return data, rows, timing, wall_s


def generate_datasets(params: ReacherTrajectoriesParams, save: Callable[[str, dict], object]
                      ) -> tuple[dict, pd.DataFrame, pd.DataFrame, dict]:
    """Generate and ``save(relative_path, dataset)`` both splits of every class (:func:`generate_classes`): the
    datasets, their table (:func:`dataset_row`), the timing table (per dataset, one worker's seconds) and the wall
    seconds of two batches, ``nn_data`` (:data:`NN_DATA_CLASSES`, R1's NN data) and ``other`` (the rest)."""
    names = classes(params)
    data, rows, timing, walls = {}, [], [], {}
    for batch, batch_names in (("nn_data", [n for n in names if n in NN_DATA_CLASSES]),
                               ("other", [n for n in names if n not in NN_DATA_CLASSES])):
        d, r, t, walls[batch] = generate_classes(params, batch_names, save)
        data.update(d)
        rows += r
        timing += t
    order = {name: i for i, name in enumerate(names)}          # the tables in class order (stable sort: splits stay)
    rows.sort(key=lambda row: order[row["dataset"]])
    timing.sort(key=lambda row: order[row["dataset"]])
    shutil.rmtree(Path(params.output_root) / PARTIAL, ignore_errors=True)
    return {n: data[n] for n in names}, pd.DataFrame(rows), pd.DataFrame(timing), walls


def load_split(root: Path | str, name: str, split: str) -> dict:
    """A dataset written by this stage, schema-checked on load."""
    class_spec(name)
    return rt.load_dataset(Path(root) / DATA_DIR / f"{name}_{split}.npz")
