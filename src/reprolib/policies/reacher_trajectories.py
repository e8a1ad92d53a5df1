"""Policies and trajectory datasets of the R1 reacher (sections 5.1.2, 5.2; :mod:`reprolib.envs.reacher`).

Policy classes (``POLICIES``), all acting on the normalised torque ``a`` (torque = 20 N m x clip(a, -1, 1)):

- ``"pid"``: the lineage's joint-space PD (:mod:`reprolib.policies.pid`), 15 parameters, reading ``q``;
  ``"pid_cos_q"``: the same fed ``cos q`` (the lineage's quirk, a declared variant).
- ``"nn"``: the R1-faithful NN, 21 inputs, width 5, ``depth`` extra hidden layers, ReLU (the protocol
  settled in ``data/r1_protocol.csv``: R1's sizes, the anchor code's activation), ONE output broadcast
  to all five torques: 116 / 146 / 206 / 266 parameters for depth 0 / 1 / 3 / 5, R1's Table 5 counts.
  The anchor clips the network's output to [-1, 1]; here the rollout clips every action, the same
  thing. ``"nn5"``: five outputs, one per torque (140 / 170 / 230 / 290 parameters), an extra row.

Search (NN classes; :func:`search_nn_policies`): one CMA-ES run per trajectory, from the zero vector
with ``sigma0 = 1`` and the FULL covariance (pycma defaults: the protocol's anchor choice), with the
cartpole stage's budget (population 32, at most 100 generations = 3 200 rollouts; a cap, pycma may
stop earlier). Objective: the reacher cost over the horizon, ``-sum_t r_t`` with ``r_t = -||tip -
goal|| - 0.01 ||a_t||^2`` (the env's reward), evaluated by the batched arm
(:func:`reprolib.envs.arm_dynamics.rollout`, one rollout per generation for all runs in lockstep; runs in
equal chunks over the workers, :func:`balanced_chunks`, each search on one BLAS thread).
A rollout cannot fail on this arm (torques are clipped, the joints damped), so the cartpole's
lost-step penalty has nothing to act on; a non-finite cost (none observed) would be replaced by
``UNSTABLE_COST``.

Start (``start = [q0 (5), q_dot0 (5), goal (3)]``): the env's reset, ``q, q_dot ~ U(-0.01, 0.01)^5``,
``goal ~ U(-0.5, 0.5)^3`` m, drawn from the run's seed (then pycma's seed). PID trajectories draw their
start and then their 15 parameters from their own seed.

Ground truth and stability (:func:`generate_dataset`): trajectories are drawn in rounds; each draw is
re-rolled for ``STABILITY_STEPS`` control steps (50 s) in the batched model, and the ones stable there
are re-simulated in PyBullet (:class:`~reprolib.envs.reacher.ReacherSim`, the ground truth; spread over the
workers, :func:`pybullet_rollouts`) for the same 50 s; a trajectory is kept if it is stable in PyBullet. Rule (:func:`is_settled`): every state finite
and, over the last 10 % of the re-roll, the speed ``||q_dot||`` of the four joints that move the
fingertip (``SETTLE_JOINTS``: shoulder pan and lift, upper-arm roll, elbow) never exceeds 5 % of its
peak -- the cartpole's relative rule applied to ``q_dot`` (the arm has no gravity: every ``q`` with
``q_dot = 0`` and zero net torque is a rest state). The forearm roll is left out because its axis
runs through the fingertip, so its angle never moves the tip, and because the R1-faithful NN's single
output drives it with the same torque as the other joints: in a first measurement (32 depth-1
searches, 50 s re-roll) the forearm roll of every found policy kept spinning (median 50 rad/s) while
the rest of the arm settled, so the rule over all five joints kept 0 of 32 and the four-joint rule 17.
The record reports both counts (``n_stable`` and ``n_stable_all_joints``), and a spinning forearm roll
stays in the data (its cos / sin are part of R1's state).
The dataset stores the first ``T = 250`` steps of the PyBullet
re-simulation. The batched pre-filter only saves PyBullet time: a draw it rejects would not be kept,
but the two can disagree where the closed loop is chaotic, and PyBullet decides.

Dataset schema (dict; ``save_dataset`` / ``load_dataset``, one ``.npz``): ``theta (n, P)``, ``starts (n,
13)``, ``initial_states (n, 21)`` = ``states[:, 0]``, ``states (n, T+1, 21)`` (R1's observation),
``q (n, T+1, 5)`` (rad), ``actions (n, T, 5)`` (normalised, clipped), ``cost (n,)`` (``-sum r``), and
``policy`` (str), ``depth`` (int, -1 for PID), ``seed`` (int).
"""
from __future__ import annotations

import time

import numpy as np
from threadpoolctl import threadpool_limits
from tqdm.auto import tqdm

from ..envs import arm_dynamics
from ..envs.reacher import (CTRL_COST_WEIGHT, GOAL_RANGE, HORIZON, N_JOINTS, OBS_DIM, RESET_NOISE, ReacherParams,
                            ReacherSim, fingertip_position, observation, reward)
from ..pipeline.npz import check_schema, write_npz
from .cmaes import QUIET, LockstepRun, check_seeds, run_lockstep
from .nn import DEPTHS, make_policy, n_params
from .pid import N_PARAMS as PID_PARAMS, PDPolicy, sample_pid_params
from .trajectories import check_dataset_keys, read_with_scalars, run_chunks, run_seeds, settles

POLICIES = ("pid", "pid_cos_q", "nn", "nn5")
NN_ARCH = {"nn": dict(n_inputs=OBS_DIM, width=5, n_outputs=1, activation="relu"),
           "nn5": dict(n_inputs=OBS_DIM, width=5, n_outputs=N_JOINTS, activation="relu")}
START_DIM = 2 * N_JOINTS + 3
ARRAY_KEYS = ("theta", "starts", "initial_states", "states", "q", "actions", "cost")
META_KEYS = ("policy", "depth", "seed")
DEFAULT_POPSIZE = 32
DEFAULT_MAX_ITER = 100
DEFAULT_SIGMA0 = 1.0
UNSTABLE_COST = 1e6
STABILITY_STEPS = 1250          # 50 s re-roll for the stability rule
SETTLE_WINDOW, SETTLE_TOL = 0.1, 0.05
SETTLE_JOINTS = (0, 1, 2, 3)   # the joints that move the fingertip (module docstring)


def _check_policy(policy: str, depth: int) -> None:
    if policy not in POLICIES:
        raise ValueError(f"unknown policy class {policy!r}; allowed: {', '.join(POLICIES)}")
    allowed = (-1,) if policy.startswith("pid") else DEPTHS
    if depth not in allowed:
        raise ValueError(f"depth {depth!r} not allowed for policy {policy!r}; allowed: {', '.join(map(str, allowed))}")


def policy_n_params(policy: str, depth: int = -1) -> int:
    """Parameters of one policy: 15 (PID), 116/146/206/266 (``nn``), 140/170/230/290 (``nn5``)."""
    _check_policy(policy, depth)
    return PID_PARAMS if policy.startswith("pid") else n_params(depth, **{k: v for k, v in NN_ARCH[policy].items()
                                                                          if k != "activation"})


def sample_starts(rng: np.random.Generator, n: int) -> np.ndarray:
    """``(n, 13)`` starts ``[q0, q_dot0, goal]`` from the env's reset distribution (module docstring)."""
    q = rng.uniform(-RESET_NOISE, RESET_NOISE, (n, N_JOINTS))
    qd = rng.uniform(-RESET_NOISE, RESET_NOISE, (n, N_JOINTS))
    goal = rng.uniform(-GOAL_RANGE, GOAL_RANGE, (n, 3))
    return np.concatenate([q, qd, goal], axis=1)


def split_starts(starts):
    """``q0 (n, 5), q_dot0 (n, 5), goal (n, 3)`` of starts ``(n, 13)``."""
    starts = np.asarray(starts, dtype=float)
    if starts.ndim != 2 or starts.shape[1] != START_DIM or not np.all(np.isfinite(starts)):
        raise ValueError(f"starts must be finite with shape (n, {START_DIM}) = [q0, q_dot0, goal], got {starts.shape}")
    return starts[:, :N_JOINTS], starts[:, N_JOINTS:2 * N_JOINTS], starts[:, 2 * N_JOINTS:]


def batch_policy(policy: str, depth: int, theta):
    """A fresh batched policy ``(observations (n, 21), q (n, 5)) -> actions`` (row k: ``theta[k]``).

    PD policies carry their previous error, so build a new one per rollout.
    """
    _check_policy(policy, depth)
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    if theta.shape[1] != policy_n_params(policy, depth):
        raise ValueError(f"{policy} depth {depth}: theta must have {policy_n_params(policy, depth)} columns, "
                         f"got shape {theta.shape}")
    if policy.startswith("pid"):
        pd_policy = PDPolicy(theta, "cos_q" if policy == "pid_cos_q" else "q")
        return lambda obs, q: pd_policy(q)
    net = make_policy(theta, depth, **NN_ARCH[policy])
    return lambda obs, q: net(obs)


def batched_rollout(policy: str, depth: int, theta, starts, steps: int, params: ReacherParams = ReacherParams(),
                    trajectories: bool = True) -> arm_dynamics.Rollout:
    """Roll policies ``theta (n, P)`` from ``starts (n, 13)`` in the batched arm model."""
    q0, qd0, goal = split_starts(starts)
    return arm_dynamics.rollout(batch_policy(policy, depth, theta), q0, qd0, goal, steps, params,
                                trajectories=trajectories, policy_reads_q=True)


def pybullet_rollout(policy: str, depth: int, theta, starts, steps: int, params: ReacherParams = ReacherParams(),
                     progress: bool = False):
    """Ground truth: each policy rolled in PyBullet, one trajectory at a time, as ``Reacher3dEnv`` steps.

    Returns ``q, q_dot (n, steps+1, 5)``, ``observations (n, steps+1, 21)``, ``actions (n, steps, 5)``
    (normalised, clipped) and ``rewards (n, steps)``.
    """
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    q0, qd0, goal = split_starts(starts)
    n = len(q0)
    q, qd = np.empty((n, steps + 1, N_JOINTS)), np.empty((n, steps + 1, N_JOINTS))
    obs = np.empty((n, steps + 1, OBS_DIM))
    actions, rewards = np.empty((n, steps, N_JOINTS)), np.empty((n, steps))
    with ReacherSim(params) as sim:
        for k in tqdm(range(n), desc=f"PyBullet {policy}", disable=not progress):
            act = batch_policy(policy, depth, theta[k:k + 1])
            sim.set_state(q0[k], qd0[k])
            q[k, 0], qd[k, 0] = q0[k], qd0[k]
            obs[k, 0] = observation(q0[k], qd0[k], goal[k])
            for t in range(steps):
                a = np.broadcast_to(np.asarray(act(obs[k, t][None], q[k, t][None]), dtype=float).reshape(1, -1),
                                    (1, N_JOINTS))[0]
                actions[k, t] = np.clip(a, -1.0, 1.0)
                q[k, t + 1], qd[k, t + 1] = sim.step(actions[k, t] * params.torque_limit)
                obs[k, t + 1] = observation(q[k, t + 1], qd[k, t + 1], goal[k])
            rewards[k] = reward(fingertip_position(q[k, 1:]), goal[k], actions[k], CTRL_COST_WEIGHT)
    return q, qd, obs, actions, rewards


def is_settled(q_dot, joints=SETTLE_JOINTS, window: float = SETTLE_WINDOW, tol: float = SETTLE_TOL) -> np.ndarray:
    """Stability rule (module docstring) on joint velocities ``q_dot (n, T+1, 5)`` -> ``(n,)`` bools;
    ``joints``: the joints whose speed must settle (all five: ``range(5)``)."""
    q_dot = np.asarray(q_dot, dtype=float)
    if q_dot.ndim != 3 or q_dot.shape[-1] != N_JOINTS or q_dot.shape[1] < 2:
        raise ValueError(f"q_dot must have shape (n, T+1 >= 2, 5), got {q_dot.shape}")
    joints = list(joints)
    if not joints or any(j not in range(N_JOINTS) for j in joints):
        raise ValueError(f"joints must be a non-empty subset of 0..4, got {joints}")
    ok = np.isfinite(q_dot).all(axis=(1, 2))
    speed = np.linalg.norm(np.where(np.isfinite(q_dot), q_dot, 0.0)[..., joints], axis=-1)
    return ok & settles(speed, window, tol)


# ------------------------------------------------------------------------------------------------- search

def search_nn_policies(policy: str, depth: int, seeds, popsize: int = DEFAULT_POPSIZE,
                       max_iter: int = DEFAULT_MAX_ITER, sigma0: float = DEFAULT_SIGMA0, horizon: int = HORIZON,
                       params: ReacherParams = ReacherParams()) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One CMA-ES run per seed (module docstring), in lockstep: ``theta (n, P)``, ``starts (n, 13)``,
    ``cost (n,)`` of the best evaluated policy of each run."""
    if policy not in NN_ARCH:
        raise ValueError(f"search_nn_policies needs an NN class, one of {', '.join(NN_ARCH)}; got {policy!r}")
    _check_policy(policy, depth)
    if popsize < 2 or max_iter < 1 or not sigma0 > 0 or horizon < 1:
        raise ValueError(f"need popsize >= 2, max_iter >= 1, sigma0 > 0, horizon >= 1; got popsize={popsize}, "
                         f"max_iter={max_iter}, sigma0={sigma0}, horizon={horizon}")
    P = policy_n_params(policy, depth)
    options = {"popsize": popsize, "maxiter": max_iter, **QUIET}
    runs = []
    for seed in check_seeds(seeds):
        rng = np.random.default_rng(seed)
        start = sample_starts(rng, 1)[0]
        runs.append(LockstepRun.start_from_zero(P, sigma0, options, rng, start))
    arm = arm_dynamics.ArmBatch(params)

    def cost(population, starts):
        q0, qd0, goal = split_starts(starts)
        net = make_policy(population, depth, **NN_ARCH[policy])
        out = arm_dynamics.rollout(net, q0, qd0, goal, horizon, arm=arm, trajectories=False)
        c = -out.returns
        return np.where(np.isfinite(c), c, UNSTABLE_COST)

    # pycma's eigendecomposition of the 116-290-dimensional covariance runs on OpenBLAS's threads by default;
    # with one search per core (the stage's two workers) those threads oversubscribe the CPUs: on the 2 cores,
    # beside another two-process job, a 146-dim eigh took 280 ms instead of 2 ms on one thread, and 4 generations
    # of 50 depth-1 searches 61 s instead of 15 s (measured). One BLAS thread per search.
    with threadpool_limits(limits=1, user_api="blas"):
        run_lockstep(runs, cost)
    if not runs:
        return np.empty((0, P)), np.empty((0, START_DIM)), np.empty(0)
    return np.stack([r.theta for r in runs]), np.stack([r.start for r in runs]), np.array([r.cost for r in runs])


def balanced_chunks(n: int, chunk_size: int, n_workers: int) -> list[slice]:
    """Slices splitting ``n`` draws into equal chunks of at most ``chunk_size``, their number a multiple of
    ``n_workers`` (so that no worker idles through a last, lone chunk: 151 draws, 50, 2 workers -> 4 x 38)."""
    for name, v in (("chunk_size", chunk_size), ("n_workers", n_workers)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"{name} must be an int >= 1, got {v!r}")
    if n <= 0:
        return []
    n_chunks = n_workers * -(-n // (n_workers * chunk_size))
    size = -(-n // n_chunks)
    return [slice(i, min(i + size, n)) for i in range(0, n, size)]


def _pybullet_chunk(policy_depth: tuple, theta, starts, steps: int, params: ReacherParams):
    return pybullet_rollout(*policy_depth, theta, starts, steps, params)


def pybullet_rollouts(policy: str, depth: int, theta, starts, steps: int, params: ReacherParams = ReacherParams(),
                      n_workers: int = 1, progress: bool = False):
    """:func:`pybullet_rollout` spread over ``n_workers`` processes, the same arrays: a trajectory does not
    depend on the ones simulated before it in the same PyBullet client (tested)."""
    theta, starts = np.atleast_2d(np.asarray(theta, dtype=float)), np.asarray(starts, dtype=float)
    if n_workers == 1 or len(theta) < 2:
        return pybullet_rollout(policy, depth, theta, starts, steps, params, progress)
    chunks = [((policy, depth), theta[sl], starts[sl], steps, params)
              for sl in balanced_chunks(len(theta), len(theta), n_workers)]
    parts = run_chunks(_pybullet_chunk, chunks, n_workers, f"PyBullet {policy}", progress)
    return tuple(np.concatenate(arrays) for arrays in zip(*parts))


def _search_chunk(policy_depth: tuple, seeds: list, search: dict):
    theta, starts, _ = search_nn_policies(*policy_depth, seeds, **search)
    return theta, starts


def draw_policies(policy: str, depth: int, n: int, seed: int, chunk_size: int = 50, n_workers: int = 1,
                  progress: bool = True, **search) -> tuple[np.ndarray, np.ndarray]:
    """``theta (n, P)`` and ``starts (n, 13)`` of ``n`` draws; draw k uses ``run_seeds(seed, n)[k]``.

    PID: the start, then the 15 parameters, from the draw's seed. NN: one CMA-ES run per draw
    (:func:`search_nn_policies`, ``search`` its settings), at most ``chunk_size`` runs in lockstep per
    chunk (:func:`balanced_chunks`), chunks spread over ``n_workers`` processes (the result does not depend
    on either).
    """
    _check_policy(policy, depth)
    seeds = run_seeds(seed, n)
    if policy.startswith("pid"):
        if search:
            raise ValueError(f"PID draws take no search settings, got {sorted(search)}")
        rngs = [np.random.default_rng(s) for s in seeds]
        starts = np.array([sample_starts(r, 1)[0] for r in rngs]).reshape(n, START_DIM)
        theta = np.array([sample_pid_params(r, 1)[0] for r in rngs]).reshape(n, PID_PARAMS)
        return theta, starts
    chunks = [((policy, depth), seeds[sl], search) for sl in balanced_chunks(n, chunk_size, n_workers)]
    parts = run_chunks(_search_chunk, chunks, n_workers, f"CMA-ES {policy} depth {depth}", progress)
    if not parts:
        return np.empty((0, policy_n_params(policy, depth))), np.empty((0, START_DIM))
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def generate_dataset(policy: str, depth: int, n: int, seed: int, horizon: int = HORIZON, max_rounds: int = 10,
                     params: ReacherParams = ReacherParams(), n_workers: int = 1, progress: bool = True,
                     **search) -> tuple[dict, dict]:
    """``n`` stable trajectories (module docstring) and a record of the draws.

    Round r draws ``n`` (first round) or 1.5x the missing count from its own seed
    (``run_seeds(seed, r + 1)[r]``); the first ``n`` kept draws in draw order form the dataset.
    The record has ``n_drawn``, ``n_stable_batched`` (pre-filter), ``n_stable`` (PyBullet, among the
    pre-filtered), ``n_stable_all_joints`` (those that also settle the forearm roll), ``search_s`` and
    ``pybullet_s`` (wall clock).
    """
    _check_policy(policy, depth)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be an int >= 1, got {n!r}")
    kept = []
    record = dict(n_drawn=0, n_stable_batched=0, n_stable=0, n_stable_all_joints=0, search_s=0.0, pybullet_s=0.0)
    for round_ in range(max_rounds):
        missing = n - sum(len(k[0]) for k in kept)
        if missing <= 0:
            break
        count = n if round_ == 0 else missing + missing // 2 + 1
        t0 = time.perf_counter()
        theta, starts = draw_policies(policy, depth, count, run_seeds(seed, round_ + 1)[round_], n_workers=n_workers,
                                      progress=progress, **search)
        long = batched_rollout(policy, depth, theta, starts, STABILITY_STEPS, params)
        candidates = np.nonzero(is_settled(long.q_dot))[0]
        t1 = time.perf_counter()
        q, qd, obs, actions, rewards = pybullet_rollouts(policy, depth, theta[candidates], starts[candidates],
                                                         STABILITY_STEPS, params, n_workers, progress)
        stable = is_settled(qd)
        record["search_s"] += t1 - t0
        record["pybullet_s"] += time.perf_counter() - t1
        record["n_drawn"] += count
        record["n_stable_batched"] += int(candidates.size)
        record["n_stable"] += int(stable.sum())
        record["n_stable_all_joints"] += int(is_settled(qd, range(N_JOINTS)).sum())
        T = horizon
        kept.append((theta[candidates][stable], starts[candidates][stable], obs[stable, :T + 1], q[stable, :T + 1],
                     actions[stable, :T], -rewards[stable, :T].sum(axis=1)))
    if sum(len(k[0]) for k in kept) < n:                    # checked after the loop: the last round may fill it
        raise RuntimeError(f"{policy} depth {depth}: fewer than {n} stable trajectories after {max_rounds} rounds "
                           f"({record['n_stable']} of {record['n_drawn']} draws stable)")
    arrays = [np.concatenate(parts)[:n] for parts in zip(*kept)]
    theta, starts, states, q, actions, cost = arrays
    ds = {"theta": theta, "starts": starts, "initial_states": states[:, 0].copy(), "states": states, "q": q,
          "actions": actions, "cost": cost, "policy": policy, "depth": int(depth), "seed": int(seed)}
    validate_dataset(ds)
    return ds, record


# ------------------------------------------------------------------------------------------ save / load

def validate_dataset(ds: dict, source: str = "dataset") -> None:
    """Raise ValueError naming ``source`` and the problem if ``ds`` breaks the schema (module docstring)."""
    check_dataset_keys(ds, ARRAY_KEYS + META_KEYS, POLICIES, source)
    policy, depth = ds["policy"], ds["depth"]
    try:
        P = policy_n_params(policy, int(depth))
    except ValueError as err:
        raise ValueError(f"{source}: {err}") from None
    n = np.shape(ds["theta"])[0] if np.ndim(ds["theta"]) == 2 else None
    T = np.shape(ds["actions"])[1] if np.ndim(ds["actions"]) == 3 else None
    T1 = None if T is None else T + 1
    check_schema({k: ds[k] for k in ARRAY_KEYS},
                 {"theta": (np.float64, (n, P)), "starts": (np.float64, (n, START_DIM)),
                  "initial_states": (np.float64, (n, OBS_DIM)), "states": (np.float64, (n, T1, OBS_DIM)),
                  "q": (np.float64, (n, T1, N_JOINTS)), "actions": (np.float64, (n, T, N_JOINTS)),
                  "cost": (np.float64, (n,))}, source)
    if not np.array_equal(ds["states"][:, 0], ds["initial_states"]):
        raise ValueError(f"{source}: states[:, 0] differs from initial_states")


def save_dataset(path, ds: dict):
    """Write ``ds`` (validated first) to one ``.npz`` file, atomically."""
    validate_dataset(ds, str(path))
    return write_npz(path, {k: np.asarray(ds[k]) for k in ARRAY_KEYS + META_KEYS})


def load_dataset(path) -> dict:
    """Read a dataset written by :func:`save_dataset`; ValueError naming the file if unreadable or off-schema."""
    ds = read_with_scalars(path, META_KEYS)
    validate_dataset(ds, str(path))
    return ds
