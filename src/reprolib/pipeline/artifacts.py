"""Named, atomic, provenance-stamped artifacts.

A notebook opens one :class:`Run` and writes everything through it::

    run = Run("notebooks/r1/10_cartpole_lqr.ipynb", params, seed=params.seed, root=params.output_root)
    run.table(df, "r1_fig04_poles")          -> reports/tables/r1_fig04_poles.{csv,md}
    run.figure(fig, "r1_fig04a_poles_open_loop", caption=...)  -> reports/figures/....png
    run.metrics({...}, headline=[...])       -> reports/metrics/r1_10_cartpole_lqr.json (+ _headline.json)
    run.timings({...})                       -> reports/metrics/r1_10_cartpole_lqr_timing.json
    run.arrays("r1/cartpole_lqr_rollout", s=...)  -> data/r1/cartpole_lqr_rollout.npz

Every file is written to a temporary name in its folder and renamed into place, so an interrupted
stage never leaves a half-written artifact. Beside each artifact ``<file>.prov.json`` records the
notebook, parameters, git commit, seed, wall time and library versions. Result tables, metrics and
arrays hold no timestamps or wall-clock numbers (those go to timing tables and ``run.timings``), so the
same seed gives byte-identical files.
"""
from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import time
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
import yaml

from .atomic import atomic_path
from .executor import backend_name
from .npz import write_npz
from .paper_values import paper_beside_ours, published_layout
from .provenance import PROJECT_ROOT, provenance_record

__all__ = ["Run", "atomic_path", "write_json", "write_npz", "write_text"]

TABLES, FIGURES, METRICS, BENCHMARKS = "reports/tables", "reports/figures", "reports/metrics", "reports/benchmarks"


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


def _profile(path: str) -> dict:
    """A params file as committed (``git show HEAD:<path>``), else as on disk; {} if neither exists."""
    import subprocess

    shown = subprocess.run(["git", "show", f"HEAD:{path}"], cwd=PROJECT_ROOT, capture_output=True, text=True)
    if shown.returncode == 0:
        return yaml.safe_load(shown.stdout) or {}
    file = PROJECT_ROOT / path
    return (yaml.safe_load(file.read_text()) or {}) if file.exists() else {}


def profile_label(stage: str, params) -> str:
    """"" for the paper-scale parameters of ``stage`` (committed ``params.yaml``), "quick profile" for
    those with ``params-quick.yaml`` applied, else "not the paper profile"."""
    values = dataclasses.asdict(params) if dataclasses.is_dataclass(params) else dict(params or {})
    paper = _profile("params.yaml").get(stage)
    if not paper:
        return ""
    ours = json.loads(json.dumps({k: values.get(k) for k in paper}, default=str))   # tuples -> lists
    if ours == paper:
        return ""
    quick = {**paper, **(_profile("params-quick.yaml").get(stage) or {})}
    return "quick profile" if ours == quick else "not the paper profile"


def stage_name(notebook: str | Path) -> str:
    """``notebooks/r1/10_cartpole_lqr.ipynb`` -> ``r1_10_cartpole_lqr`` (the stage and metrics name)."""
    notebook = Path(notebook)
    return f"{notebook.parent.name}_{notebook.stem}"


class Run:
    """The artifacts of one notebook execution, all stamped with the same provenance.

    ``suffix`` (e.g. ``"_lr1e4"``) marks a second stage of the same notebook (a declared variant): the
    stage is ``<notebook stage><suffix>`` (its ``params.yaml`` section and metrics files), and every table,
    figure and array name the notebook passes gets the suffix, so the two stages never share an output."""

    def __init__(self, notebook: str, params, seed: int | None, root: Path | str = ".", suffix: str = ""):
        if suffix and not re.fullmatch(r"_[a-z0-9_]+", suffix):
            raise ValueError(f"suffix must be '' or '_' followed by lower-case letters, digits, '_'; got {suffix!r}")
        backend_name()   # an unknown $REPROLIB_EXECUTOR stops the run here, before any work, not at its first task
        self.notebook = str(notebook)
        self.suffix = suffix
        self.name = stage_name(notebook) + suffix
        self.params = params
        self.seed = seed
        self.root = Path(root)
        self.started = time.perf_counter()
        self.written: list[Path] = []

    def path(self, relative: str | Path) -> Path:
        return self.root / relative

    def _named(self, name: str) -> str:
        """An artifact name with this run's suffix (before an extension such as ``.gif``)."""
        stem, dot, ext = name.partition(".")
        return f"{stem}{self.suffix}{dot}{ext}"

    def stamp(self, path: Path, **extra) -> Path:
        """Write the provenance sidecar of an artifact written by other means (e.g. a dataset saver)."""
        path = Path(path)
        record = provenance_record(self.notebook, self.params, self.seed, time.perf_counter() - self.started)
        record.update(extra)
        write_json(path.with_name(path.name + ".prov.json"), record)
        self.written.append(path)
        return path

    def table(self, df: pd.DataFrame, name: str, float_format: str = "%.6g", caption: str = "",
              conventions: str = "", paper: str | None = None) -> Path:
        """Write ``reports/tables/<name>.csv`` and a Markdown twin ``<name>.md`` that opens with the caption
        and the ``conventions`` (units, normalisation, what a CI brackets). When ``name`` (or ``paper``, for a
        table holding part of a published one's rows) is a published table (``data/paper_values/<name>.csv``),
        the Markdown shows the paper's column and ``ours / paper`` beside each of ours
        (:func:`~reprolib.pipeline.paper_values.paper_beside_ours`); the CSV holds ours only."""
        csv = self.path(f"{TABLES}/{self._named(name)}.csv")
        with atomic_path(csv) as tmp:
            df.to_csv(tmp, index=False, float_format=float_format, lineterminator="\n")
        published = published_layout(PROJECT_ROOT, paper or name)
        if published:
            text = df.astype(object).map(lambda v: float_format % v if isinstance(v, (float, np.floating)) else str(v))
            shown = paper_beside_ours(published["paper"], text, published["keys"], published["metrics"])
            table = shown.to_markdown(index=False, disable_numparse=True) + "\n"
        else:
            table = df.to_markdown(index=False, floatfmt=float_format[1:]) + "\n"
        head = "\n\n".join(filter(None, (caption, f"Conventions: {conventions}" if conventions else "",
                                          "Paper columns: the report's published values; ratio = ours / paper."
                                          if published else "")))
        write_text(csv.with_suffix(".md"), f"{head}\n\n{table}" if head else table)
        return self.stamp(csv, caption=caption, **({"conventions": conventions} if conventions else {}))

    def figure(self, fig, name: str, caption: str) -> Path:
        """Write ``reports/figures/<name>.png`` (named after the paper figure it reproduces). A figure made
        with other parameters than the paper profile carries the :func:`profile_label` in its title, so a
        quick figure is never mistaken for a paper-scale one."""
        label = profile_label(self.name, self.params)
        if label:
            title = fig.get_suptitle()
            fig.suptitle(f"{title}  [{label}]" if title else f"[{label}]")
        png = self.path(f"{FIGURES}/{self._named(name)}.png")
        with atomic_path(png) as tmp:
            fig.savefig(tmp, format="png", dpi=120, bbox_inches="tight", metadata={"Software": None})
        return self.stamp(png, caption=caption)

    def metrics(self, values: dict, headline: Sequence[str]) -> Path:
        """Write the stage's results to ``reports/metrics/<stage>.json`` and the few numbers a reader wants
        first (``headline``, keys of ``values``) to ``<stage>_headline.json``, which is what ``dvc metrics
        show`` prints. Wall-clock numbers go to :meth:`timings` instead, so reruns diff clean."""
        missing = [k for k in headline if k not in values]
        if missing or not headline:
            raise ValueError(f"headline keys {missing or '(none given)'} must be keys of the metrics; "
                             f"they are: {', '.join(values)}")
        self.stamp(write_json(self.path(f"{METRICS}/{self.name}_headline.json"), {k: values[k] for k in headline}))
        return self.stamp(write_json(self.path(f"{METRICS}/{self.name}.json"), values))

    def timings(self, values: dict | None = None) -> Path:
        """Write wall-clock measurements to ``reports/metrics/<stage>_timing.json``, with ``stage_wall_s``
        (seconds since this Run opened) added. Call it last: it is the stage's measured cost. So that a reader
        can tell a contended measurement from an idle one, the machine's ``cpu_count`` and its load averages
        (runnable processes over the last 1 and 15 min, ``os.getloadavg``) when the stage ends are added too:
        a 15-min load above ``cpu_count`` means other jobs shared the cores during the measurement."""
        values = dict(values or {})
        written_here = ("stage_wall_s", "cpu_count", "load_avg_1min", "load_avg_15min")
        clash = [k for k in written_here if k in values]
        if clash:
            raise ValueError(f"{clash} are written by Run.timings itself")
        values["stage_wall_s"] = round(time.perf_counter() - self.started, 3)
        load1, _, load15 = os.getloadavg()
        values.update(cpu_count=os.cpu_count(), load_avg_1min=round(load1, 2), load_avg_15min=round(load15, 2))
        return self.stamp(write_json(self.path(f"{METRICS}/{self.name}_timing.json"), values))

    def arrays(self, name: str, **arrays) -> Path:
        """Write NumPy arrays to ``data/<name>.npz`` (uncompressed, keys as given)."""
        npz = write_npz(self.path(f"data/{self._named(name)}.npz"), {k: np.asarray(v) for k, v in arrays.items()})
        return self.stamp(npz, arrays={k: list(np.shape(v)) for k, v in arrays.items()})
