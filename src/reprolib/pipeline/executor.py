"""Independent, fully seeded runs on an executor: the 2-core default, in-process, or a Ray cluster.

:func:`run_tasks` maps ``fn`` over ``specs`` and returns the results **in spec order**.

Conventions:

- ``fn`` is a picklable top-level function (defined in an importable module, not in a notebook
  cell; a script calling ``processes`` guards its entry point with ``if __name__ == "__main__":``)
  taking one spec: a dict or a small frozen dataclass. Each task's seed comes from its spec;
  the executor never draws randomness and only orders results by spec index, so results are
  byte-identical whatever the backend and the pool size.
- Backends: ``serial`` (in-process, in order), ``processes`` (the default: a "spawn" process pool
  sized to the CPUs this process may use, which starts a task only when its ``cpus_per_task`` are
  free), ``ray`` (Ray remote tasks with ``num_cpus=cpus_per_task``, on the cluster at
  ``$RAY_ADDRESS`` or a local one; ``pip install -e '.[ray]'``; reprolib must be importable on
  every node; numpy arrays may come back read-only, zero-copy from Ray's object store).
  ``backend=None`` reads ``$REPROLIB_EXECUTOR`` (default ``processes``).
- ``cpus_per_task`` (an int >= 1, or a callable spec -> int) is what a task may use; a task that
  runs threads sizes them from its spec (e.g. ``torch.set_num_threads``), the executor sets none.
- A failing task does not stop the others: once all have run, :class:`TaskError` names the failing
  spec(s) and carries the other results (``err.results``, ``err.failures``).
- A task that writes files writes them in its own directory, :func:`task_dir`, and atomically:
  under a temporary name, then renamed onto the final one (``reprolib.pipeline.atomic.atomic_path``
  for a file; for a directory, fill ``<dir>.tmp-<pid>``, then ``os.rename`` it to ``<dir>``, which
  fails if another run already completed it), so that a killed or repeated run never leaves a
  half-written result under the final name.
- :func:`executor_provenance` is what a provenance record stores about the executor.

Hand-written on purpose: a thin layer over :mod:`concurrent.futures` and Ray, which do the real work
(processes, scheduling across nodes, transport); it adds only what they leave to the caller here:
one backend switch, per-task CPU accounting for the process pool, results in spec order, and
failures collected rather than raised at the first one.
"""
from __future__ import annotations

import collections.abc
import concurrent.futures
import contextlib
import dataclasses
import hashlib
import json
import math
import multiprocessing
import numbers
import os
import re
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any

BACKENDS = ("serial", "processes", "ray")
DEFAULT_BACKEND = "processes"
ENV_VAR = "REPROLIB_EXECUTOR"
RAY_INSTALL_HINT = "pip install -e '.[ray]'"

_MAX_NAMED_FAILURES = 5  # failures spelled out in a TaskError's message (all are in err.failures)
_MAX_SPEC_REPR = 300


class TaskError(RuntimeError):
    """One or more tasks failed; the others ran to completion.

    ``results``: one entry per spec, ``None`` where the task failed; ``failures``: {spec index:
    traceback text}; ``specs``: the specs, as given.
    """

    def __init__(self, message: str, results: list, failures: dict[int, str], specs: Sequence):
        super().__init__(message)
        self.results = results
        self.failures = failures
        self.specs = specs

    def __reduce__(self):  # picklable, e.g. out of a worker that itself ran tasks
        return type(self), (str(self), self.results, self.failures, self.specs)


def available_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one, else the CPU count)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def backend_name(backend: str | None = None) -> str:
    """The backend ``run_tasks(..., backend=backend)`` uses: ``backend``, else ``$REPROLIB_EXECUTOR``,
    else ``processes``. Raises ValueError for any other name."""
    source = "backend argument"
    if backend is None:
        backend = os.environ.get(ENV_VAR, "").strip() or DEFAULT_BACKEND
        source = f"${ENV_VAR}"
    if not isinstance(backend, str) or backend.strip().lower() not in BACKENDS:
        raise ValueError(f"unknown executor backend {backend!r} (from the {source}); "
                         f"allowed: {', '.join(BACKENDS)}")
    return backend.strip().lower()


def executor_provenance(backend: str | None = None) -> dict:
    """A small JSON-able record of the executor: backend, CPUs available here, Ray address (if any).

    Ray is not imported for it; where it is already initialised, the record also has the cluster's
    address and CPU count.
    """
    name = backend_name(backend)
    record = {"backend": name, "cpus": available_cpus(), "ray_address": None}
    if name == "ray":
        record["ray_address"] = os.environ.get("RAY_ADDRESS") or None
        ray = sys.modules.get("ray")
        if ray is not None and ray.is_initialized():
            with contextlib.suppress(Exception):  # a client-mode Ray may not tell: keep $RAY_ADDRESS
                record["ray_address"] = ray.get_runtime_context().gcs_address
            record["ray_cpus"] = int(ray.cluster_resources().get("CPU", 0))
    return record


def run_tasks(fn: Callable[[Any], Any], specs: Sequence, cpus_per_task: int | Callable[[Any], int] = 1,
              backend: str | None = None, desc: str | None = None, progress: bool = True,
              seconds: list | None = None) -> list:
    """``[fn(spec) for spec in specs]`` on the chosen backend (module docstring), in spec order.

    ``cpus_per_task``: an int >= 1, or a callable spec -> int; with ``processes`` it may not exceed
    :func:`available_cpus`. ``desc``: the progress bar's label (default: ``fn``'s name). ``seconds``: a list
    that gets each task's wall seconds (measured around ``fn`` where it ran; NaN for a task that died), in
    spec order, whether or not tasks failed -- what a stage records so the scaling benchmark can project
    its critical path. Raises :class:`TaskError` after all tasks have run if any failed.
    """
    if not isinstance(specs, collections.abc.Sequence) or isinstance(specs, (str, bytes, bytearray)):
        raise TypeError(f"specs must be a sequence (a list or tuple) of specs, got {type(specs).__name__}")
    if not callable(fn):
        raise TypeError(f"fn must be callable, got {fn!r}")
    name = backend_name(backend)
    specs = list(specs)
    needs = [_cpus_of(cpus_per_task, spec, i) for i, spec in enumerate(specs)]
    if name == "processes":
        cpus = available_cpus()
        for i, need in enumerate(needs):
            if need > cpus:
                raise ValueError(f"cpus_per_task={need} (spec {i}: {_short_repr(specs[i])}) exceeds the "
                                 f"{cpus} CPUs available to the 'processes' backend")
    if not specs:
        return []
    run = {"serial": _run_serial, "processes": _run_processes, "ray": _run_ray}[name]
    from tqdm.auto import tqdm

    outcomes: list = [None] * len(specs)
    with tqdm(total=len(specs), desc=desc or getattr(fn, "__name__", "tasks"), disable=not progress) as bar:
        run(fn, specs, needs, outcomes, bar)
    if seconds is not None:
        seconds.extend(o[-1] for o in outcomes)
    return _collect(specs, outcomes)


def task_dir(root: Path | str, spec) -> Path:
    """``root / "<slug>-<hash>"``: the run directory of one spec, the same on every machine and run.

    The hash is the first 12 hex digits of the sha256 of the spec's canonical JSON (sorted keys,
    no spaces; a dataclass as its fields, so it equals the same dict); the slug, for a person, is
    made of the spec's first few scalar fields. Distinct specs get distinct directories. Nothing is
    created here: the task writes there atomically (module docstring).
    """
    fields = _spec_fields(spec)
    canonical = json.dumps(fields, sort_keys=True, separators=(",", ":"), default=_json_default)
    digest = hashlib.sha256(canonical.encode()).hexdigest()[:12]
    parts = []
    if isinstance(fields, dict):
        for key in sorted(fields, key=str):
            value = fields[key]
            if isinstance(value, (str, numbers.Number)):
                parts.append(f"{key}-{value}")
            if len(parts) == 3:
                break
    slug = re.sub(r"[^A-Za-z0-9.-]+", "_", "_".join(parts)).strip("._-")[:48]
    return Path(root) / (f"{slug}-{digest}" if slug else digest)


# --- internals -------------------------------------------------------------------------------------

def _cpus_of(cpus_per_task, spec, index: int) -> int:
    need = cpus_per_task(spec) if callable(cpus_per_task) else cpus_per_task
    if isinstance(need, bool) or not isinstance(need, numbers.Integral):
        raise TypeError(f"cpus_per_task must be an int >= 1, got {need!r} (spec {index}: {_short_repr(spec)})")
    if need < 1:
        raise ValueError(f"cpus_per_task must be an int >= 1, got {need!r} (spec {index}: {_short_repr(spec)})")
    return int(need)


def _invoke(fn, spec):
    """Run one task where it is executed; its failure comes back as text (exceptions may not pickle)."""
    start = time.perf_counter()
    try:
        value = fn(spec)
        return True, value, time.perf_counter() - start
    except (Exception, SystemExit) as exc:  # noqa: BLE001 -- any task failure is reported, not raised here
        return False, f"{type(exc).__name__}: {exc}", traceback.format_exc(), time.perf_counter() - start


def _failure(exc: BaseException, what: str | None = None) -> tuple:
    """An outcome for a task that failed outside ``_invoke`` (a dead worker, an unpicklable spec)."""
    summary = f"{type(exc).__name__}: {exc}" if what is None else f"{what} ({type(exc).__name__}: {exc})"
    return False, summary, "".join(traceback.format_exception(exc)), math.nan


def _run_serial(fn, specs, needs, outcomes, bar):
    for i, spec in enumerate(specs):
        outcomes[i] = _invoke(fn, spec)
        bar.update(1)


def _run_processes(fn, specs, needs, outcomes, bar):
    cpus = available_cpus()
    workers = max(1, min(len(specs), cpus // min(needs)))
    context = multiprocessing.get_context("spawn")  # no fork of a threaded parent (tqdm's monitor)

    def new_pool():
        return concurrent.futures.ProcessPoolExecutor(workers, mp_context=context)

    pool = new_pool()
    running: dict[concurrent.futures.Future, int] = {}
    free, next_index = cpus, 0
    try:
        while next_index < len(specs) or running:
            # Start tasks in spec order while the next one's CPUs are free.
            while next_index < len(specs) and needs[next_index] <= free and len(running) < workers:
                running[pool.submit(_invoke, fn, specs[next_index])] = next_index
                free -= needs[next_index]
                next_index += 1
            done, _ = concurrent.futures.wait(running, return_when=concurrent.futures.FIRST_COMPLETED)
            broken = False
            for future in done:
                i = running.pop(future)
                free += needs[i]
                try:
                    outcomes[i] = future.result()
                except BrokenProcessPool as exc:
                    broken = True
                    outcomes[i] = _failure(exc, "a worker process died while this task was running")
                except Exception as exc:  # noqa: BLE001 -- e.g. a spec or result that does not pickle
                    outcomes[i] = _failure(exc)
                bar.update(1)
            if broken:  # the other running tasks of the dead pool fail with it; go on with a new pool
                pool.shutdown(wait=False, cancel_futures=True)
                pool = new_pool()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _import_ray():
    try:
        import ray
    except ImportError as exc:
        raise ImportError(f"the 'ray' executor backend needs Ray, which is not installed: {RAY_INSTALL_HINT}") from exc
    return ray


def _run_ray(fn, specs, needs, outcomes, bar):
    ray = _import_ray()
    if not ray.is_initialized():
        ray.init(address=os.environ.get("RAY_ADDRESS"))  # None: start a local Ray on this machine
    remote = ray.remote(_invoke)
    fn_ref = ray.put(fn)
    pending = {remote.options(num_cpus=need).remote(fn_ref, spec): i for i, (spec, need) in enumerate(zip(specs, needs))}
    try:
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                i = pending.pop(ref)
                try:
                    outcomes[i] = ray.get(ref)
                except Exception as exc:  # noqa: BLE001 -- a crashed worker, a lost node (after Ray's retries)
                    outcomes[i] = _failure(exc)
                bar.update(1)
    finally:
        for ref in pending:  # interrupted: do not leave tasks running on the cluster
            ray.cancel(ref)


def _collect(specs, outcomes) -> list:
    results, failures, named = [], {}, []
    for i, (ok, *rest) in enumerate(outcomes):
        if ok:
            results.append(rest[0])
            continue
        summary, tb, _ = rest
        results.append(None)
        failures[i] = tb
        if len(named) < _MAX_NAMED_FAILURES:
            named.append(f"task {i}, spec {_short_repr(specs[i])}: {summary}")
    if failures:
        more = f"\n  ... and {len(failures) - len(named)} more" if len(failures) > len(named) else ""
        message = (f"{len(failures)} of {len(specs)} tasks failed (the others completed; see .results, "
                   f".failures):\n  " + "\n  ".join(named) + more)
        raise TaskError(message, results, failures, specs)
    return results


def _short_repr(spec) -> str:
    text = repr(spec)
    return text if len(text) <= _MAX_SPEC_REPR else text[:_MAX_SPEC_REPR - 3] + "..."


def _spec_fields(spec):
    if dataclasses.is_dataclass(spec) and not isinstance(spec, type):
        return dataclasses.asdict(spec)
    return spec


def _json_default(value):
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return dataclasses.asdict(value)
    if isinstance(value, Path):
        return str(value)
    if hasattr(value, "tolist"):  # numpy scalars and arrays
        return value.tolist()
    if isinstance(value, (set, frozenset)):
        return sorted(value, key=repr)
    raise TypeError(f"task_dir: a spec field of type {type(value).__name__} has no canonical JSON: {value!r}")
