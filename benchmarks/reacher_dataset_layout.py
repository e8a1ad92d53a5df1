"""R1's reacher NN datasets in today's layout against the layout before 2026-12-17, same datasets, one run.

Record ``reacher_dataset_layout``:
    value    = datasets per hour, one dataset per worker process
               (``r1_reacher_trajectories.generate_classes``: the datasets in parallel, each drawn round after
               round in its own warm worker; r1/60's and r1/62's layout since 2026-12-17)
    baseline = datasets per hour, the datasets one after another, each draw round's CMA-ES chunks and then its
               PyBullet re-rolls spread over ``--workers`` fresh processes (``generate(..., n_workers=...)``, the
               layout r1/60 and r1/62 used before)
    goal     = ratio >= 1 (the new layout is the faster one on this machine)
Details: each layout's per-dataset search and PyBullet seconds (in the new layout one worker's, in the old the
dataset's wall clock), whether the two layouts gave identical arrays (they must: the draw seeds do not depend on
the split of the work), the CPU model and the load average. Both layouts draw the same datasets as r1/62 (root
seed, class seeds, ``--popsize`` x ``--generations``), into their own temporary folders, so neither reuses the
other's finished datasets; a tiny warm-up dataset first fills numba's disk cache for both.

Run it alone: ``python benchmarks/reacher_dataset_layout.py`` (2 NN datasets of 100 at 32 x 25, about 5 min on
the 2 cores of the 2026-12-24 evening host, 3-4x more on a slow one). The reacher issue's 20-minute goal reads the
whole batch instead, r1/62's ``lowered_nn_data_s``.
"""
from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time

import numpy as np

from reprolib.experiments.r1_reacher_trajectories import (
    CLASSES,
    SPLITS,
    ReacherTrajectoriesParams,
    class_spec,
    generate,
    generate_classes,
)
from reprolib.policies.reacher_trajectories import search_nn_policies
from reprolib.pipeline.benchmark import write_benchmark


def cpu_model() -> str:
    """The host CPU's model name (``/proc/cpuinfo``), or the platform's processor string."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def same_arrays(a: dict, b: dict) -> bool:
    """Whether two datasets hold byte-identical arrays under the same keys."""
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a if isinstance(a[k], np.ndarray))


def old_layout(params: ReacherTrajectoriesParams, names, workers: int):
    """The datasets one after another, each round's chunks over ``workers`` fresh processes: datasets, timing and
    wall seconds."""
    start, data, timing = time.perf_counter(), {}, []
    for name in names:
        for split in SPLITS:
            t0 = time.perf_counter()
            ds, record = generate(params, name, split, n_workers=workers, progress=False)
            data[(name, split)] = ds
            timing.append({"dataset": name, "split": split, "search_s": round(record["search_s"], 2),
                           "pybullet_s": round(record["pybullet_s"], 2),
                           "wall_s": round(time.perf_counter() - t0, 2)})
    return data, timing, time.perf_counter() - start


def new_layout(params: ReacherTrajectoriesParams, names):
    """One dataset per worker process (``generate_classes``): datasets, timing, wall s."""
    data, _, timing, wall = generate_classes(params, names, save=lambda path, ds: None)
    return {(n, s): data[n][s] for n in names for s in SPLITS}, timing, wall


def main(names, n: int, popsize: int, generations: int, workers: int, seed: int, root: str):
    allowed = [c for c in CLASSES if c.startswith("nn")]      # the searched classes: the layouts differ only there
    if not names or any(c not in allowed for c in names):
        raise SystemExit(f"--classes must name NN classes; got {list(names)}; allowed: {', '.join(allowed)}")
    if n < 1 or popsize < 2 or generations < 1 or workers < 2:
        raise SystemExit(f"need n >= 1, popsize >= 2, generations >= 1, workers >= 2; got n={n}, popsize={popsize}, "
                         f"generations={generations}, workers={workers}")
    n_datasets = len(names) * len(SPLITS)
    with tempfile.TemporaryDirectory() as tmp:
        def params(folder: str) -> ReacherTrajectoriesParams:
            return ReacherTrajectoriesParams(seed=seed, n_train=n, n_test=n, popsize=popsize, max_iter=generations,
                                             n_workers=workers, extra_classes=False,
                                             output_root=os.path.join(tmp, folder))

        policy, depth = class_spec(names[0])
        search_nn_policies(policy, depth, [seed], popsize=4, max_iter=1)      # fills numba's disk cache
        load_before = list(os.getloadavg())
        old, old_timing, old_wall = old_layout(params("old"), names, workers)
        print(f"old layout: {old_wall:.0f} s for {n_datasets} datasets", flush=True)
        new, new_timing, new_wall = new_layout(params("new"), names)
        print(f"new layout: {new_wall:.0f} s", flush=True)
    identical = all(same_arrays(old[key], new[key]) for key in old)
    cpu = cpu_model()
    path = write_benchmark(
        "reacher_dataset_layout", "datasets/h", 3600 * n_datasets / new_wall, 3600 * n_datasets / old_wall,
        goal=1.0, root=root, classes=list(names), n_per_dataset=n, popsize=popsize, generations=generations,
        workers=workers, seed=seed, new_layout_wall_s=new_wall, old_layout_wall_s=old_wall,
        new_layout_timing=new_timing, old_layout_timing=old_timing, identical_arrays=identical,
        cpu_model=cpu, cpu_count=os.cpu_count(), load_average_before=load_before,
        load_average_after=list(os.getloadavg()),
        note="run alone on the machine; new-layout seconds per dataset are one worker's, old-layout ones the "
             "dataset's wall clock over all workers")
    print(f"old / new wall {old_wall / new_wall:.2f}x ({old_wall:.0f} s against {new_wall:.0f} s); "
          f"identical arrays: {identical}; {cpu}")
    print(path)
    if not identical:
        raise SystemExit("the two layouts gave different datasets: the data must not depend on the split of the work")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--classes", nargs="+", default=["nn_d0"], help="NN classes, both splits each (R1: nn_d0)")
    parser.add_argument("--n", type=int, default=100, help="stable trajectories per dataset (R1: 100)")
    parser.add_argument("--popsize", type=int, default=32, help="CMA-ES population (r1/62: 32)")
    parser.add_argument("--generations", type=int, default=25, help="CMA-ES generations (r1/62: 25)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes in both layouts")
    parser.add_argument("--seed", type=int, default=0, help="root seed (r1/62's: 0)")
    parser.add_argument("--root", default=".", help="project root the record is written under")
    args = parser.parse_args()
    t0 = time.perf_counter()
    main(args.classes, args.n, args.popsize, args.generations, args.workers, args.seed, args.root)
    print(f"({time.perf_counter() - t0:.0f} s)")
