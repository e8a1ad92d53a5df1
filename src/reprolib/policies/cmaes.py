"""CMA-ES search for NN policy parameters on R1's cartpole (section 5.2.1), with pycma's ask/tell.

One search = one CMA-ES run from the zero vector for one initial state ``s0``; every generation is
ONE batched :func:`~reprolib.envs.cartpole.rollout` of the whole population (row j of the
population drives cartpole j, all started at ``s0``). :func:`search_policies` steps several
independent runs in lockstep so that one rollout serves all of them (less Python overhead); each
run's result is bit-identical to running it alone.

Objectives (minimised), for ``T = horizon`` steps, ``s_0..s_T`` and forces ``u_0..u_{T-1}``:

- A state is *alive* if it and every earlier state are finite and not :func:`failed`; the number of
  steps survived ``n`` is the number of leading alive states among ``s_1..s_T``.
- ``"lqr_cost"`` (eq. 17 summed over the T steps):
  ``J = sum_{t < n} min(s_t'Q s_t + u_t'R u_t, LOST_STEP_PENALTY) + LOST_STEP_PENALTY * (T - n)``.
  A trajectory that fails (or produces non-finite values) pays ``LOST_STEP_PENALTY`` per step it
  did not survive and its steps after the failure are ignored, so ``J`` is always finite and
  surviving longer always helps. Per-step costs are capped at the same value.
- ``"lqr_cost_to_go"`` (the default): ``"lqr_cost"`` plus, for trajectories that survive all T
  steps, the LQR cost-to-go of the last state ``s_T' P s_T / tau`` (P from eq. 20, divided by tau
  to be in per-step units like the sum), capped at ``LOST_STEP_PENALTY * T``. Eq. 17 integrates to
  infinity; the truncated sum lets a policy end the horizon drifting or off-centre almost for
  free, and the searches then often find policies that are not asymptotically stable.
- ``"survival"`` (R1's default cartpole reward, Figure 5b): ``J = -n``. A policy can reach the
  optimum ``-T`` while oscillating or drifting, i.e. without being asymptotically stable.

Search distribution: sep-CMA-ES (pycma's ``CMA_diagonal``; with P up to 181 and ~100 generations
a full covariance cannot be learned) with mean 0 and per-parameter initial std ``sigma0`` for
weights and ``BIAS_STD_FACTOR * sigma0`` for biases (wide initial biases give policies that come
to rest far from the origin or drift). Default budget: popsize 32, 100 generations (3200
rollouts per run), sigma0 from DEFAULT_SIGMA0 -- chosen so that 100 + 100 depth-1 runs take
about a minute on 2 cores and nearly all found policies are asymptotically stable.

Seeding: ``seed`` (int >= 0) seeds ``np.random.default_rng(seed)``, which draws ``s0`` (unless
given; components ~ U(-s0_scale, s0_scale), default S0_SCALE = 0.05 as the env and gym's
CartPole) and then pycma's seed, an int in [1, 2**31 - 1) (pycma needs a positive seed: 0 and
None mean "seed from the clock"). pycma samples from NumPy's global generator, which it reseeds;
each run keeps its own copy of that state and the caller's global state is put back, so runs do
not interfere and the same seed always gives the same result.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from ..envs.cartpole import (Q_LQR, R_LQR, CartPoleParams, failed, linearize, lqr_cost, rollout,
                             sample_initial_states)
from .nn import CARTPOLE_NN_CLASSES, cartpole_policy, layer_sizes, n_params

if TYPE_CHECKING:
    import cma

OBJECTIVES = ("lqr_cost_to_go", "lqr_cost", "survival")
DEFAULT_OBJECTIVE = "lqr_cost_to_go"
LOST_STEP_PENALTY = 100.0   # cost per step not survived, and cap of the per-step LQR cost
S0_SCALE = 0.05             # default initial-state scale
BIAS_STD_FACTOR = 0.2       # initial std of biases relative to weights
DEFAULT_POPSIZE = 32
DEFAULT_MAX_ITER = 100
DEFAULT_SIGMA0 = {0: 1.0, 1: 1.0, 3: 1.0, 5: 0.6}   # per depth; depth 5 saturates its tanh units at 1.0
QUIET = {"verbose": -9, "verb_log": 0, "verb_disp": 0}   # pycma prints and logs nothing


@dataclasses.dataclass(frozen=True)
class SearchResult:
    """Best policy found by one CMA-ES run.

    ``theta (P,)``: best evaluated parameters (flat layout of :mod:`reprolib.policies.nn`);
    ``cost``: its objective value; ``iterations``: generations run; ``evaluations``: rollouts run;
    ``s0 (4,)``: the initial state it was optimised for.
    """

    theta: np.ndarray
    cost: float
    iterations: int
    evaluations: int
    s0: np.ndarray
    depth: int
    objective: str


def _check_objective(objective: str) -> None:
    if objective not in OBJECTIVES:
        raise ValueError(f"unknown objective {objective!r}; allowed: {', '.join(OBJECTIVES)}")


def cost_to_go_matrix(params: CartPoleParams = CartPoleParams()) -> np.ndarray:
    """``P / tau`` (4x4): LQR cost-to-go ``s'Ps`` of eq. 20 in per-step units (see module docstring)."""
    A, B = linearize(params)
    return scipy.linalg.solve_continuous_are(A, B, Q_LQR, R_LQR) / params.tau


def steps_survived(states) -> np.ndarray:
    """Leading finite, non-failed states among ``s_1..s_T`` of ``states (N, T+1, 4)`` -> ``(N,)`` ints."""
    states = np.asarray(states, dtype=float)
    ok = np.isfinite(states[:, 1:]).all(axis=-1) & ~failed(states[:, 1:])
    return np.cumprod(ok, axis=1).sum(axis=1)


def trajectory_cost(states, forces, objective: str = DEFAULT_OBJECTIVE,
                    params: CartPoleParams = CartPoleParams()) -> np.ndarray:
    """Objective ``J (N,)`` of trajectories ``states (N, T+1, 4)``, ``forces (N, T)`` (module docstring)."""
    _check_objective(objective)
    states, forces = np.asarray(states, dtype=float), np.asarray(forces, dtype=float)
    n = steps_survived(states)
    if objective == "survival":
        return -n.astype(float)
    T = forces.shape[1]
    alive = np.arange(T)[None, :] < n[:, None]
    with np.errstate(over="ignore", invalid="ignore"):
        step = lqr_cost(states[:, :-1], forces)
        step = np.where(alive & np.isfinite(step), np.minimum(step, LOST_STEP_PENALTY), 0.0)
        J = step.sum(axis=1) + LOST_STEP_PENALTY * (T - n)
        if objective == "lqr_cost_to_go":
            s_T = states[:, -1]
            tail = np.einsum("ni,ij,nj->n", s_T, cost_to_go_matrix(params), s_T)
            J = J + np.where(n == T, np.minimum(np.nan_to_num(tail, nan=np.inf), LOST_STEP_PENALTY * T), 0.0)
    return J


def population_cost(population, s0, depth: int, objective: str = DEFAULT_OBJECTIVE, horizon: int = 250,
                    params: CartPoleParams = CartPoleParams(), policy: str = "nn") -> np.ndarray:
    """``J (N,)`` of a population ``(N, P)`` from start(s) ``s0`` ``(4,)`` or ``(N, 4)``: one batched rollout."""
    population = np.atleast_2d(np.asarray(population, dtype=float))
    starts = np.broadcast_to(np.asarray(s0, dtype=float), (population.shape[0], 4))
    with np.errstate(over="ignore", invalid="ignore"):
        states, forces = rollout(starts, cartpole_policy(population, depth, policy), horizon, params)
    return trajectory_cost(states, forces, objective, params)


def initial_stds(depth: int) -> np.ndarray:
    """Per-parameter multipliers of ``sigma0`` (flat layout): 1 for weights, BIAS_STD_FACTOR for biases."""
    sizes = layer_sizes(depth)
    parts = [np.concatenate([np.ones(o * i), np.full(o, BIAS_STD_FACTOR)]) for i, o in zip(sizes[:-1], sizes[1:])]
    return np.concatenate(parts)


class _OwnGlobalRandomState:
    """pycma draws from NumPy's global generator; give each ES its own saved copy of that state.

    ``with holder:`` swaps the holder's state in and, on exit, saves it and puts the previous one
    back, so several interleaved ES behave exactly as if each ran alone.
    """

    def __init__(self):
        self.state = None

    def __enter__(self):
        self._outer = np.random.get_state()
        if self.state is not None:
            np.random.set_state(self.state)
        return self

    def __exit__(self, *exc):
        self.state = np.random.get_state()
        np.random.set_state(self._outer)
        return False


def check_seeds(seeds) -> list:
    """``seeds`` as a list, each an int >= 0 (ValueError naming the first bad one)."""
    seeds = list(seeds)
    for seed in seeds:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seeds must be ints >= 0, got {seed!r}")
    return seeds


@dataclasses.dataclass
class LockstepRun:
    """One CMA-ES run of a lockstep batch (:func:`run_lockstep`): its strategy, its own copy of NumPy's
    global RNG state, the start it is optimised for (any 1-D array: a cartpole state, a reacher's
    ``[q0, q_dot0, goal]``), and the best parameters and cost evaluated so far."""

    es: cma.CMAEvolutionStrategy
    holder: _OwnGlobalRandomState
    start: np.ndarray
    theta: np.ndarray
    cost: float = np.inf
    evals: int = 0

    @classmethod
    def start_from_zero(cls, n_params: int, sigma0: float, options: dict, rng: np.random.Generator,
                        start) -> "LockstepRun":
        """A run from the zero vector with step size ``sigma0``; pycma's seed is drawn from ``rng``."""
        import cma  # here, not at the top: pycma imports matplotlib (~0.4 s), which workers that only fit models skip

        holder = _OwnGlobalRandomState()
        with holder:
            es = cma.CMAEvolutionStrategy(n_params * [0.0], sigma0, {**options, "seed": int(rng.integers(1, 2**31 - 1))})
        return cls(es, holder, np.asarray(start, dtype=float), np.zeros(n_params))


def run_lockstep(runs: list[LockstepRun], population_cost) -> list[LockstepRun]:
    """Step independent CMA-ES runs in lockstep until each stops: every generation, the populations
    of all active runs go to ONE call ``population_cost(population (N, P), starts (N, d)) -> (N,)``
    (row j of ``population`` is evaluated from ``starts[j]``, its run's start). Each run's result
    is bit-identical to running it alone (its own RNG state, its own pycma strategy)."""
    active = [run for run in runs if not run.es.stop()]
    while active:
        pops = []
        for run in active:
            with run.holder:
                pops.append(np.asarray(run.es.ask()))
        starts = np.concatenate([np.broadcast_to(run.start, (len(pop), run.start.size)) for run, pop in zip(active, pops)])
        costs = population_cost(np.concatenate(pops), starts)
        k = 0
        for run, pop in zip(active, pops):
            c, k = costs[k:k + len(pop)], k + len(pop)
            with run.holder:
                run.es.tell(list(pop), c.tolist())
            run.evals += len(pop)
            j = int(np.argmin(c))
            if c[j] < run.cost:
                run.theta, run.cost = pop[j].copy(), float(c[j])
        active = [run for run in active if not run.es.stop()]
    return runs


#: The anchor code's search (natolambert/continuousprediction nn_policy.py @ 1861a6b4, cmaes_opt):
#: ``cma.CMAEvolutionStrategy(P * [0], 1, {"tolfun": 1}).optimize`` -- full covariance, sigma0 = 1, pycma's
#: default population (4 + 3 ln P), run to convergence. Uncapped that is about 1e6 iterations per search, so
#: the search stops at ``maxfevals``, set to our searches' budget (32 x 100 = 3200 rollouts): a stated cap.
ANCHOR_SEARCH = {"sigma0": 1.0, "tolfun": 1.0, "maxfevals": DEFAULT_POPSIZE * DEFAULT_MAX_ITER}


def search_policies(depth: int, seeds, objective: str = DEFAULT_OBJECTIVE, s0s=None, popsize: int | None = None,
                    max_iter: int = DEFAULT_MAX_ITER, sigma0: float | None = None, horizon: int = 250,
                    params: CartPoleParams = CartPoleParams(), s0_scale: float = S0_SCALE,
                    cma_options: dict | None = None, policy: str = "nn") -> list[SearchResult]:
    """Independent CMA-ES runs, one per seed (and per ``s0s[k]`` if given), stepped in lockstep so
    that each generation of all runs still active is one batched rollout.

    Result k equals ``search_policy(depth, seeds[k], s0=s0s[k], ...)``: runs share no randomness.
    ``cma_options`` are extra pycma options (they override the defaults set here). ``policy``: the NN
    class (:data:`~reprolib.policies.nn.CARTPOLE_NN_CLASSES`); ``"nn_anchor"`` also takes the anchor's
    search (:data:`ANCHOR_SEARCH`: full covariance from sigma0 = 1, pycma's default population and
    ``tolfun``, stopped at the ``maxfevals`` cap) unless the arguments set it otherwise; ``max_iter``
    does not apply to it (its cap is ``maxfevals``, change it through ``cma_options``).
    """
    _check_objective(objective)
    if policy not in CARTPOLE_NN_CLASSES:
        raise ValueError(f"unknown NN policy class {policy!r}; allowed: {', '.join(CARTPOLE_NN_CLASSES)}")
    P = n_params(depth)
    if policy == "nn_anchor":
        sigma0 = ANCHOR_SEARCH["sigma0"] if sigma0 is None else sigma0
        options = {"tolfun": ANCHOR_SEARCH["tolfun"], "maxfevals": ANCHOR_SEARCH["maxfevals"], **QUIET,
                   **({} if popsize is None else {"popsize": popsize}), **(cma_options or {})}
    else:
        popsize = DEFAULT_POPSIZE if popsize is None else popsize
        sigma0 = DEFAULT_SIGMA0[depth] if sigma0 is None else sigma0
        options = {"popsize": popsize, "maxiter": max_iter, "CMA_diagonal": True, "CMA_stds": initial_stds(depth),
                   **QUIET, **(cma_options or {})}
    if (popsize is not None and popsize < 2) or max_iter < 1 or not sigma0 > 0 or horizon < 1:
        raise ValueError(f"need popsize >= 2, max_iter >= 1, sigma0 > 0, horizon >= 1; got popsize={popsize}, "
                         f"max_iter={max_iter}, sigma0={sigma0}, horizon={horizon}")
    seeds = check_seeds(seeds)
    if s0s is not None and len(s0s) != len(seeds):
        raise ValueError(f"s0s has {len(s0s)} states for {len(seeds)} seeds")
    runs = []
    for k, seed in enumerate(seeds):
        rng = np.random.default_rng(seed)
        drawn = sample_initial_states(rng, 1, s0_scale)[0]
        s0 = drawn if s0s is None else np.asarray(s0s[k], dtype=float).reshape(4)
        runs.append(LockstepRun.start_from_zero(P, sigma0, options, rng, s0))
    run_lockstep(runs, lambda pop, starts: population_cost(pop, starts, depth, objective, horizon, params, policy))
    return [SearchResult(r.theta, r.cost, r.es.countiter, r.evals, r.start, depth, objective) for r in runs]


def search_policy(depth: int, seed: int, objective: str = DEFAULT_OBJECTIVE, s0=None, popsize: int | None = None,
                  max_iter: int = DEFAULT_MAX_ITER, sigma0: float | None = None, horizon: int = 250,
                  params: CartPoleParams = CartPoleParams(), s0_scale: float = S0_SCALE,
                  cma_options: dict | None = None, policy: str = "nn") -> SearchResult:
    """One CMA-ES run for a depth-``depth`` NN policy; see the module docstring.

    ``popsize`` None means DEFAULT_POPSIZE, ``sigma0`` None means DEFAULT_SIGMA0[depth].
    """
    return search_policies(depth, [seed], objective, None if s0 is None else [s0], popsize, max_iter,
                           sigma0, horizon, params, s0_scale, cma_options, policy)[0]
