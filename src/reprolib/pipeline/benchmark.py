"""Benchmarks: speed measured side by side in one run, written as ratios (never asserted in tests)."""
from __future__ import annotations

import datetime as _dt
import time
from pathlib import Path

from .artifacts import BENCHMARKS, write_json
from .provenance import git_commit, library_versions, machine


def best_time(fn, repeats: int) -> float:
    """Smallest wall time (s) of ``repeats`` calls of ``fn`` (the least-disturbed measurement)."""
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def write_benchmark(name: str, metric: str, value: float, baseline: float, goal: float,
                    root: Path | str = ".", **details) -> Path:
    """``reports/benchmarks/<name>.json``: ratio = value / baseline, both measured in this run."""
    ratio = value / baseline
    record = {
        "name": name, "metric": metric, "value": value, "baseline": baseline, "ratio": ratio,
        "goal": goal, "goal_met": bool(ratio >= goal), "machine": machine(),
        "date": _dt.date.today().isoformat(), "git": git_commit(), "libraries": library_versions(),
        **details,
    }
    return write_json(Path(root) / BENCHMARKS / f"{name}.json", record)
