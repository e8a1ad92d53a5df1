"""Tiny tasks for testing and benchmarking :mod:`reprolib.pipeline.executor` (not used by any stage).

They live in the package, not in tests/, so that spawned processes and Ray workers can import them.
"""
from __future__ import annotations

import dataclasses
import os
import time

import numpy as np


@dataclasses.dataclass(frozen=True)
class DemoSpec:
    seed: int
    n: int = 16


def seeded_arrays(spec) -> np.ndarray:
    """A seeded draw: the same bytes for the same spec, wherever it runs."""
    seed, n = (spec.seed, spec.n) if isinstance(spec, DemoSpec) else (spec["seed"], spec.get("n", 16))
    rng = np.random.default_rng(seed)
    return rng.standard_normal((n, 3)) * rng.integers(1, 10)


def sleep_then_index(spec) -> int:
    """Sleep ``spec["sleep"]`` seconds, then return ``spec["i"]`` (order with unequal durations)."""
    time.sleep(spec["sleep"])
    return spec["i"]


def timed_interval(spec) -> tuple[float, float, int]:
    """Sleep ``spec["sleep"]`` seconds; return (start, end) wall-clock times and the worker's pid."""
    start = time.time()
    time.sleep(spec["sleep"])
    return start, time.time(), os.getpid()


def fail_if_asked(spec) -> int:
    """Raise ValueError where ``spec["fail"]``, else return ``spec["i"] * 10``."""
    if spec.get("fail"):
        raise ValueError(f"asked to fail (i={spec['i']})")
    return spec["i"] * 10


def crash_if_asked(spec) -> int:
    """Kill the worker process outright where ``spec["crash"]`` (never call it in-process)."""
    if spec.get("crash"):
        os._exit(3)
    return spec["i"]
