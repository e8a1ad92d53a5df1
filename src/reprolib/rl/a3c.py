"""A3C for continuous actions (report R3, section 4.6, Algorithm 1), with entropy regularisation.

Read top to bottom: config -> networks -> shared Adam -> one worker (Algorithm 1) -> ``train`` (the
parent: start workers, collect episode records, checkpoint, fail loudly) -> ``evaluate`` -> timing.

Algorithm (Algorithm 1 plus the entropy term of eq. 22)
------------------------------------------------------
Each worker repeats: copy the global actor/critic into its local ones (line 5); act for up to ``t_max``
steps or until the episode ends (lines 8-13), with ``a ~ N(mu(s), sigma(s)^2)`` clipped to the action box
for the env; bootstrap ``R = V(s_t)`` (0 if the env *terminated*; a time-limit truncation bootstraps,
since the state is not terminal) and form the n-step returns ``R <- r_i + gamma R`` (lines 14-16);
accumulate the gradients of the whole segment (lines 17-18),

    actor:  - sum_i [ log pi(a_i | s_i) (R_i - V(s_i)) + beta H(pi(. | s_i)) ]   (advantage not differentiated)
    critic:   sum_i (R_i - V(s_i))^2

and apply them to the global networks (line 19) Hogwild-style: the local gradients are handed to the
shared parameters and a shared Adam steps them in place, without a lock. ``log pi`` is of the unclipped
Gaussian sample. Actor: 2 x 400 ReLU, ``mu = tanh(.)``, ``sigma = softplus(.) + sigma_eps``; critic:
2 x 200 ReLU, linear value (section 4.7, Figure 16).

Hyper-parameters. Table 1 of the report gives: Adam learning rate 1e-3 for the actor and for the critic,
2 hidden layers, 400 neurons per actor layer, 200 per critic layer, gamma 0.95, entropy beta 0.01 -- the
defaults here. Table 1 gives **no** update interval ``t_max`` and **no** maximum episode count. Section
4.6 says the learners sync "at the start of each episode", that "the episode is t_max steps", and that the
gradients are applied "after each episode"; with 300-step episodes (section 5.5) that reads as
``t_max = 300``, one update per episode, which is our default. ``max_episodes = 1000`` is our choice (the
report's runs converge after 400 (car) and 500 (ship) episodes, section 5.5; it states no T_max).
A first check on ``reprolib/MarinerPath-v0`` (straight, default kwargs, 2 workers, seed 0, 600 episodes):
``t_max = 300`` went from 0.15 (first 50 episodes) to 0.99 scaled reward (last 50), 0.98 from episode 200
on; ``t_max = 20`` stalled at 0.36 and ended saturated (mean |a| 0.93). One seed each: a hint, not a result.

Multiprocessing design
----------------------
- Workers are ``torch.multiprocessing`` processes, never forked from the caller by default. Plain
  ``fork`` of the caller is unsafe here: a Jupyter/papermill kernel has threads (ZMQ, IO), and a process
  whose OpenMP pool has started can deadlock in the child. ``spawn`` (a fresh interpreter per worker) is
  safe but costs ~2-3 s per run and worker (importing torch, and ``torch._dynamo``, which the first
  ``Adam.step`` imports). The default is therefore **forkserver** (``spawn`` where it does not exist,
  i.e. Windows): a clean single-threaded server process, started by a fresh interpreter on the first
  run of a session with this module and ``torch._dynamo`` preloaded, forks the workers -- spawn's safety,
  ~20 ms per worker after the first run. Shared tensors reach the workers by file descriptor either
  way. Consequences: envs must be importable by id (see :mod:`reprolib.rl.toy`), a script calling
  :func:`train` needs ``if __name__ == "__main__":``, and with forkserver the workers run the code as it
  was when the server started (restart the kernel after editing reprolib). ``start_method="spawn"`` or
  ``"fork"`` can be chosen.
- Each worker runs with one intra-op thread (``OMP_NUM_THREADS=MKL_NUM_THREADS=1`` in its environment at
  start and ``torch.set_num_threads(1)``), so N workers use N cores without oversubscription.
- The global actor and critic live in shared memory (``share_memory()``); so do the two Adam optimisers'
  state tensors (``step``, ``exp_avg``, ``exp_avg_sq``), which :class:`SharedAdam` creates eagerly before
  the workers start (Adam would otherwise create them lazily, privately, in each worker).
- Hogwild and Adam. Lock-free steps of a shared Adam race on its state, not only on the weights.
  PyTorch's default (single-tensor) CPU Adam updates a whole tensor's ``exp_avg``, then its whole
  ``exp_avg_sq``, then the parameter; a step from another worker that lands in between divides a first
  moment that already holds a new (possibly much larger) gradient by a second moment that does not yet,
  and the step can be orders of magnitude larger than ``lr``. On the toy task with 2 workers this threw
  the policy into saturation (``mu = +-1``, ``sigma -> sigma_eps`` in one update) in 2 of 24 seeds (and
  up to a third of runs while the machine was loaded); with one worker, never. We therefore step with
  the **fused** Adam kernel (``fused_adam=True``), which updates ``m``, ``v`` and the weight element by
  element in one pass, as TensorFlow's ``ApplyAdam`` (the report's library) does: still lock-free,
  the race window shrinks to single elements, and 0 of 60 seeds collapsed. ``lock_updates=True``
  serialises the optimiser steps instead (0 of 24 with the unfused kernel; gradients are still computed
  in parallel and weights still read without a lock).
- A shared ``mp.Value`` counts *started* episodes: a worker reserves the next episode under its lock and
  stops once ``max_episodes`` have been reserved, so exactly ``max_episodes`` episodes run in total. The
  parent numbers episodes in the order they *finish* (``episode`` 0, 1, ...), the x-axis of the curves.
- The parent polls a result queue with a timeout and, between polls, every worker's liveness. A worker
  that raises sends its exception and traceback, a worker that vanishes (killed, ``os._exit``, segfault)
  is seen through its exit code; either way the others are stopped and :class:`WorkerError` is raised,
  naming the worker. A non-finite loss raises ``FloatingPointError("non-finite loss ...")`` inside the
  worker and surfaces the same way.
- Checkpoints are written by the parent (the only writer): every ``checkpoint_every`` finished episodes and
  at the end, ``checkpoint_dir/a3c_latest.pt`` (atomic rename) holds the global actor/critic, both Adam
  states, the number of finished episodes and their records without the wall-clock columns
  (:data:`TIMING_COLUMNS`), so a repeatable run writes a byte-identical checkpoint. The snapshot is taken
  while workers keep updating (no lock, as Hogwild), and episodes in flight at that moment are not in it:
  ``resume=True`` restarts the counter at the finished count and runs the missing episodes afresh.

Seeding and what Hogwild leaves non-deterministic
-------------------------------------------------
The global networks are initialised under ``torch.manual_seed(seed)`` in the parent. Worker ``w`` draws
everything from ``numpy.random.SeedSequence(seed, spawn_key=(w, start))`` (``start`` = episodes finished
when the run (re)started: 0 for a fresh run): one seed for its own ``torch.Generator`` (action noise) and
one for its env's first ``reset`` (later resets continue the env's generator). So each worker's stream of
start states and noise is fixed by ``(seed, w)``. What is *not* fixed with ``n_workers > 1`` is the
interleaving of the processes: when each worker reads the global weights, whose gradient steps land first
(and, without locks, the occasional torn/overwritten update), and which episodes are reserved by which
worker -- all OS-scheduling dependent. Curves from the same seed therefore differ run to run; only their
statistics should agree. With ``n_workers = 1`` there is no interleaving and a run is bit-for-bit
repeatable (same episode records but for the wall-clock columns, same final weights and checkpoint bytes,
tested): nothing else in a run depends on the clock (checkpoints are taken every ``checkpoint_every``
*episodes*). Resuming reseeds the workers (the ``start`` key), so a resumed run is deterministic given the
checkpoint but is not the uninterrupted run.

Per-update diagnostics (is the policy collapsing?)
-------------------------------------------------
Each update also logs, over the states of its segment, the actor's pre-tanh mean ``z`` (``mu = tanh(z)``)
*before* the step: ``mean_abs_pre_tanh`` (mean ``|z|``), ``mean_sigma``, ``share_saturated`` (share of
states with ``|tanh(z)| >`` :data:`SATURATION`: the mean action at the edge of the box, where the
gradient through tanh vanishes) and ``update_shift``, the mean ``|z_after - z|`` of the same states
under the global actor right after the optimiser step (with several workers it includes the steps
the others landed since the sync). An episode's record holds the step-weighted mean over its updates
(one update per episode with the default ``t_max``). Computing them costs one extra actor forward pass
per update, whose wall time is subtracted from the episode's wall-clock columns and whose CPU time from
``cpu_s``. The collapse rule that reads
them is :func:`reprolib.rl.diagnostics.collapsed`.

Timing (Table 2 of the report)
------------------------------
Each episode record carries per-step means (wall clock): ``env_s`` (``env.step`` only: the simulation),
``algorithm_s`` (everything else in the worker's loop: forward passes, sampling, backward, gradient
hand-off, optimiser step, weight sync) and ``step_s = algorithm_s + env_s``; and ``cpu_s``, the worker
process's CPU time per step; and, for envs that keep ``phase_seconds`` (the path-following envs), the
split of ``env_s`` into ``action_s``, ``simulation_s``, ``sensors_s`` (NaN for other envs; the rest of
``env_s`` is gymnasium's wrappers). On a machine shared with other jobs the wall-clock columns grow with the
contention while ``cpu_s`` does not, so ``cpu_s / step_s`` (the worker's share of a core) tells whether a
slow-down is the algorithm's or the machine's. :func:`timing_summary` turns records into the table's
mean +- sd per control step.
"""
from __future__ import annotations

import dataclasses
import math
import os
import queue as queue_module
import time
import traceback
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import torch
import torch.multiprocessing as mp
from torch import nn
from torch.nn import functional as F

import reprolib.envs.car  # noqa: F401  (registers the R3 envs, also in freshly spawned worker processes)
from reprolib.pipeline.artifacts import atomic_path
from . import toy  # noqa: F401  (registers the test env)

START_METHODS = ("forkserver", "spawn", "fork")
DEFAULT_START_METHOD = "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"
CHECKPOINT_NAME = "a3c_latest.pt"
PHASE_COLUMNS = ("action_s", "simulation_s", "sensors_s")
# the actor's state over an episode's updates (see "Per-update diagnostics" in the module docstring)
DIAGNOSTIC_COLUMNS = ("mean_abs_pre_tanh", "mean_sigma", "share_saturated", "update_shift")
SATURATION = 0.99   # |tanh(z)| above this: the mean action sits at the edge of the box
RECORD_COLUMNS = ("episode", "worker", "worker_episode", "reward", "scaled_reward", "steps", "wall_s",
                  "episode_s", "mean_abs_action", "algorithm_s", "env_s", "step_s", "cpu_s") + PHASE_COLUMNS \
    + DIAGNOSTIC_COLUMNS
# the wall-clock columns of a record: they vary run to run, so checkpoints and result files leave them out
TIMING_COLUMNS = ("wall_s", "episode_s", "algorithm_s", "env_s", "step_s", "cpu_s") + PHASE_COLUMNS


class WorkerError(RuntimeError):
    """A worker process failed (raised, or died); ``worker`` is its id, ``detail`` its traceback if any."""

    def __init__(self, worker: int, message: str, detail: str = ""):
        self.worker, self.detail = worker, detail
        super().__init__(f"A3C worker {worker} failed: {message}" + (f"\n--- worker traceback ---\n{detail}"
                                                                       if detail else ""))


# ---------------------------------------------------------------------------------------------- config

def _default_workers() -> int:
    return os.cpu_count() or 1


@dataclasses.dataclass
class A3CConfig:
    """A3C run settings; defaults are Table 1 of the report where it gives a value (see module docstring)."""

    env_id: str = "reprolib/MarinerPath-v0"
    env_kwargs: dict = dataclasses.field(default_factory=dict)
    n_workers: int = dataclasses.field(default_factory=_default_workers)
    max_episodes: int = 1000            # total over all workers (our choice; the report gives none)
    t_max: int = 300                    # update interval in steps (section 4.6: one 300-step episode)
    gamma: float = 0.95                 # Table 1
    actor_lr: float = 1e-3              # Table 1
    critic_lr: float = 1e-3             # Table 1
    entropy_beta: float = 0.01          # Table 1
    actor_hidden: tuple[int, ...] = (400, 400)    # Table 1 / section 4.7
    critic_hidden: tuple[int, ...] = (200, 200)   # Table 1 / section 4.7
    sigma_eps: float = 1e-3             # added to softplus(sigma) so the Gaussian never collapses
    seed: int = 0
    checkpoint_dir: str | None = None
    checkpoint_every: int = 100         # finished episodes between checkpoints
    resume: bool = False                # continue from checkpoint_dir/a3c_latest.pt if it exists
    init_weights: str | None = None     # checkpoint whose actor/critic start a fresh run (transfer learning)
    fused_adam: bool = True             # per-element fused Adam kernel (see "Hogwild and Adam" above)
    lock_updates: bool = False          # serialise the optimiser steps with a lock (not Hogwild)
    start_method: str = DEFAULT_START_METHOD
    poll_s: float = 0.2                 # parent's queue timeout between liveness checks

    def __post_init__(self):
        self.actor_hidden, self.critic_hidden = tuple(self.actor_hidden), tuple(self.critic_hidden)
        positive_ints = {"n_workers": self.n_workers, "max_episodes": self.max_episodes, "t_max": self.t_max,
                         "checkpoint_every": self.checkpoint_every}
        for name, value in positive_ints.items():
            if not (isinstance(value, (int, np.integer)) and value >= 1):
                raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma!r}")
        for name in ("actor_lr", "critic_lr", "sigma_eps", "poll_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        if not self.entropy_beta >= 0:
            raise ValueError(f"entropy_beta must be >= 0, got {self.entropy_beta!r}")
        for name in ("actor_hidden", "critic_hidden"):
            sizes = getattr(self, name)
            if not sizes or not all(isinstance(h, (int, np.integer)) and h >= 1 for h in sizes):
                raise ValueError(f"{name} must be a non-empty sequence of integers >= 1, got {sizes!r}")
        if self.start_method not in START_METHODS:
            raise ValueError(f"unknown start_method {self.start_method!r}; allowed: {', '.join(START_METHODS)}")
        if self.resume and self.checkpoint_dir is None:
            raise ValueError("resume=True needs a checkpoint_dir")
        if self.resume and self.init_weights is not None:
            raise ValueError("give either resume=True or init_weights, not both")


# -------------------------------------------------------------------------------------------- networks

def _mlp(sizes: Sequence[int]) -> nn.Sequential:
    layers = []
    for n_in, n_out in zip(sizes[:-1], sizes[1:]):
        layers += [nn.Linear(n_in, n_out), nn.ReLU()]
    return nn.Sequential(*layers)


class Actor(nn.Module):
    """Gaussian policy: ReLU trunk, ``mu = tanh(.)`` in [-1, 1], ``sigma = softplus(.) + sigma_eps``."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: Sequence[int] = (400, 400), sigma_eps: float = 1e-3):
        super().__init__()
        self.trunk = _mlp((obs_dim, *hidden))
        self.mu = nn.Linear(hidden[-1], act_dim)
        self.sigma = nn.Linear(hidden[-1], act_dim)
        self.sigma_eps = float(sigma_eps)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        z, sigma = self.pre_tanh(obs)
        return torch.tanh(z), sigma

    def pre_tanh(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(z, sigma)`` with ``mu = tanh(z)``: ``|z|`` of a few units means the mean sits at the box edge."""
        h = self.trunk(obs)
        return self.mu(h), F.softplus(self.sigma(h)) + self.sigma_eps

    @torch.no_grad()
    def act(self, obs, deterministic: bool = True, generator: torch.Generator | None = None) -> np.ndarray:
        """Action for one observation, clipped to [-1, 1]: ``mu`` if deterministic, else a Gaussian sample."""
        mu, sigma = self(torch.as_tensor(np.asarray(obs), dtype=torch.float32))
        a = mu if deterministic else mu + sigma * torch.randn(mu.shape, generator=generator)
        return a.clamp(-1.0, 1.0).numpy().astype(np.float64)


class Critic(nn.Module):
    """State value: ReLU trunk and one linear output."""

    def __init__(self, obs_dim: int, hidden: Sequence[int] = (200, 200)):
        super().__init__()
        self.trunk = _mlp((obs_dim, *hidden))
        self.value = nn.Linear(hidden[-1], 1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.value(self.trunk(obs)).squeeze(-1)


def gaussian_log_prob(a: torch.Tensor, mu: torch.Tensor, sigma: torch.Tensor) -> torch.Tensor:
    return -((a - mu) ** 2) / (2 * sigma ** 2) - torch.log(sigma) - 0.5 * math.log(2 * math.pi)


def gaussian_entropy(sigma: torch.Tensor) -> torch.Tensor:
    return 0.5 + 0.5 * math.log(2 * math.pi) + torch.log(sigma)


def make_env(env_id: str, env_kwargs: dict | None = None) -> gym.Env:
    """``gymnasium.make`` of a registered id, with the registered ids in the error."""
    if env_id not in gym.registry:
        reprolib_ids = sorted(k for k in gym.registry if k.startswith("reprolib/"))
        raise ValueError(f"unknown env {env_id!r}; registered reprolib envs: {', '.join(reprolib_ids)}")
    return gym.make(env_id, **(env_kwargs or {}))


def _spaces(env: gym.Env) -> tuple[int, int]:
    obs_space, act_space = env.observation_space, env.action_space
    if not (isinstance(act_space, gym.spaces.Box) and np.all(act_space.low == -1) and np.all(act_space.high == 1)):
        raise ValueError(f"A3C needs a Box action space with bounds [-1, 1] (tanh mean), got {act_space}")
    if not (isinstance(obs_space, gym.spaces.Box) and len(obs_space.shape) == 1):
        raise ValueError(f"A3C needs a 1-D Box observation space, got {obs_space}")
    return obs_space.shape[0], act_space.shape[0]


def build_networks(config: A3CConfig, obs_dim: int, act_dim: int) -> tuple[Actor, Critic]:
    return (Actor(obs_dim, act_dim, config.actor_hidden, config.sigma_eps),
            Critic(obs_dim, config.critic_hidden))


# ----------------------------------------------------------------------------------------- shared Adam

class SharedAdam(torch.optim.Adam):
    """Adam whose state is created now (not at the first step) so it can be moved to shared memory."""

    def __init__(self, params, lr: float = 1e-3, **kwargs):
        super().__init__(params, lr=lr, **kwargs)
        for group in self.param_groups:
            for p in group["params"]:
                state = self.state[p]
                state["step"] = torch.zeros(())
                state["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                state["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
                if group["amsgrad"]:
                    state["max_exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)

    def share_memory(self) -> SharedAdam:
        for state in self.state.values():
            for tensor in state.values():
                tensor.share_memory_()
        return self


# ----------------------------------------------------------------------------------------- the worker

def _reserve_episode(counter, max_episodes: int) -> bool:
    with counter.get_lock():
        if counter.value >= max_episodes:
            return False
        counter.value += 1
        return True


def _worker(w: int, config: A3CConfig, g_actor: Actor, g_critic: Critic, actor_opt: SharedAdam,
            critic_opt: SharedAdam, counter, update_lock, results, start_episode: int, t0: float) -> None:
    """One learner of Algorithm 1; sends ``("episode", record)`` per episode, then ``("done", w)``."""
    try:
        torch.set_num_threads(1)
        for opt, net in ((actor_opt, g_actor), (critic_opt, g_critic)):
            if any(a is not b for a, b in zip(opt.param_groups[0]["params"], net.parameters())):
                raise RuntimeError("a shared optimiser lost its link to the shared parameters in transit")
        seeds = np.random.SeedSequence(config.seed, spawn_key=(w, start_episode)).generate_state(2, np.uint32)
        generator = torch.Generator().manual_seed(int(seeds[0]))
        env = make_env(config.env_id, config.env_kwargs)
        max_reward = getattr(env.unwrapped, "max_episode_reward", None)
        phases = getattr(env.unwrapped, "phase_seconds", None)     # envs that split their step time
        obs_dim, act_dim = _spaces(env)
        actor, critic = build_networks(config, obs_dim, act_dim)
        worker_episode = 0
        while _reserve_episode(counter, config.max_episodes):
            t_start, cpu_start = time.perf_counter(), time.process_time()
            env_time, steps, reward_sum, abs_action_sum, diag_time, diag_cpu = 0.0, 0, 0.0, 0.0, 0.0, 0.0
            diag = dict.fromkeys(DIAGNOSTIC_COLUMNS, 0.0)
            obs, _ = env.reset(seed=int(seeds[1]) if worker_episode == 0 else None)
            phases_start = dict(phases) if phases is not None else None
            episode_over = False
            while not episode_over:
                actor.load_state_dict(g_actor.state_dict())          # line 5: sync with the global nets
                critic.load_state_dict(g_critic.state_dict())
                states, actions, rewards = [], [], []
                terminated = False
                for _ in range(config.t_max):                        # lines 8-13
                    s = torch.as_tensor(obs, dtype=torch.float32)
                    with torch.no_grad():
                        mu, sigma = actor(s)
                        a = mu + sigma * torch.randn(mu.shape, generator=generator)
                    a_env = a.clamp(-1.0, 1.0).numpy().astype(np.float64)
                    t_env = time.perf_counter()
                    obs, r, terminated, truncated, _ = env.step(a_env)
                    env_time += time.perf_counter() - t_env
                    states.append(s)
                    actions.append(a)
                    rewards.append(float(r))
                    steps += 1
                    reward_sum += float(r)
                    abs_action_sum += float(np.abs(a_env).mean())
                    if terminated or truncated:
                        episode_over = True
                        break
                s_batch, a_batch = torch.stack(states), torch.stack(actions)
                with torch.no_grad():                                # line 14 (0 if terminal)
                    R = 0.0 if terminated else float(critic(torch.as_tensor(obs, dtype=torch.float32)))
                returns = []
                for r in reversed(rewards):                          # lines 15-16
                    R = r + config.gamma * R
                    returns.append(R)
                returns = torch.tensor(returns[::-1], dtype=torch.float32)
                values = critic(s_batch)                             # lines 17-18, batched
                z, sigma = actor.pre_tanh(s_batch)
                mu = torch.tanh(z)
                advantage = (returns - values).detach()
                log_prob = gaussian_log_prob(a_batch, mu, sigma).sum(-1)
                entropy = gaussian_entropy(sigma).sum(-1)
                actor_loss = -(log_prob * advantage + config.entropy_beta * entropy).sum()
                critic_loss = ((returns - values) ** 2).sum()
                if not (torch.isfinite(actor_loss) and torch.isfinite(critic_loss)):
                    raise FloatingPointError(
                        f"non-finite loss in worker {w} (actor {actor_loss.item()}, critic {critic_loss.item()}) "
                        f"in its episode {worker_episode} at step {steps}; rewards of the segment "
                        f"finite: {bool(np.all(np.isfinite(rewards)))}")
                actor.zero_grad(set_to_none=True)
                critic.zero_grad(set_to_none=True)
                (actor_loss + critic_loss).backward()                # separate nets: separate gradients
                for local, shared in ((actor, g_actor), (critic, g_critic)):   # line 19, Hogwild
                    for lp, gp in zip(local.parameters(), shared.parameters()):
                        gp.grad = lp.grad
                if update_lock is None:
                    actor_opt.step()
                    critic_opt.step()
                else:
                    with update_lock:
                        actor_opt.step()
                        critic_opt.step()
                t_diag, c_diag = time.perf_counter(), time.process_time()   # diagnostics, left out of the timing
                with torch.no_grad():
                    z_after, _ = g_actor.pre_tanh(s_batch)
                    n = len(rewards)
                    diag["mean_abs_pre_tanh"] += float(z.abs().mean()) * n
                    diag["mean_sigma"] += float(sigma.mean()) * n
                    diag["share_saturated"] += float((mu.abs() > SATURATION).float().mean()) * n
                    diag["update_shift"] += float((z_after - z).abs().mean()) * n
                diag_time += time.perf_counter() - t_diag
                diag_cpu += time.process_time() - c_diag
            episode_s = time.perf_counter() - t_start - diag_time
            cpu_s = time.process_time() - cpu_start - diag_cpu
            results.put(("episode", {
                "worker": w, "worker_episode": worker_episode, "reward": reward_sum,
                "scaled_reward": reward_sum / max_reward if max_reward else float("nan"),
                "steps": steps, "wall_s": time.time() - t0, "episode_s": episode_s,
                "mean_abs_action": abs_action_sum / steps, "algorithm_s": (episode_s - env_time) / steps,
                "env_s": env_time / steps, "step_s": episode_s / steps, "cpu_s": cpu_s / steps,
                **{f"{k}_s": (phases[k] - phases_start[k]) / steps if phases is not None else float("nan")
                   for k in ("action", "simulation", "sensors")},
                **{k: v / steps for k, v in diag.items()}}))
            worker_episode += 1
        results.put(("done", w))
    except BaseException as exc:  # noqa: BLE001 -- report everything, then exit non-zero
        results.put(("error", w, f"{type(exc).__name__}: {exc}", traceback.format_exc()))
        raise SystemExit(1) from None


# ----------------------------------------------------------------------------------------- the parent

@dataclasses.dataclass
class A3CResult:
    """Episode records (one row per finished episode, in finishing order) and the final global networks.

    ``wall_s`` of a record is seconds from the start of the ``train`` call that ran it (a resumed run's
    own records start again from 0; the restored ones have NaN in the wall-clock columns, which
    checkpoints do not keep)."""

    episodes: pd.DataFrame
    actor: Actor
    critic: Critic
    config: A3CConfig
    wall_s: float                       # this call's wall time (start-up included)
    env_steps: int                      # env steps of this call (not of episodes restored by resume)
    resumed_from: int = 0               # finished episodes taken from the checkpoint

    @property
    def steps_per_s(self) -> float:
        return self.env_steps / self.wall_s if self.wall_s > 0 else float("nan")


def checkpoint_path(checkpoint_dir: str | Path) -> Path:
    return Path(checkpoint_dir) / CHECKPOINT_NAME


def save_checkpoint(path: str | Path, actor: Actor, critic: Critic, actor_opt: SharedAdam,
                    critic_opt: SharedAdam, records: list[dict], config: A3CConfig) -> Path:
    """Atomically write the global networks, both optimiser states and the finished episodes' records."""
    snapshot = {
        "actor": {k: v.detach().clone() for k, v in actor.state_dict().items()},
        "critic": {k: v.detach().clone() for k, v in critic.state_dict().items()},
        "actor_opt": actor_opt.state_dict(), "critic_opt": critic_opt.state_dict(),
        "episodes_done": len(records),
        "records": [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in records],
        "config": {k: (list(v) if isinstance(v, tuple) else v) for k, v in dataclasses.asdict(config).items()
                   if k != "env_kwargs"},
        "env_kwargs": repr(config.env_kwargs),
    }
    with atomic_path(path) as tmp:
        torch.save(snapshot, tmp)
    return Path(path)


def load_checkpoint(path: str | Path) -> dict:
    return torch.load(Path(path), map_location="cpu", weights_only=True)


def _stop(processes: list) -> None:
    """Terminate the workers still running (after an error; after a normal end all have exited)."""
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(2.0)
        if p.is_alive():
            p.kill()
            p.join(2.0)


def train(config: A3CConfig) -> A3CResult:
    """Run A3C with ``config.n_workers`` processes until ``config.max_episodes`` episodes have finished.

    ``resume=True`` continues from ``checkpoint_dir/a3c_latest.pt`` if it exists (else starts fresh), up to
    the same total ``max_episodes``. Raises :class:`WorkerError` if any worker fails."""
    t_begin = time.perf_counter()
    probe = make_env(config.env_id, config.env_kwargs)
    obs_dim, act_dim = _spaces(probe)
    probe.close()
    torch.manual_seed(config.seed)
    g_actor, g_critic = build_networks(config, obs_dim, act_dim)
    actor_opt = SharedAdam(g_actor.parameters(), lr=config.actor_lr, fused=config.fused_adam)
    critic_opt = SharedAdam(g_critic.parameters(), lr=config.critic_lr, fused=config.fused_adam)

    records: list[dict] = []
    ckpt = checkpoint_path(config.checkpoint_dir) if config.checkpoint_dir is not None else None
    if config.resume and ckpt.exists():
        state = load_checkpoint(ckpt)
        g_actor.load_state_dict(state["actor"])
        g_critic.load_state_dict(state["critic"])
        actor_opt.load_state_dict(state["actor_opt"])
        critic_opt.load_state_dict(state["critic_opt"])
        records = list(state["records"])
    elif config.init_weights is not None:
        state = load_checkpoint(config.init_weights)
        g_actor.load_state_dict(state["actor"])
        g_critic.load_state_dict(state["critic"])
    resumed_from = len(records)
    g_actor.share_memory()
    g_critic.share_memory()
    actor_opt.share_memory()
    critic_opt.share_memory()

    ctx = mp.get_context(config.start_method)
    if config.start_method == "forkserver":   # no effect once this interpreter's forkserver runs
        ctx.set_forkserver_preload([__name__, "torch._dynamo"])   # Adam.step imports torch._dynamo (~1 s)
    counter = ctx.Value("i", resumed_from)
    update_lock = ctx.Lock() if config.lock_updates else None
    results = ctx.Queue()
    t0 = time.time()
    processes = [ctx.Process(target=_worker, name=f"a3c-worker-{w}", daemon=True,
                             args=(w, config, g_actor, g_critic, actor_opt, critic_opt, counter, update_lock,
                                   results, resumed_from, t0))
                 for w in range(config.n_workers)]
    saved_env = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    env_steps, last_saved, done = 0, resumed_from, set()

    def handle(message) -> None:
        nonlocal env_steps, last_saved
        kind = message[0]
        if kind == "error":
            _, w, text, detail = message
            raise WorkerError(w, text, detail)
        if kind == "done":
            done.add(message[1])
            return
        record = {"episode": len(records), **message[1]}
        records.append(record)
        env_steps += record["steps"]
        if ckpt is not None and len(records) - last_saved >= config.checkpoint_every:
            save_checkpoint(ckpt, g_actor, g_critic, actor_opt, critic_opt, records, config)
            last_saved = len(records)

    try:
        os.environ.update(OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
        for p in processes:
            p.start()
        while len(done) < len(processes):
            try:
                handle(results.get(timeout=config.poll_s))
                continue
            except queue_module.Empty:
                pass
            for w, p in enumerate(processes):
                if w not in done and p.exitcode is not None:
                    # it may have sent its error (or its last records) just before exiting: drain first
                    deadline = time.monotonic() + 1.0
                    while w not in done and time.monotonic() < deadline:
                        try:
                            handle(results.get(timeout=0.1))
                        except queue_module.Empty:
                            pass
                    if w not in done:
                        how = (f"killed by signal {-p.exitcode}" if p.exitcode < 0
                               else f"exit code {p.exitcode}")
                        raise WorkerError(w, f"process {p.pid} died without reporting ({how})")
        if ckpt is not None and len(records) > last_saved:
            save_checkpoint(ckpt, g_actor, g_critic, actor_opt, critic_opt, records, config)
    finally:
        for k, v in saved_env.items():
            os.environ.pop(k, None) if v is None else os.environ.__setitem__(k, v)
        _stop(processes)
        results.close()
        results.join_thread()

    actor, critic = build_networks(config, obs_dim, act_dim)   # plain (not shared) copies to hand back
    actor.load_state_dict(g_actor.state_dict())
    critic.load_state_dict(g_critic.state_dict())
    return A3CResult(episodes=pd.DataFrame(records, columns=list(RECORD_COLUMNS)), actor=actor, critic=critic,
                     config=config, wall_s=time.perf_counter() - t_begin, env_steps=env_steps,
                     resumed_from=resumed_from)


# ------------------------------------------------------------------------------------------ evaluation

def _flatten_info(info: dict) -> dict:
    flat = {}
    for key, value in info.items():
        arr = np.asarray(value)
        if arr.ndim == 0 and arr.dtype.kind in "biuf":
            flat[key] = arr.item()
        elif arr.ndim == 1 and arr.dtype.kind in "biuf":
            flat.update({f"{key}_{i}": float(v) for i, v in enumerate(arr)})
    return flat


def evaluate(actor: Actor, env_id: str, env_kwargs: dict | None = None, n_episodes: int = 1, seed: int = 0,
             deterministic: bool = True, reset_options: dict | None = None) -> pd.DataFrame:
    """Per-step log of ``n_episodes`` episodes: ``episode, step, obs_i, action_i, reward`` and the numeric
    ``info`` entries after the step (1-D arrays as ``key_i``). ``obs_i`` is the observation the action was
    chosen from. Episode ``k`` resets with seed ``seed + k``; ``deterministic=False`` samples the Gaussian
    with a generator seeded by ``seed``; ``reset_options`` go to every ``reset`` (e.g. a fixed start)."""
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    env = make_env(env_id, env_kwargs)
    _spaces(env)
    generator = torch.Generator().manual_seed(int(seed))
    rows = []
    actor.eval()
    for k in range(n_episodes):
        obs, _ = env.reset(seed=int(seed) + k, options=reset_options)
        over, t = False, 0
        while not over:
            a = actor.act(obs, deterministic=deterministic, generator=generator)
            next_obs, r, terminated, truncated, info = env.step(a)
            rows.append({"episode": k, "step": t, **{f"obs_{i}": float(v) for i, v in enumerate(obs)},
                         **{f"action_{i}": float(v) for i, v in enumerate(a)}, "reward": float(r),
                         **_flatten_info(info)})
            obs, t, over = next_obs, t + 1, terminated or truncated
    env.close()
    return pd.DataFrame(rows)


# -------------------------------------------------------------------------------------------- timing

def timing_summary(episodes: pd.DataFrame, by: str | Sequence[str] | None = None) -> pd.DataFrame:
    """Per-control-step time (Table 2): mean and sd over episodes of ``step_s``, ``algorithm_s``, ``env_s``,
    ``cpu_s`` and the phase columns (each episode's per-step mean), optionally grouped (e.g. by a ``workers`` column added by the caller)."""
    cols = ["step_s", "algorithm_s", "env_s", "cpu_s"]
    missing = [c for c in cols if c not in episodes]
    cols += [c for c in PHASE_COLUMNS if c in episodes]
    if missing:
        raise ValueError(f"episode records lack {missing}; expected the columns of A3C records")
    agg = {f"{c}_{stat}": (c, stat) for c in cols for stat in ("mean", "std")}
    if by is None:
        return episodes.assign(_all=0).groupby("_all").agg(**agg).reset_index(drop=True)
    return episodes.groupby(by).agg(**agg).reset_index()
