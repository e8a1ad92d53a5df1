"""The lane dataset: one scenario run per ``.npz`` file, its schema, R2's tables and preprocessing.

File format ``reprolib.lane/1`` (NumPy ``.npz``, uncompressed, no pickled objects)
-------------------------------------------------------------------------------
``T`` steps of ``N`` robots, ``S`` FSM states. Row ``t`` is the state before control step ``t`` (see
:mod:`reprolib.lane.simulator`).

=================  ===========  =========  ==============================================================
key                shape        dtype      meaning
=================  ===========  =========  ==============================================================
``format``         ()           str        ``"reprolib.lane/1"``
``t``              (T,)         float64    time, s (``t[k] = t[0] + k * control_dt``)
``x``, ``y``       (T, N)       float64    position of the axle midpoint, m
``theta``          (T, N)       float64    heading, rad, CCW from +x, in ``[-pi, pi)``
``speed``          (T, N)       float64    measured speed along the heading, m/s
``state``          (T, N)       int8       FSM state code, an index into ``state_names``
``lane``           (T, N)       int8       lane whose centre is nearest (0 = outermost)
``target_lane``    (T, N)       int8       lane the FSM steers to
``state_names``    (S,)         str        names of the state codes
``control_dt``     ()           float64    s (0.032)
``seed``           ()           int64      scenario seed (-1: none)
``track``          (6,)         float64    half_length, radius, n_lanes, lane_width, cx, cy
``start_lane``     (N,)         int64      scenario start lanes
``start_s``        (N,)         float64    scenario start arc lengths, m
``lane_changes``   ()           bool       whether MOBIL was on
``param_<name>``   (N,)         float64    per-robot behaviour parameters (``home_lane``: int64), see
                                           :class:`~reprolib.lane.behaviour.BehaviourParams`
=================  ===========  =========  ==============================================================

:func:`load_run` refuses (``ValueError`` naming the file and the problem) a file that is not a readable
``.npz`` (truncated, corrupt), lacks a key, has an unknown format, or has an array of the wrong dtype or
shape, non-finite poses or out-of-range codes.
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping

import numpy as np
import pandas as pd

from reprolib.pipeline.npz import STR, check_schema, read_npz, write_npz

from .behaviour import FLOAT_FIELDS, BehaviourParams
from .track import Track, wrap_angle

FORMAT = "reprolib.lane/1"
STEP_KEYS_FLOAT = ("x", "y", "theta", "speed")
STEP_KEYS_INT = ("state", "lane", "target_lane")
PARAM_KEYS = tuple(f"param_{name}" for name in FLOAT_FIELDS) + ("param_home_lane",)
TRACK_FIELDS = ("half_length", "radius", "n_lanes", "lane_width", "cx", "cy")


def _schema(T: int, N: int, S: int) -> dict:
    """``key -> (dtype, shape)`` for a file with T steps, N robots, S states."""
    schema = {"format": (STR, ()), "t": (np.float64, (T,)), "state_names": (STR, (S,)),
              "control_dt": (np.float64, ()), "seed": (np.int64, ()), "track": (np.float64, (len(TRACK_FIELDS),)),
              "start_lane": (np.int64, (N,)), "start_s": (np.float64, (N,)), "lane_changes": (np.bool_, ())}
    schema.update({k: (np.float64, (T, N)) for k in STEP_KEYS_FLOAT})
    schema.update({k: (np.int8, (T, N)) for k in STEP_KEYS_INT})
    schema.update({k: (np.float64, (N,)) for k in PARAM_KEYS})
    schema["param_home_lane"] = (np.int64, (N,))
    return schema


def _arrays(run: Mapping, scenario) -> dict:
    arrays = {"format": np.array(FORMAT), "t": np.asarray(run["t"], dtype=np.float64),
              "state_names": np.array(list(run["state_names"]), dtype=str),
              "control_dt": np.array(float(run.get("control_dt", 0.032))),
              "seed": np.array(-1 if scenario.seed is None else scenario.seed, dtype=np.int64),
              "track": np.array([float(getattr(scenario.track, f)) for f in TRACK_FIELDS]),
              "start_lane": np.asarray(scenario.lane, dtype=np.int64),
              "start_s": np.asarray(scenario.s, dtype=np.float64),
              "lane_changes": np.array(bool(scenario.lane_changes))}
    for k in STEP_KEYS_FLOAT:
        arrays[k] = np.asarray(run[k], dtype=np.float64)
    for k in STEP_KEYS_INT:
        arrays[k] = np.asarray(run[k]).astype(np.int8)
    for name, value in scenario.params.as_arrays().items():
        arrays[f"param_{name}"] = value
    return arrays


def save_run(path: Path | str, run: Mapping, scenario) -> Path:
    """Write a :meth:`LaneSimulator.run` result and its :class:`LaneScenario` to ``path`` (atomically;
    the result is checked against the schema first, so a bad run is never written)."""
    path = Path(path)
    arrays = _arrays(run, scenario)
    _check(arrays, path)
    write_npz(path, arrays)
    return path


def _check(arrays: Mapping, path) -> None:
    def bad(problem):
        raise ValueError(f"{path}: {problem}")

    for key in ("format", "t", "x", "state_names"):
        if key not in arrays:
            bad(f"missing key {key!r}")
    if arrays["format"].shape != () or str(arrays["format"]) != FORMAT:
        bad(f"format is {arrays['format']!r}, expected {FORMAT!r}")
    if arrays["t"].ndim != 1 or arrays["x"].ndim != 2:
        bad(f"t must be 1-D and x 2-D, got shapes {arrays['t'].shape}, {arrays['x'].shape}")
    T, N, S = len(arrays["t"]), arrays["x"].shape[1], arrays["state_names"].size
    check_schema(arrays, _schema(T, N, S), f"{path} (T={T} steps, N={N} robots, S={S} states)", allow_extra=True)
    for key in ("t",) + STEP_KEYS_FLOAT + ("start_s", "track", "control_dt"):
        if not np.all(np.isfinite(arrays[key])):
            bad(f"{key} has non-finite values")
    if T > 1 and not np.all(np.diff(arrays["t"]) > 0):
        bad("t is not strictly increasing")
    st = arrays["state"]
    if st.size and (st.min() < 0 or st.max() >= S):
        bad(f"state codes must be in 0..{S - 1}, got {st.min()}..{st.max()}")
    n_lanes = arrays["track"][2]
    for key in ("lane", "target_lane", "start_lane", "param_home_lane"):
        a = arrays[key]
        if a.size and (a.min() < 0 or a.max() >= n_lanes):
            bad(f"{key} must be in 0..{int(n_lanes) - 1}, got {a.min()}..{a.max()}")


def load_run(path: Path | str) -> dict:
    """Read and check a file written by :func:`save_run`; returns ``{key: array}`` (scalars as 0-d
    arrays), with ``state_names`` as a list of str and ``path``."""
    path = Path(path)
    arrays = read_npz(path)
    _check(arrays, path)
    arrays["state_names"] = [str(s) for s in arrays["state_names"]]
    arrays["path"] = str(path)
    return arrays


def scenario_from_dataset(ds: Mapping):
    """Rebuild the :class:`~reprolib.lane.simulator.LaneScenario` a loaded file was made from."""
    from .simulator import LaneScenario

    tr = np.asarray(ds["track"], dtype=float)
    track = Track(half_length=tr[0], radius=tr[1], n_lanes=int(tr[2]), lane_width=tr[3], cx=tr[4], cy=tr[5])
    params = BehaviourParams(**{k[len("param_"):]: np.asarray(ds[k]) for k in PARAM_KEYS})
    seed = int(ds["seed"])
    return LaneScenario(track=track, lane=ds["start_lane"], s=ds["start_s"], params=params,
                        lane_changes=bool(ds["lane_changes"]), seed=None if seed < 0 else seed)


# -- R2 tables 2.1 / 2.2 ------------------------------------------------------------------------------
def _runs(ds) -> list:
    if isinstance(ds, Mapping):
        return [ds]
    runs = list(ds)
    if not runs:
        raise ValueError("no runs given")
    return runs


def _ranges(values: dict) -> pd.DataFrame:
    rows = [{"variable": k, "min": float(np.min(v)), "max": float(np.max(v)),
             "range": float(np.max(v) - np.min(v))} for k, v in values.items()]
    return pd.DataFrame(rows, columns=["variable", "min", "max", "range"])


def position_ranges(ds) -> pd.DataFrame:
    """Table 2.1: min, max and range of x, y (m) and theta (rad) over every step and robot of one run
    (a mapping with ``x, y, theta`` of shape (T, N)) or of several (a sequence of them)."""
    runs = _runs(ds)
    return _ranges({k: np.concatenate([np.ravel(r[k]) for r in runs]) for k in ("x", "y", "theta")})


def deltas(run: Mapping) -> np.ndarray:
    """Per-step changes ``(T - 1, N, 3)``: ``dx, dy`` (m) and ``dtheta`` wrapped to ``[-pi, pi)`` (rad)."""
    x, y, th = (np.asarray(run[k], dtype=float) for k in ("x", "y", "theta"))
    return np.stack([np.diff(x, axis=0), np.diff(y, axis=0), wrap_angle(np.diff(th, axis=0))], axis=-1)


def delta_ranges(ds) -> pd.DataFrame:
    """Table 2.2: min, max and range of ``delta_x, delta_y`` (m per step) and ``delta_theta`` (rad per
    step, wrapped) over one run or several (deltas are taken within each run, never across runs)."""
    d = np.concatenate([deltas(r).reshape(-1, 3) for r in _runs(ds)])
    return _ranges({"delta_x": d[:, 0], "delta_y": d[:, 1], "delta_theta": d[:, 2]})


# -- section 2.4 preprocessing ------------------------------------------------------------------------
def minmax_scale(a, lo=None, hi=None, axis=0):
    """Min-max scale ``a`` to [0, 1] along ``axis`` (per feature); ``lo``/``hi`` default to ``a``'s own
    min/max (pass the training set's to scale other data alike). Returns ``(scaled, lo, hi)``; a feature
    with ``hi == lo`` maps to 0."""
    a = np.asarray(a, dtype=float)
    lo = np.min(a, axis=axis, keepdims=True) if lo is None else np.asarray(lo, dtype=float)
    hi = np.max(a, axis=axis, keepdims=True) if hi is None else np.asarray(hi, dtype=float)
    if np.any(hi < lo):
        raise ValueError(f"hi must be >= lo, got lo={lo}, hi={hi}")
    span = np.where(hi > lo, hi - lo, 1.0)
    return (a - lo) / span, lo, hi


def minmax_unscale(scaled, lo, hi):
    """Inverse of :func:`minmax_scale` (section 2.4's post-processing back to physical units)."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    return np.asarray(scaled, dtype=float) * np.where(hi > lo, hi - lo, 1.0) + lo


def downsample_majority(labels, seed) -> np.ndarray:
    """Indices of a class-balanced subset of ``labels`` (1-D): every class is cut to the size of the
    smallest one by drawing without replacement (``np.random.default_rng(seed)``); the smallest class is
    kept whole. Returned sorted, so the subset keeps the original order."""
    labels = np.asarray(labels)
    if labels.ndim != 1:
        raise ValueError(f"labels must be 1-D, got shape {labels.shape}")
    if labels.size == 0:
        return np.zeros(0, dtype=np.int64)
    rng = np.random.default_rng(seed)
    classes, inverse, counts = np.unique(labels, return_inverse=True, return_counts=True)
    m = counts.min()
    keep = [rng.choice(np.flatnonzero(inverse == c), size=m, replace=False) if counts[c] > m
            else np.flatnonzero(inverse == c) for c in range(len(classes))]
    return np.sort(np.concatenate(keep)).astype(np.int64)


def split_by_scenario(scenarios: Iterable, fractions=(0.7, 0.15, 0.15), seed=0) -> dict:
    """Split scenario ids (whole runs, so no neighbouring time steps leak across sets) into
    ``{"train", "val", "test"}`` lists by ``fractions`` (shuffled with ``seed``). Each set with a
    positive fraction gets at least one scenario when there are enough; the ids keep their given order
    within each set."""
    ids = list(scenarios)
    if len(set(ids)) != len(ids):
        raise ValueError(f"scenario ids must be unique, got {ids}")
    f = np.asarray(fractions, dtype=float)
    if f.shape != (3,) or np.any(f < 0) or not f.sum() > 0:
        raise ValueError(f"fractions must be 3 non-negative numbers with a positive sum, got {fractions}")
    f = f / f.sum()
    n = len(ids)
    counts = np.floor(f * n).astype(int)
    for k in np.argsort(-(f * n - counts), kind="stable")[: n - counts.sum()]:
        counts[k] += 1
    for k in range(3):                          # give each wanted set one scenario if possible
        if f[k] > 0 and counts[k] == 0:
            donor = int(np.argmax(counts))
            if counts[donor] > 1:
                counts[donor] -= 1
                counts[k] += 1
    order = np.random.default_rng(seed).permutation(n)
    bounds = np.cumsum(counts)
    parts = np.split(order, bounds[:-1])
    return {name: [ids[i] for i in sorted(part)] for name, part in zip(("train", "val", "test"), parts)}
