"""Named, atomic, provenance-stamped artifacts.

A notebook opens one :class:`Run` and writes everything through it::

    run = Run("notebooks/r1/10_cartpole_lqr.ipynb", params, seed=params.seed, root=params.output_root)
    run.table(df, "r1_fig04_poles")          -> reports/tables/r1_fig04_poles.{csv,md}
    run.figure(fig, "r1_fig04a_poles_open_loop", caption=...)  -> reports/figures/....png
    run.metrics({...})                       -> reports/metrics/r1_10_cartpole_lqr.json
    run.arrays("r1/cartpole_lqr_rollout", s=...)  -> data/r1/cartpole_lqr_rollout.npz

Every file is written to a temporary name in its folder and renamed into place, so an interrupted
stage never leaves a half-written artifact. Beside each artifact ``<file>.prov.json`` records the
notebook, parameters, git commit, seed, wall time and library versions. Tables, metrics and arrays
hold no timestamps, so the same seed gives byte-identical files.
"""
from __future__ import annotations

import contextlib
import json
import math
import os
import time
import zipfile
from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd

from .provenance import provenance_record

TABLES, FIGURES, METRICS, BENCHMARKS = "reports/tables", "reports/figures", "reports/metrics", "reports/benchmarks"


@contextlib.contextmanager
def atomic_path(path: Path | str):
    """Yield a temporary path beside ``path``; rename it onto ``path`` only if the block succeeds."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


# np.savez stamps each zip entry with the current time, so saving the same arrays a second later gives
# other bytes (and DVC sees a changed output). This writer is np.savez's format with a fixed timestamp.
_ZIP_EPOCH = (1980, 1, 1, 0, 0, 0)


def write_npz(path: Path | str, arrays: Mapping) -> Path:
    """Atomically write ``arrays`` as an uncompressed ``.npz`` (``np.load`` reads it; no pickles) whose
    bytes depend only on the keys, their order and the arrays."""
    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            for key, value in arrays.items():
                with zf.open(zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_EPOCH), "w", force_zip64=True) as f:
                    np.lib.format.write_array(f, np.asanyarray(value), allow_pickle=False)
    return Path(path)


def write_text(path: Path | str, text: str) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _finite_or_str(value):
    """JSON has no inf/NaN: store them as the strings 'inf', '-inf', 'nan' (honestly, not as null)."""
    if isinstance(value, (float, np.floating)) and not math.isfinite(value):
        return str(float(value))
    if isinstance(value, dict):
        return {k: _finite_or_str(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_str(v) for v in value]
    return value


def write_json(path: Path | str, obj) -> Path:
    text = json.dumps(_finite_or_str(obj), indent=2, sort_keys=True, default=_json_default) + "\n"
    return write_text(path, text)


def stage_name(notebook: str | Path) -> str:
    """``notebooks/r1/10_cartpole_lqr.ipynb`` -> ``r1_10_cartpole_lqr`` (the stage and metrics name)."""
    notebook = Path(notebook)
    return f"{notebook.parent.name}_{notebook.stem}"


class Run:
    """The artifacts of one notebook execution, all stamped with the same provenance."""

    def __init__(self, notebook: str, params, seed: int | None, root: Path | str = "."):
        self.notebook = str(notebook)
        self.name = stage_name(notebook)
        self.params = params
        self.seed = seed
        self.root = Path(root)
        self.started = time.perf_counter()
        self.written: list[Path] = []

    def path(self, relative: str | Path) -> Path:
        return self.root / relative

    def stamp(self, path: Path, **extra) -> Path:
        """Write the provenance sidecar of an artifact written by other means (e.g. a dataset saver)."""
        path = Path(path)
        record = provenance_record(self.notebook, self.params, self.seed, time.perf_counter() - self.started)
        record.update(extra)
        write_json(path.with_name(path.name + ".prov.json"), record)
        self.written.append(path)
        return path

    def table(self, df: pd.DataFrame, name: str, float_format: str = "%.6g", caption: str = "") -> Path:
        """Write ``reports/tables/<name>.csv`` and a Markdown twin ``<name>.md``."""
        csv = self.path(f"{TABLES}/{name}.csv")
        with atomic_path(csv) as tmp:
            df.to_csv(tmp, index=False, float_format=float_format, lineterminator="\n")
        write_text(csv.with_suffix(".md"), df.to_markdown(index=False, floatfmt=float_format[1:]) + "\n")
        return self.stamp(csv, caption=caption)

    def figure(self, fig, name: str, caption: str) -> Path:
        """Write ``reports/figures/<name>.png`` (named after the paper figure it reproduces)."""
        png = self.path(f"{FIGURES}/{name}.png")
        with atomic_path(png) as tmp:
            fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight", metadata={"Software": None})
        return self.stamp(png, caption=caption)

    def metrics(self, values: dict) -> Path:
        """Write the stage's headline numbers to ``reports/metrics/<stage>.json`` (``dvc metrics show``)."""
        return self.stamp(write_json(self.path(f"{METRICS}/{self.name}.json"), values))

    def arrays(self, name: str, **arrays) -> Path:
        """Write NumPy arrays to ``data/<name>.npz`` (uncompressed, keys as given)."""
        npz = write_npz(self.path(f"data/{name}.npz"), {k: np.asarray(v) for k, v in arrays.items()})
        return self.stamp(npz, arrays={k: list(np.shape(v)) for k, v in arrays.items()})
