"""Provenance: what produced an artifact (notebook, parameters, git commit, seed, time, versions)."""
from __future__ import annotations

import dataclasses
import datetime as _dt
import importlib.metadata
import platform
import subprocess
from pathlib import Path

from .executor import executor_provenance

# Libraries whose versions are recorded with every artifact.
TRACKED_LIBRARIES = (
    "reprolib", "numpy", "scipy", "pandas", "torch", "gymnasium", "cma", "pybullet",
    "matplotlib", "stable-baselines3", "torch-geometric", "papermill", "ray",
)


# What "dirty" looks at: the inputs of the pipeline, not its outputs (which a running stage rewrites).
SOURCE_PATHS = ("src", "notebooks", "benchmarks", "params.yaml", "dvc.yaml", "pyproject.toml", "requirements.lock")


# The checkout this reprolib was imported from (src/reprolib/pipeline/provenance.py -> project root).
PROJECT_ROOT = Path(__file__).resolve().parents[3]


def git_commit(root: Path | str = PROJECT_ROOT) -> dict:
    """The commit of the working tree at ``root`` and whether its tracked sources differ from it."""
    def git(*args):
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, check=False)

    head = git("rev-parse", "HEAD")
    if head.returncode != 0:
        return {"commit": None, "dirty": None}
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", *SOURCE_PATHS).stdout.strip() != ""
    return {"commit": head.stdout.strip(), "dirty": dirty}


def library_versions() -> dict:
    versions = {"python": platform.python_version()}
    for name in TRACKED_LIBRARIES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def machine() -> str:
    import os

    return f"{platform.machine()} {platform.processor() or platform.system()}, {os.cpu_count()} CPUs"


def provenance_record(notebook: str, params, seed: int | None, wall_time_s: float) -> dict:
    """One JSON-able record; ``params`` is a dataclass (or dict) of the run's parameters. ``executor``: the
    backend of ``$REPROLIB_EXECUTOR`` the run's independent tasks used (:func:`~reprolib.pipeline.executor.executor_provenance`),
    recorded, never a parameter: switching backend does not change a result, so it must not rerun a stage."""
    if dataclasses.is_dataclass(params):
        params = dataclasses.asdict(params)
    return {
        "notebook": notebook,
        "parameters": params,
        "seed": seed,
        "git": git_commit(),
        "wall_time_s": round(wall_time_s, 3),
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": machine(),
        "executor": executor_provenance(),
        "libraries": library_versions(),
    }
