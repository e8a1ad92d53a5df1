"""Trajectory datasets of report R1 (section 5.2.1): pairs of policy parameters and the trajectory they drive.

A dataset is a dict (one ``.npz`` file on disk) with, for ``n`` trajectories of ``T`` steps:

- ``theta (n, P)`` float64: the policy parameters -- the flat NN vector (layout of
  :mod:`reprolib.policies.nn`, P = 31/61/121/181) or the LQR gain row ``K`` (P = 4, ``u = -K s``);
- ``initial_states (n, 4)``, ``states (n, T + 1, 4)`` (s_0..s_T), ``actions (n, T)`` (forces, N),
  all float64; ``cost (n,)`` float64: eq. 17 summed over the T steps with the failure penalty of
  :func:`reprolib.policies.cmaes.trajectory_cost` (``"lqr_cost"``), comparable across policies;
- metadata ``policy`` ("nn", "nn_anchor" -- the anchor code's NN class, :data:`~reprolib.policies.nn.CARTPOLE_NN_CLASSES` -- or "lqr"), ``depth`` (NN depth, -1 for LQR) and ``seed`` (the dataset seed).

Each NN trajectory comes from its own CMA-ES run (:func:`reprolib.policies.cmaes.search_policies`)
with its own seed and initial state; each LQR trajectory from its own perturbed gain
(:func:`reprolib.policies.lqr.sample_lqr_gains`) and initial state. Run k's seed is
``SeedSequence(seed).spawn(n)[k].generate_state(1)[0]``, so the dataset depends only on ``seed``
(and the settings), never on ``n_workers``, the executor backend or scheduling: runs are grouped in
fixed chunks of ``chunk_size`` (stepped in lockstep, one batched rollout per generation) that are
tasks of :func:`reprolib.pipeline.executor.run_tasks` (:func:`run_chunks`).

Resumability: with ``cache_dir``, :func:`generate_nn_dataset` saves each completed chunk there
(atomically, by the worker that computed it) and reuses it on the next call. A chunk file is named
after a hash of everything that determines it (depth, its run seeds, horizon, cartpole parameters,
CMA-ES settings, the source of the modules that compute it, pycma's and NumPy's versions), and a
reused chunk holds the very arrays a fresh search returns, so a resumed dataset is byte-identical
to an uninterrupted one. Removing the cache once the dataset is saved is the caller's job.
"""
from __future__ import annotations

import hashlib
import importlib.metadata
import json
import sys
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from ..envs.cartpole import CartPoleParams, failed, linearize, rollout, sample_initial_states
from ..pipeline.executor import run_tasks
from ..pipeline.npz import check_schema, read_npz, write_npz
from .cmaes import S0_SCALE, search_policies, trajectory_cost
from .lqr import lqr_gain, sample_lqr_gains
from .nn import CARTPOLE_NN_CLASSES, DEPTHS, cartpole_policy, n_params

POLICIES = ("nn", "nn_anchor", "lqr")
ABOUT = ("rest", "origin")
ARRAY_KEYS = ("theta", "initial_states", "states", "actions", "cost")
META_KEYS = ("policy", "depth", "seed")
DEFAULT_CHUNK = 25


def run_seeds(seed: int, n: int) -> list[int]:
    """Per-run integer seeds: ``SeedSequence(seed).spawn(n)[k].generate_state(1)[0]``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0 or n < 0:
        raise ValueError(f"seed must be an int >= 0 and n >= 0, got seed={seed!r}, n={n}")
    return [int(child.generate_state(1)[0]) for child in np.random.SeedSequence(int(seed)).spawn(n)]


CHUNK_KEYS = ("theta", "initial_states", "states", "actions")
# modules whose code decides a chunk's content: an edit between an interrupted run and its rerun
# must not reuse chunks computed by the old code
_CHUNK_CODE = ("reprolib.envs.cartpole", "reprolib.policies.cmaes", "reprolib.policies.nn", __name__)


def _nn_chunk(depth: int, seeds: list[int], horizon: int, params: CartPoleParams, cmaes_kwargs: dict,
              cache_file: Path | None = None):
    """Search the policies of one chunk, then roll each found policy out from its start (one batch);
    with ``cache_file``, save the chunk there as soon as it is done."""
    results = search_policies(depth, seeds, horizon=horizon, params=params, **cmaes_kwargs)
    theta = np.stack([r.theta for r in results])
    s0 = np.stack([r.s0 for r in results])
    with np.errstate(over="ignore", invalid="ignore"):
        states, actions = rollout(s0, cartpole_policy(theta, depth, cmaes_kwargs.get("policy", "nn")), horizon, params)
    if cache_file is not None:
        write_npz(cache_file, dict(zip(CHUNK_KEYS, (theta, s0, states, actions))))
    return theta, s0, states, actions


def chunk_file(cache_dir: Path | str, seed: int, k: int, chunk_args: tuple) -> Path:
    """Cache file of chunk ``k`` of the dataset with seed ``seed``: ``chunk_args`` (the arguments of
    :func:`_nn_chunk`), the code and the library versions hashed into its name (module docstring)."""
    key = hashlib.sha256(json.dumps(chunk_args, sort_keys=True, default=repr).encode())
    for module in _CHUNK_CODE:
        key.update(Path(sys.modules[module].__file__).read_bytes())
    key.update(f"cma {importlib.metadata.version('cma')} numpy {np.__version__}".encode())
    return Path(cache_dir) / f"seed{seed}_chunk{k:04d}_{key.hexdigest()[:16]}.npz"


def _read_chunk(path: Path) -> tuple:
    chunk = read_npz(path)
    return tuple(chunk[k] for k in CHUNK_KEYS)


def run_chunks(fn, chunks, n_workers: int, desc: str, progress: bool):
    """``[fn(*args) for args in chunks]`` with a tqdm bar. ``n_workers`` 1 (or a single chunk): in this
    process, in order, an exception propagating as raised. Otherwise each chunk is one task of
    :func:`reprolib.pipeline.executor.run_tasks` on the backend of ``$REPROLIB_EXECUTOR`` (one CPU each;
    the pool is the executor's, so ``n_workers`` > 1 only allows parallelism); a failing chunk raises
    :class:`~reprolib.pipeline.executor.TaskError` once the others have run (and saved their chunk files)."""
    if isinstance(n_workers, bool) or not isinstance(n_workers, (int, np.integer)) or n_workers < 1:
        raise ValueError(f"n_workers must be an int >= 1, got {n_workers!r}")
    if n_workers == 1 or len(chunks) <= 1:
        out = [None] * len(chunks)
        with tqdm(total=sum(len(args[1]) for args in chunks), desc=desc, disable=not progress) as bar:
            for i, args in enumerate(chunks):
                out[i] = fn(*args)
                bar.update(len(args[1]))
        return out
    return run_tasks(_call_chunk, [(fn, args) for args in chunks], cpus_per_task=1, desc=f"{desc} (chunks)",
                     progress=progress)


def _call_chunk(spec: tuple):
    """One executor task of :func:`run_chunks`: ``fn(*args)`` (top level, so workers can import it)."""
    fn, args = spec
    return fn(*args)


def generate_nn_dataset(depth: int, n: int, seed: int, n_workers: int = 2, horizon: int = 250,
                        params: CartPoleParams = CartPoleParams(), chunk_size: int = DEFAULT_CHUNK,
                        progress: bool = True, cache_dir: Path | str | None = None, **cmaes_kwargs) -> dict:
    """``n`` trajectories of depth-``depth`` NN policies, each from its own CMA-ES run (module docstring).

    ``cmaes_kwargs`` go to :func:`~reprolib.policies.cmaes.search_policies` (objective, popsize,
    max_iter, sigma0, s0_scale, cma_options); ``horizon`` is both the search and the stored horizon.
    ``cache_dir``: where completed chunks are saved and reused from (resumability, module docstring).
    """
    if depth not in DEPTHS:
        raise ValueError(f"unknown depth {depth!r}; allowed: {', '.join(map(str, DEPTHS))}")
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    for key in ("seeds", "s0s", "horizon", "params"):
        if key in cmaes_kwargs:
            raise ValueError(f"{key!r} is set by generate_nn_dataset, not through cmaes_kwargs")
    seeds = run_seeds(seed, n)
    chunks = [(depth, seeds[i:i + chunk_size], horizon, params, cmaes_kwargs) for i in range(0, n, chunk_size)]
    files = [None if cache_dir is None else chunk_file(cache_dir, seed, k, args) for k, args in enumerate(chunks)]
    parts = [None if f is None or not f.exists() else _read_chunk(f) for f in files]
    todo = [k for k, part in enumerate(parts) if part is None]
    done = run_chunks(_nn_chunk, [chunks[k] + (files[k],) for k in todo], n_workers, f"CMA-ES depth {depth}", progress)
    for k, part in zip(todo, done):
        parts[k] = part
    P = n_params(depth)
    if not parts:
        theta, s0 = np.empty((0, P)), np.empty((0, 4))
        states, actions = np.empty((0, horizon + 1, 4)), np.empty((0, horizon))
    else:
        theta, s0, states, actions = (np.concatenate(a) for a in zip(*parts))
    return _dataset(theta, s0, states, actions, cmaes_kwargs.get("policy", "nn"), depth, seed)


def generate_lqr_dataset(n: int, seed: int, horizon: int = 250, params: CartPoleParams = CartPoleParams(),
                         low: float = 0.5, high: float = 1.5, s0_scale: float = S0_SCALE) -> dict:
    """``n`` trajectories of perturbed LQR policies ``u = -K_k s`` (one batched rollout).

    Run k draws, from ``default_rng(run_seeds(seed, n)[k])``, its initial state (components
    ~ U(-s0_scale, s0_scale)) and then its gain ``K * U(low, high)`` element-wise.
    """
    K = lqr_gain(*linearize(params))
    s0, gains = np.empty((n, 4)), np.empty((n, K.shape[1]))
    for k, run_seed in enumerate(run_seeds(seed, n)):
        rng = np.random.default_rng(run_seed)
        s0[k] = sample_initial_states(rng, 1, s0_scale)[0]
        gains[k] = sample_lqr_gains(K, 1, rng, low, high)[0, 0]
    with np.errstate(over="ignore", invalid="ignore"):
        states, actions = rollout(s0, dataset_policy({"policy": "lqr", "theta": gains, "depth": -1}), horizon, params)
    return _dataset(gains, s0, states, actions, "lqr", -1, seed)


def _dataset(theta, s0, states, actions, policy: str, depth: int, seed: int) -> dict:
    cost = trajectory_cost(states, actions, "lqr_cost") if len(theta) else np.empty(0)
    ds = {"theta": theta, "initial_states": s0, "states": states, "actions": actions, "cost": cost,
          "policy": policy, "depth": int(depth), "seed": int(seed)}
    validate_dataset(ds)
    return ds


def dataset_policy(ds: dict):
    """The population policy ``states (n, 4) -> forces (n,)`` of a dataset (row k: policy k)."""
    theta = np.asarray(ds["theta"], dtype=float)
    if ds["policy"] in CARTPOLE_NN_CLASSES:
        return cartpole_policy(theta, int(ds["depth"]), ds["policy"])
    if ds["policy"] == "lqr":
        return lambda s: -np.einsum("ni,ni->n", s, theta)
    raise ValueError(f"unknown policy {ds['policy']!r}; allowed: {', '.join(POLICIES)}")


# ----------------------------------------------------------------------------------------- stability

def is_asymptotically_stable(states, tol: float = 0.5, about: str = "rest", window: float = 0.1) -> np.ndarray:
    """Whether each trajectory ``states (..., T+1, 4)`` converges (boolean ``(...)``).

    Criterion: every state finite and none :func:`failed`, and over the last ``window`` fraction of
    the states (at least 2) the norm of the deviation ``d_t`` never exceeds ``tol`` times its peak
    over the whole trajectory. ``about="rest"``: ``d_t = (x_dot, theta, theta_dot)`` -- the cart
    comes to rest with the pole upright at SOME position (every such state is an equilibrium, and
    NN policies with biases often settle a few cm off centre; a rolling cart keeps ``x_dot``);
    ``about="origin"``: ``d_t = s_t``, the state goes to 0.

    Over R1's 250 steps (5 s) this is only an indication: even optimal LQR's slow closed-loop mode
    (-0.58 +- 0.55j rad/s) decays only to ~20-27 % of the peak, and slowly diverging policies can
    still look settled; :func:`long_run_stable` (100 s, tol 0.05) is the test of asymptotic
    stability (it agrees with the eigenvalues of the linearised LQR closed loops).
    """
    if about not in ABOUT:
        raise ValueError(f"unknown about {about!r}; allowed: {', '.join(ABOUT)}")
    if not 0 < window <= 1 or not tol > 0:
        raise ValueError(f"need 0 < window <= 1 and tol > 0, got window={window}, tol={tol}")
    states = np.asarray(states, dtype=float)
    if states.ndim < 2 or states.shape[-1] != 4 or states.shape[-2] < 2:
        raise ValueError(f"states must have shape (..., T+1, 4) with T >= 1, got {states.shape}")
    ok = np.isfinite(states).all(axis=(-2, -1))
    safe = np.where(np.isfinite(states), states, 0.0)
    ok &= ~failed(safe).any(axis=-1)
    dev = safe[..., 1:] if about == "rest" else safe
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.linalg.norm(dev, axis=-1)
    return ok & settles(norm, window, tol)


def settles(norm, window: float, tol: float) -> np.ndarray:
    """The relative settling rule shared by the R1 datasets: over the last ``window`` fraction of the
    steps (at least 2) the deviation norm ``norm (..., T+1)`` never exceeds ``tol`` times its peak."""
    w = max(2, int(round(window * norm.shape[-1])))
    peak = norm.max(axis=-1)
    return norm[..., -w:].max(axis=-1) <= tol * np.where(peak > 0, peak, np.inf)


def long_run_stable(ds: dict, horizon: int = 5000, tol: float = 0.05, about: str = "rest",
                    params: CartPoleParams = CartPoleParams()) -> np.ndarray:
    """Asymptotic-stability check beyond the stored horizon: re-roll every policy of ``ds`` from its
    initial state for ``horizon`` steps (default 100 s) and apply :func:`is_asymptotically_stable`."""
    with np.errstate(over="ignore", invalid="ignore"):
        states, _ = rollout(ds["initial_states"], dataset_policy(ds), horizon, params)
    return is_asymptotically_stable(states, tol, about)


# -------------------------------------------------------------------------------------- save / load

def _expected_shapes(ds: dict) -> dict:
    n = ds["theta"].shape[0] if np.ndim(ds["theta"]) == 2 else None
    T = ds["actions"].shape[1] if np.ndim(ds["actions"]) == 2 else None
    P = 4 if ds["policy"] == "lqr" else n_params(int(ds["depth"]))
    return {"theta": (n, P), "initial_states": (n, 4), "states": (n, None if T is None else T + 1, 4),
            "actions": (n, T), "cost": (n,)}


def check_dataset_keys(ds: dict, keys: tuple, policies: tuple, source: str) -> None:
    """The schema checks every R1 dataset shares: exactly ``keys``, ``policy`` one of ``policies``,
    integer ``depth`` and ``seed`` (ValueError naming ``source``)."""
    missing = [k for k in keys if k not in ds]
    if missing:
        raise ValueError(f"{source}: missing key(s) {', '.join(missing)}; required: {', '.join(keys)}")
    extra = sorted(set(ds) - set(keys))
    if extra:
        raise ValueError(f"{source}: unexpected key(s) {', '.join(extra)}; allowed: {', '.join(keys)}")
    policy = ds["policy"]
    if not isinstance(policy, str) or policy not in policies:
        raise ValueError(f"{source}: policy {policy!r} not one of {', '.join(policies)}")
    for key in ("depth", "seed"):
        if isinstance(ds[key], bool) or not isinstance(ds[key], (int, np.integer)):
            raise ValueError(f"{source}: {key} must be an int, got {ds[key]!r}")


def validate_dataset(ds: dict, source: str = "dataset") -> None:
    """Raise ValueError naming ``source`` and the problem if ``ds`` breaks the schema (module docstring)."""
    check_dataset_keys(ds, ARRAY_KEYS + META_KEYS, POLICIES, source)
    policy = ds["policy"]
    allowed_depths = (-1,) if policy == "lqr" else DEPTHS
    if ds["depth"] not in allowed_depths:
        raise ValueError(f"{source}: depth {ds['depth']} not allowed for policy {policy!r}; "
                         f"allowed: {', '.join(map(str, allowed_depths))}")
    check_schema({k: ds[k] for k in ARRAY_KEYS}, {k: (np.float64, shape) for k, shape in _expected_shapes(ds).items()},
                 source)
    if not np.array_equal(ds["states"][:, 0], ds["initial_states"]):
        raise ValueError(f"{source}: states[:, 0] differs from initial_states")


def save_dataset(path: Path | str, ds: dict) -> Path:
    """Write ``ds`` (validated first) to one ``.npz`` file, atomically (temporary file, then rename)."""
    path = Path(path)
    if path.suffix != ".npz":
        raise ValueError(f"{path}: dataset files must end in .npz")
    validate_dataset(ds, str(path))
    write_npz(path, {k: np.asarray(ds[k]) for k in ARRAY_KEYS + META_KEYS})
    return path


def load_dataset(path: Path | str) -> dict:
    """Read a dataset written by :func:`save_dataset`; ValueError naming the file if unreadable or off-schema."""
    path = Path(path)
    ds = read_with_scalars(path, META_KEYS)
    validate_dataset(ds, str(path))
    return ds


def read_with_scalars(path: Path | str, meta_keys) -> dict:
    """An ``.npz`` dataset as a dict, its ``meta_keys`` (0-d arrays) turned into str / int scalars."""
    ds = dict(read_npz(path))
    for key in meta_keys:
        if key in ds:
            value = ds[key]
            if value.ndim != 0:
                raise ValueError(f"{path}: {key} must be a scalar, got shape {value.shape}")
            ds[key] = str(value) if value.dtype.kind == "U" else value.item() if value.dtype.kind in "iu" else value
    return ds
