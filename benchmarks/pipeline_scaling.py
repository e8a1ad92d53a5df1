"""Scale-out of the pipeline's independent runs: one stage's runs on the executor's backends, measured side by
side, and the whole paper profile's wall time projected onto more cores from the durations the stages recorded.

Record ``pipeline_scaling`` (issue "Scale-out: independent runs on an executor", item 5):
    value    = speed-up of ``--n-tasks`` independent, seeded, single-process runs of one stage's work: wall seconds
               under ``REPROLIB_EXECUTOR=serial`` / wall seconds under ``REPROLIB_EXECUTOR=processes`` (the spawn
               pool sized to the CPUs of this process), both through ``reprolib.pipeline.executor.run_tasks``
    baseline = 1 (the serial wall over itself)
    goal     = ratio >= 1.8 (on 2 cores)
The runs are r1/50's model fits, :func:`reprolib.experiments.r1_cartpole_ablation.fit_all`, on a synthetic LQR training
set (``--n-train`` trajectories) with a ``--hidden`` x ``--epochs`` recipe, one model seed per run; every run trains with
one torch thread (``TrajectoryConfig.num_threads``; ``OMP_NUM_THREADS=1`` for the workers' evaluations). The process
pool's and Ray's walls include their start-up (spawned interpreters importing torch), which is what a stage pays;
Ray's ``ray.init`` is timed apart. Where Ray is importable the same runs go through ``REPROLIB_EXECUTOR=ray`` too (a
local Ray on this process's CPUs, or the cluster at ``$RAY_ADDRESS``) and its speed-up is in the details. The per-step
MSEs and sample counts of every run are compared byte for byte across the backends (``results_equal``).

Projected (details ``projection`` and ``reports/benchmarks/pipeline_scaling_projection.csv``, figure
``reports/benchmarks/pipeline_scaling.png``): the wall time of the whole paper profile, as the committed artifacts under
``--reports`` record it, on P cores (``--cores``) with an executor-backed runner. Model:

- A stage's wall ``W`` is ``stage_wall_s`` of ``reports/metrics/<stage>_timing.json`` (else ``wall_time_s`` of the
  provenance sidecar of ``reports/metrics/<stage>.json``). Its tasks are the independent runs its tables record a
  duration for (:data:`TASK_RULES`: dataset generations, model trainings, RL / imitation trainings, A3C runs; an R3 table
  contributes only the runs the stage itself trains, i.e. named after its own ``data`` outputs), each with the CPUs it
  used: the table's ``n_workers``/``threads`` column, else the ``n_workers`` parameter of the table's provenance
  (A3C workers, CMA-ES processes), else 1. Tables that depend on each other's results run as successive phases
  (r2/20: cross-validation, then the trainings, then the fix fine-tunes).
- Serial remainder ``R = max(0, W - sum_i d_i / k)``, ``d_i`` the recorded task seconds and ``k`` the number of tasks
  that ran at once when they were recorded: ``k = 1`` for a stage that runs its tasks one after another (every stage
  whose code does not call ``run_tasks``), ``k = min(n_tasks, M // max_i c_i)`` for one that runs them on the
  executor (``M`` the recording machine's CPUs from the provenance, ``c_i`` the task CPUs).
- A stage without recorded task durations is one task of ``W`` seconds on 1 CPU; a stage without ``W`` is missing and
  counts 0 (listed in the details).
- On P cores a stage takes ``T_s(P) = R + sum over phases of LS_P(tasks of the phase)``, ``LS_P`` the makespan of a
  greedy list schedule, longest task first (a task starts as soon as its ``min(c_i, P)`` CPUs are free).
- Stages run in DVC dependency order (a stage starts when the stages writing its ``inputs`` are done, from the data and
  report paths each stage writes) and independent stages run concurrently. ``critical_path(P) = max over stages of
  F_s``, ``F_s = max_{d in deps(s)} F_d + T_s(P)``: each stage owning P cores (the issue's model; a lower bound when
  concurrent stages would need more than P together). ``shared_cores(P)``: the same DAG list-scheduled on P cores in
  total (every ready task of every stage competes for them, longest first), the attainable figure.
  ``cpu_bound(P) = sum of CPU-seconds / P`` is a lower bound of both.
``--git-rev HEAD`` reads the artifacts as committed instead of the working tree (where a rerunning stage has removed
its outputs). Not modelled: splitting a recorded task further (e.g. a dataset's CMA-ES chunks over more processes),
the speed of the machine (the recorded seconds are of the 2-core machine that wrote the artifacts, loaded as it was).
"""
from __future__ import annotations

import argparse
import dataclasses
import hashlib
import heapq
import importlib.util
import io
import json
import math
import os
import re
import subprocess
import time
from pathlib import Path

import numpy as np

from reprolib.pipeline.artifacts import BENCHMARKS, atomic_path, stage_name, write_text
from reprolib.pipeline.benchmark import write_benchmark
from reprolib.pipeline.executor import ENV_VAR, available_cpus
from reprolib.pipeline.provenance import PROJECT_ROOT

NAME = "pipeline_scaling"
DEFAULT_CORES = (2, 8, 32, 128)


# --------------------------------------------------------------------------------------------- measured

def make_jobs(n_tasks: int, n_train: int, n_test: int, epochs: int, hidden: tuple[int, ...], batch_size: int,
              seed: int) -> dict:
    """``fit_all``'s argument: ``{("lqr", seed + k): (train, config, seed + k, evals, scaler)}``, one run per model seed
    on one LQR training set, evaluated on a test set, its no-policy input and the training set (as r1/50's runs)."""
    from reprolib.analysis.prediction_metrics import fit_minmax
    from reprolib.models.trajectory import TrajectoryConfig
    from reprolib.policies.trajectories import generate_lqr_dataset

    train, test = generate_lqr_dataset(n_train, seed), generate_lqr_dataset(n_test, seed + 1)
    config = TrajectoryConfig(hidden=tuple(hidden), epochs=epochs, batch_size=batch_size, num_threads=1)
    evals = {"test": (test, None), "zero_raw:test": (test, "raw"), "train": (train, None)}
    scaler = fit_minmax(train["states"])
    return {("lqr", seed + k): (train, config, seed + k, evals, scaler) for k in range(n_tasks)}


def result_bytes(results: dict) -> bytes:
    """The runs' per-step MSEs and sample counts as bytes, in job order (what must not depend on the backend)."""
    parts = []
    for job in sorted(results):
        r = results[job]
        parts.append(repr(job).encode() + int(r["n_samples"]).to_bytes(8, "little"))
        parts += [name.encode() + np.asarray(r["mse_t"][name]).tobytes() for name in sorted(r["mse_t"])]
    return b"".join(parts)


def run_backend(backend: str, jobs: dict) -> dict:
    """``fit_all(jobs)`` with ``$REPROLIB_EXECUTOR=backend``: wall seconds, per-task seconds, result bytes."""
    from reprolib.experiments.r1_cartpole_ablation import fit_all

    old = os.environ.get(ENV_VAR)
    os.environ[ENV_VAR] = backend
    try:
        start = time.perf_counter()
        results = fit_all(jobs, f"fits ({backend})", progress=False)
        wall = time.perf_counter() - start
    finally:
        if old is None:
            os.environ.pop(ENV_VAR, None)
        else:
            os.environ[ENV_VAR] = old
    task_s = [r["train_s"] + sum(r["eval_s"].values()) for r in (results[j] for j in jobs)]
    return {"wall_s": wall, "task_s": task_s, "bytes": result_bytes(results)}


def start_ray(cpus: int) -> tuple[object, float]:
    """``ray.init``: the cluster at ``$RAY_ADDRESS``, else a local one on ``cpus`` CPUs; (ray, seconds it took)."""
    import ray

    start = time.perf_counter()
    address = os.environ.get("RAY_ADDRESS")
    if address:
        ray.init(address=address, log_to_driver=False,
                 runtime_env={"env_vars": {k: "1" for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}})
    else:
        ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False, object_store_memory=200 * 1024**2)
    return ray, time.perf_counter() - start


def measure(args) -> dict:
    """Serial, processes and (if importable) Ray walls of the same runs, in one run; their agreement."""
    import torch

    torch.set_num_threads(1)
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):   # spawned workers (and a local Ray's) inherit these
        os.environ[var] = "1"
    jobs = make_jobs(args.n_tasks, args.n_train, args.n_test, args.epochs, tuple(args.hidden), args.batch_size,
                     args.seed)
    cpus = available_cpus()
    load_before = list(os.getloadavg())
    runs = {name: run_backend(name, jobs) for name in ("serial", "processes")}
    ray_note, ray_init_s, ray_version = None, None, None
    if args.no_ray:
        ray_note = "skipped (--no-ray)"
    elif importlib.util.find_spec("ray") is None:
        ray_note = "Ray is not importable (pip install -e '.[ray]')"
    if ray_note is None:
        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        ray, ray_init_s = start_ray(cpus)
        ray_version = ray.__version__
        try:
            runs["ray"] = run_backend("ray", jobs)
        finally:
            ray.shutdown()
    serial = runs["serial"]["wall_s"]
    equal = {name: run["bytes"] == runs["serial"]["bytes"] for name, run in runs.items()}
    return {
        "walls_s": {name: run["wall_s"] for name, run in runs.items()} | ({} if "ray" in runs else {"ray": None}),
        "speedups": {name: serial / run["wall_s"] for name, run in runs.items() if name != "serial"},
        "task_s": {name: {"sum": float(np.sum(run["task_s"])), "mean": float(np.mean(run["task_s"])),
                          "min": float(np.min(run["task_s"])), "max": float(np.max(run["task_s"]))}
                   for name, run in runs.items()},
        "results_equal": all(equal.values()), "results_equal_to_serial": equal,
        "results_sha256": {name: hashlib.sha256(run["bytes"]).hexdigest() for name, run in runs.items()},
        "ray_init_s": ray_init_s, "ray_version": ray_version, "ray_note": ray_note, "cpus": cpus,
        "load_average_before": load_before, "load_average_after": list(os.getloadavg()),
    }


# -------------------------------------------------------------------------------------------- projected

@dataclasses.dataclass(frozen=True)
class Rule:
    """How a table records a stage's independent runs: ``column`` holds a run's seconds (one row, one run).

    ``phase``: runs of a later phase start after the earlier phases' (they use their results). ``repeat_param``: a row
    is the mean of that many runs (a provenance parameter). ``per_model``: a row sums ``column`` over runs of
    ``per_model`` seconds each. ``skip``: rows {column: value} that repeat runs another table has. ``unless``: a table
    recording the same runs, preferred when present. ``own_runs``: keep only rows whose ``run`` is one of the stage's
    own ``data`` outputs (R3 tables list the runs they read, too)."""
    column: str
    phase: int = 0
    repeat_param: str | None = None
    per_model: str | None = None
    skip: tuple[tuple[str, str], ...] = ()
    unless: str | None = None
    own_runs: bool = False


_A3C = Rule("elapsed_s", own_runs=True)
#: Tables (their names in the notebook's own stage; a declared variant's carry its suffix) that record per-run seconds.
TASK_RULES: dict[str, Rule] = {
    "r1_cartpole_trajectory_datasets_timing": Rule("generation_s"),
    "r1_future_7_1_datasets_timing": Rule("generation_s"),
    "r1_future_7_1_datasets": Rule("generation_s", unless="r1_future_7_1_datasets_timing"),   # older artifacts
    "r1_reacher_trajectory_datasets_timing": Rule("generation_s"),
    "r1_ablation_lqr_timing": Rule("train_s", per_model="train_s_per_model"),
    "r1_ablation_nn_timing": Rule("train_s", per_model="train_s_per_model"),
    "r2_dataset_scenarios_timing": Rule("wall_time_s"),
    "r2_surrogate_cv_timing": Rule("train_s", phase=0),
    "r2_surrogate_metrics_per_seed_timing": Rule("train_s", phase=1),
    "r2_surrogate_training_timing": Rule("train_s", phase=1, repeat_param="n_seeds",
                                         unless="r2_surrogate_metrics_per_seed_timing"),
    "r2_surrogate_fix_timing": Rule("train_s", phase=2, repeat_param="fix_n_seeds", skip=(("variant", "baseline"),)),
    "r2_rl_training_timing": Rule("train_s"),
    "r2_imitation_training_timing": Rule("train_s"),
    "r3_car_training_timing": _A3C,
    "r3_ship_training_timing": _A3C,
    "r3_transfer_training_timing": _A3C,
    "r3_penalty_training_timing": _A3C,
}
CPU_COLUMNS = ("cpus", "n_workers", "workers", "threads")
LABEL_COLUMNS = ("run", "dataset", "split", "scenario", "surrogate", "model", "algo", "variant", "cell", "n_past",
                 "n_future", "fold", "seed")


@dataclasses.dataclass(frozen=True)
class Task:
    stage: str
    name: str
    seconds: float
    cpus: int = 1
    phase: int = 0
    source: str = ""


@dataclasses.dataclass
class StageCost:
    name: str
    deps: tuple[str, ...]
    wall_s: float | None = None
    wall_source: str | None = None
    tasks: list = dataclasses.field(default_factory=list)
    recorded_parallelism: int = 1
    remainder_s: float = 0.0
    tables_without_runs: list = dataclasses.field(default_factory=list)

    @property
    def kind(self) -> str:
        return "per-task" if self.tasks else ("single block" if self.wall_s is not None else "missing")

    def groups(self) -> list[list[Task]]:
        """What runs one after another: the serial remainder, then each phase's tasks (a block: one task)."""
        if not self.tasks:
            return [[Task(self.name, "whole stage", self.wall_s or 0.0, 1, 0, "stage_wall_s")]]
        out = [[Task(self.name, "serial remainder", self.remainder_s, 1, -1, "stage_wall_s")]] if self.remainder_s > 0 else []
        for phase in sorted({t.phase for t in self.tasks}):
            out.append([t for t in self.tasks if t.phase == phase])
        return out


class Reports:
    """Read-only access to a ``reports/`` folder: as on disk, or as committed at git revision ``rev`` (a running
    pipeline deletes a stage's outputs while it reruns it; a revision reads the artifacts as they were committed)."""

    def __init__(self, folder: Path | str, rev: str | None = None):
        self.folder, self.rev = Path(folder).resolve(), rev
        self._files = None
        if rev is not None:
            rel = self.folder.relative_to(PROJECT_ROOT).as_posix()
            listed = subprocess.run(["git", "ls-tree", "-r", "--name-only", rev, "--", rel], cwd=PROJECT_ROOT,
                                    capture_output=True, text=True, check=True).stdout.split()
            self._files = {f[len(rel) + 1:] for f in listed}
            self._rel = rel

    def __str__(self) -> str:
        return f"{self.folder} at git {self.rev}" if self.rev else str(self.folder)

    def exists(self, rel: str) -> bool:
        return rel in self._files if self.rev else (self.folder / rel).is_file()

    def text(self, rel: str) -> str | None:
        if not self.exists(rel):
            return None
        if self.rev:
            return subprocess.run(["git", "show", f"{self.rev}:{self._rel}/{rel}"], cwd=PROJECT_ROOT,
                                  capture_output=True, text=True, check=True).stdout
        try:
            return (self.folder / rel).read_text(encoding="utf-8")
        except OSError:
            return None

    def json(self, rel: str) -> dict | None:
        text = self.text(rel)
        try:
            return json.loads(text) if text is not None else None
        except ValueError:
            return None

    def csv(self, rel: str):
        import pandas as pd

        text = self.text(rel)
        return None if text is None else pd.read_csv(io.StringIO(text))


def _machine_cpus(prov: dict | None, default: int = 2) -> int:
    match = re.search(r"(\d+)\s*CPUs?", str((prov or {}).get("machine", "")))
    return int(match.group(1)) if match else default


def stage_dependencies(stages) -> dict[str, tuple[str, ...]]:
    """Per stage, the stages writing one of its ``inputs`` (the same path, or a path inside the other)."""
    outputs = {s.name: list(s.data) + list(s.report_outputs) for s in stages}
    deps = {}
    for s in stages:
        found = []
        for i in s.inputs:
            for other, paths in outputs.items():
                if other != s.name and other not in found and any(
                        p == i or i.startswith(p.rstrip("/") + "/") or p.startswith(i.rstrip("/") + "/") for p in paths):
                    found.append(other)
        deps[s.name] = tuple(found)
    return deps


def uses_executor(stage) -> bool:
    """Whether the stage's code (its notebook and their ``src/reprolib`` closure) runs tasks on ``run_tasks``."""
    from reprolib.pipeline.deps import source_closure, source_text

    if not stage.notebook or not (PROJECT_ROOT / stage.notebook).is_file():
        return False
    files = [stage.notebook] + [f for f in source_closure(stage.notebook) if f.endswith(".py")
                                and not f.endswith(("pipeline/executor.py", "pipeline/_executor_demo.py"))]
    return any("run_tasks(" in source_text(PROJECT_ROOT / f) for f in files)


def _label(row, columns) -> str:
    return ", ".join(f"{c}={row[c]}" for c in LABEL_COLUMNS if c in columns) or f"row {row.name}"


def table_tasks(stage, table: str, rule: Rule, reports: Reports) -> list[Task]:
    """The runs ``table`` records for ``stage`` under ``rule`` (empty if its column is absent)."""
    import pandas as pd

    df = reports.csv(f"tables/{table}.csv")
    if df is None or rule.column not in df.columns:
        return []
    prov = reports.json(f"tables/{table}.csv.prov.json") or {}
    params = prov.get("parameters", {}) or {}
    if rule.own_runs and "run" in df.columns and stage.data:
        df = df[df["run"].astype(str).isin({Path(d).name for d in stage.data})]
    for column, value in rule.skip:
        if column in df.columns:
            df = df[df[column].astype(str) != value]
    default_cpus = int(params.get("n_workers", 1) or 1)
    tasks = []
    for _, row in df.iterrows():
        seconds = pd.to_numeric(row[rule.column], errors="coerce")
        if not np.isfinite(seconds) or seconds <= 0:
            continue
        cpu_col = next((c for c in CPU_COLUMNS if c in df.columns and pd.notna(row[c])), None)
        cpus = max(1, int(row[cpu_col])) if cpu_col else default_cpus
        label = _label(row, df.columns)
        if rule.per_model and rule.per_model in df.columns and pd.notna(row[rule.per_model]) and row[rule.per_model] > 0:
            n, each = max(1, round(seconds / row[rule.per_model])), float(row[rule.per_model])
        else:
            n, each = int(params.get(rule.repeat_param, 1) or 1) if rule.repeat_param else 1, float(seconds)
        tasks += [Task(stage.name, label if n == 1 else f"{label} #{k}", each, cpus, rule.phase, table) for k in range(n)]
    return tasks


def stage_costs(stages, reports: Reports) -> dict[str, StageCost]:
    """Every stage's recorded wall, tasks, recorded parallelism and serial remainder (module docstring)."""
    deps = stage_dependencies(stages)
    costs = {}
    for s in stages:
        cost = StageCost(s.name, deps[s.name])
        timing = reports.json(f"metrics/{s.name}_timing.json")
        prov = reports.json(f"metrics/{s.name}_timing.json.prov.json")
        if timing and isinstance(timing.get("stage_wall_s"), (int, float)):
            cost.wall_s, cost.wall_source = float(timing["stage_wall_s"]), f"metrics/{s.name}_timing.json stage_wall_s"
        else:
            prov = reports.json(f"metrics/{s.name}.json.prov.json")
            if prov and isinstance(prov.get("wall_time_s"), (int, float)):
                cost.wall_s, cost.wall_source = float(prov["wall_time_s"]), f"metrics/{s.name}.json.prov.json wall_time_s"
        suffix = s.name[len(stage_name(s.notebook)):] if s.notebook else ""
        present = {t for t in s.timing_tables + s.tables if reports.exists(f"tables/{t}.csv")}
        for table in s.timing_tables + s.tables:
            base = table[:len(table) - len(suffix)] if suffix and table.endswith(suffix) else table
            rule = TASK_RULES.get(base)
            if table not in present:
                continue
            if rule is None or (rule.unless and rule.unless + suffix in present):
                if table in s.timing_tables:
                    cost.tables_without_runs.append(table)
                continue
            found = table_tasks(s, table, rule, reports)
            cost.tasks += found
            if not found:
                cost.tables_without_runs.append(table)
        if cost.tasks:
            if uses_executor(s):
                table_prov = reports.json(f"tables/{cost.tasks[0].source}.csv.prov.json") or prov
                cost.recorded_parallelism = max(1, min(len(cost.tasks),
                                                       _machine_cpus(table_prov) // max(t.cpus for t in cost.tasks)))
            serial_part = sum(t.seconds for t in cost.tasks) / cost.recorded_parallelism
            if cost.wall_s is None:
                cost.wall_s, cost.wall_source = serial_part, "sum of task seconds / recorded parallelism (no stage wall)"
            cost.remainder_s = max(0.0, cost.wall_s - serial_part)
        costs[s.name] = cost
    return costs


def simulate(costs: dict[str, StageCost], cores: int, deps: bool = True) -> tuple[float, dict[str, float]]:
    """List schedule of the stages' groups on ``cores`` CPUs in total, respecting the DAG if ``deps``: a ready task
    (its stage's earlier groups done, its stage's producers done) starts, longest first, when its CPUs are free.
    Returns (makespan, finish time per stage)."""
    groups = {name: cost.groups() for name, cost in costs.items()}
    waiting = {name: {d for d in cost.deps if d in costs} if deps else set() for name, cost in costs.items()}
    children = {name: [c for c in costs if name in waiting[c]] for name in costs}
    left, finish = {}, {}
    ready: list = []
    running: list = []
    seq = 0
    t, free = 0.0, cores

    def advance(name):
        nonlocal seq
        while groups[name]:
            group = groups[name].pop(0)
            if group:
                left[name] = len(group)
                for task in group:
                    heapq.heappush(ready, (-task.seconds, seq, name, task.seconds, min(task.cpus, cores)))
                    seq += 1
                return
        finish[name] = t
        for child in children[name]:
            waiting[child].discard(name)
            if not waiting[child]:
                advance(child)

    for name in costs:
        if not waiting[name]:
            advance(name)
    while ready or running:
        skipped = []
        while ready:
            item = heapq.heappop(ready)
            if item[4] <= free:
                free -= item[4]
                heapq.heappush(running, (t + item[3], item[1], item[2], item[4]))
            else:
                skipped.append(item)
        for item in skipped:
            heapq.heappush(ready, item)
        end, _, name, cpus = heapq.heappop(running)
        t, free = end, free + cpus
        left[name] -= 1
        if left[name] == 0:
            advance(name)
    return (max(finish.values()) if finish else 0.0), finish


def critical_path(costs: dict[str, StageCost], cores: int) -> tuple[float, list[str], dict[str, float]]:
    """Each stage on its own ``cores`` (its duration :func:`simulate` alone), stages after their producers:
    (longest path's seconds, its stages in order, each stage's duration)."""
    duration = {name: simulate({name: cost}, cores, deps=False)[0] for name, cost in costs.items()}
    finish, via = {}, {}

    def done(name):
        if name not in finish:
            preds = [d for d in costs[name].deps if d in costs]
            best = max(preds, key=done, default=None)
            finish[name] = (finish[best] if best else 0.0) + duration[name]
            via[name] = best
        return finish[name]

    last = max(costs, key=done)
    path = [last]
    while via[path[-1]]:
        path.append(via[path[-1]])
    return finish[last], path[::-1], duration


def project(reports: Reports, cores_list) -> dict:
    """The projection's records: per core count, per stage, the longest task, which stages had what."""
    from reprolib.pipeline.stages import STAGES

    costs = stage_costs(STAGES, reports)
    cpu_seconds = sum(t.seconds * t.cpus for c in costs.values() for g in c.groups() for t in g)
    sequential = sum(c.wall_s or 0.0 for c in costs.values())
    rows, per_stage = [], {name: {} for name in costs}
    for cores in list(cores_list) + [math.inf]:
        p = 10**9 if cores == math.inf else int(cores)
        cp, path, duration = critical_path(costs, p)
        shared = simulate(costs, p)[0]
        rows.append({"cores": "inf" if cores == math.inf else int(cores), "critical_path_s": cp,
                     "critical_path_h": cp / 3600, "shared_cores_s": shared, "shared_cores_h": shared / 3600,
                     "cpu_bound_h": 0.0 if cores == math.inf else cpu_seconds / p / 3600,
                     "sequential_recorded_h": sequential / 3600, "speedup_critical_path": sequential / cp if cp else None,
                     "speedup_shared_cores": sequential / shared if shared else None,
                     "critical_path_stages": " > ".join(path)})
        for name, seconds in duration.items():
            per_stage[name][str(rows[-1]["cores"])] = seconds
    every = [t for c in costs.values() for g in c.groups() for t in g]
    runs = [t for t in every if t.source != "stage_wall_s"]
    longest = max(every, key=lambda t: t.seconds)
    longest_run = max(runs, key=lambda t: t.seconds) if runs else None
    as_record = lambda t: {"stage": t.stage, "task": t.name, "seconds": t.seconds, "cpus": t.cpus, "source": t.source}
    stages = {name: {"kind": c.kind, "deps": list(c.deps), "wall_s": c.wall_s, "wall_source": c.wall_source,
                     "n_tasks": len(c.tasks), "task_s_sum": sum(t.seconds for t in c.tasks),
                     "task_cpus": sorted({t.cpus for t in c.tasks}), "task_tables": sorted({t.source for t in c.tasks}),
                     "recorded_parallelism": c.recorded_parallelism, "serial_remainder_s": c.remainder_s,
                     "timing_tables_without_runs": c.tables_without_runs, "projected_s": per_stage[name]}
              for name, c in costs.items()}
    return {
        "rows": rows, "stages": stages, "sequential_recorded_s": sequential, "cpu_seconds": cpu_seconds,
        "longest_task": as_record(longest), "longest_run": as_record(longest_run) if longest_run else None,
        "per_task_stages": [n for n, c in costs.items() if c.kind == "per-task"],
        "single_block_stages": [n for n, c in costs.items() if c.kind == "single block"],
        "missing_stages": [n for n, c in costs.items() if c.kind == "missing"],
    }


def write_projection(projection: dict, root: Path) -> tuple[Path, Path]:
    """The projection table (CSV) and figure (PNG) under ``root/reports/benchmarks``, atomically."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd

    out = Path(root) / BENCHMARKS
    table = write_text(out / f"{NAME}_projection.csv", pd.DataFrame(projection["rows"]).to_csv(index=False))
    rows = [r for r in projection["rows"] if r["cores"] != "inf"]
    floor = next(r for r in projection["rows"] if r["cores"] == "inf")
    cores = [r["cores"] for r in rows]
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    ax.plot(cores, [r["shared_cores_h"] for r in rows], "o-", label="P cores shared by all stages (list schedule)")
    ax.plot(cores, [r["critical_path_h"] for r in rows], "s--", label="critical path, each stage its own P cores (optimistic)")
    ax.plot(cores, [r["cpu_bound_h"] for r in rows], ":", color="grey", label="CPU-seconds / P (lower bound)")
    ax.axhline(projection["sequential_recorded_s"] / 3600, color="C3", lw=1,
               label="recorded: stages one after another (2 cores)")
    ax.axhline(floor["critical_path_h"], color="k", lw=1, ls="-.", label="unlimited cores (critical path)")
    ax.set_xscale("log", base=2)
    ax.set_xticks(cores, [str(c) for c in cores])
    ax.set_ylim(bottom=0)
    ax.set_xlabel("cores P (log scale)")
    ax.set_ylabel("projected wall time of the paper profile (h)")
    lt = projection["longest_task"]
    missing = projection["missing_stages"]
    ax.set_title(f"Recorded paper profile projected onto P cores; longest task: {lt['stage']} {lt['task']} "
                 f"({lt['seconds'] / 60:.0f} min)\nnot recorded, counted as 0: {', '.join(missing) or 'none'}", fontsize=8)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    figure = out / f"{NAME}.png"
    with atomic_path(figure) as tmp:
        fig.savefig(tmp, format="png", dpi=120)
    plt.close(fig)
    return table, figure


# ---------------------------------------------------------------------------------------------- main

def main(args) -> None:
    reports = Reports(args.reports, args.git_rev)
    projection = project(reports, args.cores)     # reads only: fails early on a broken artifact
    m = measure(args)
    serial, processes = m["walls_s"]["serial"], m["walls_s"]["processes"]
    table, figure = write_projection(projection, Path(args.root))
    path = write_benchmark(
        NAME, "speed-up (serial wall / processes wall)", serial / processes, 1.0, goal=1.8, root=args.root,
        measured={"stage_work": "r1/50 model fits (reprolib.experiments.r1_cartpole_ablation.fit_all)",
                  "n_tasks": args.n_tasks, "n_train": args.n_train, "n_test": args.n_test, "epochs": args.epochs,
                  "hidden": list(args.hidden), "batch_size": args.batch_size, "seed": args.seed, "torch_threads": 1,
                  **m},
        walls_s=m["walls_s"], ray_speedup=m["speedups"].get("ray"), results_equal=m["results_equal"],
        projection={"model": "see benchmarks/pipeline_scaling.py docstring", "reports": str(reports),
                    "per_cores": {str(r["cores"]): r for r in projection["rows"]},
                    "sequential_recorded_s": projection["sequential_recorded_s"],
                    "cpu_seconds": projection["cpu_seconds"], "stages": projection["stages"],
                    "table": str(table), "figure": str(figure)},
        longest_task=projection["longest_task"], longest_run=projection["longest_run"],
        per_task_stages=projection["per_task_stages"], single_block_stages=projection["single_block_stages"],
        missing_stages=projection["missing_stages"], cpu_count=os.cpu_count(),
        note="2 shared CPU cores, possibly loaded by other jobs while measured",
    )
    walls = ", ".join(f"{k} {v:.1f} s" for k, v in m["walls_s"].items() if v is not None)
    ray = m["speedups"].get("ray")
    print(f"{args.n_tasks} fits: {walls}; speed-up processes {serial / processes:.2f}x (goal 1.8x)"
          + (f", ray {ray:.2f}x (init {m['ray_init_s']:.1f} s)" if ray else f"; ray: {m['ray_note']}")
          + f"; results equal across backends: {m['results_equal']}")
    print(f"recorded stages one after another: {projection['sequential_recorded_s'] / 3600:.2f} h")
    for r in projection["rows"]:
        print(f"  {r['cores']:>4} cores: critical path {r['critical_path_h']:.2f} h, shared cores "
              f"{r['shared_cores_h']:.2f} h  ({r['critical_path_stages']})")
    lt = projection["longest_task"]
    print(f"longest task: {lt['stage']} / {lt['task']} ({lt['seconds']:.0f} s, {lt['cpus']} CPU); "
          f"single blocks: {', '.join(projection['single_block_stages']) or '-'}; "
          f"missing: {', '.join(projection['missing_stages']) or '-'}")
    print(path, table, figure, sep="\n")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--n-tasks", type=int, default=8, help="independent runs (model seeds), >= 8 for the record")
    parser.add_argument("--n-train", type=int, default=200, help="LQR training trajectories (250 steps) per run")
    parser.add_argument("--n-test", type=int, default=20, help="LQR test trajectories")
    parser.add_argument("--epochs", type=int, default=40, help="Adam epochs per run")
    parser.add_argument("--hidden", type=int, nargs="+", default=[128, 128], help="hidden layer widths")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-ray", action="store_true", help="skip the ray backend even if Ray is importable")
    parser.add_argument("--cores", type=int, nargs="+", default=list(DEFAULT_CORES), help="core counts projected")
    parser.add_argument("--reports", default=str(PROJECT_ROOT / "reports"),
                        help="reports/ folder whose recorded timings are projected")
    parser.add_argument("--git-rev", default=None, help="read --reports as committed at this git revision (e.g. HEAD) "
                        "instead of the working tree (where a running stage may have removed its outputs)")
    parser.add_argument("--root", default=".", help="project root the record is written under")
    args = parser.parse_args()
    t0 = time.perf_counter()
    main(args)
    print(f"({time.perf_counter() - t0:.0f} s)")
