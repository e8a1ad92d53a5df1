"""Behaviour cloning and DAgger for the pose generator of report R2 chapter 5 (our own small loops).

Why our own loops
-----------------
The ``imitation`` library (HumanCompatibleAI) pins ``gymnasium~=0.29`` and cannot be installed beside the
gymnasium 1.x this project uses (stable-baselines3 2.x, :mod:`reprolib.lane.pose_env`), so BC and DAgger
are written here, small and explicit, and follow its conventions where R2 says nothing (DAgger's round 0
is pure expert, beta ramps down linearly, the same policy is trained further every round).

Policy units (the action rescaling shared by every agent)
---------------------------------------------------------
SB3's Gaussian policies start with a standard deviation of 1 (``log_std_init = 0``) while the env's
action box is tiny (``ACTION_HIGH = (0.015, 0.03, 0.5)`` normalised units): nearly every sampled action
would be clipped to a corner of the box. Every agent (PPO, A2C, BC, DAgger) therefore acts in **policy
units** ``u in [-1, 1]^3`` through :class:`ScaledActionVecEnv`: the env receives
``clip(u, -1, 1) * ACTION_HIGH`` (:func:`to_env_units`); expert labels go the other way,
``clip(a / ACTION_HIGH, -1, 1)`` (:func:`to_policy_units`, the same clipping as the env's own). The env
itself (:mod:`reprolib.lane.pose_env`) is unchanged: this is an affine map in front of it, identical for
all agents, so their episode rewards are directly comparable.

Policies
--------
:func:`make_policy` builds the network of SB3 PPO's ``MlpPolicy`` (an
:class:`~stable_baselines3.common.policies.ActorCriticPolicy` with SB3's defaults: flatten, two tanh layers
of 64 for the actor and for the critic, orthogonal init, ``log_std_init = 0``) on the env's observation
space and the policy-unit action box. BC trains the **actor mean** (features -> ``mlp_extractor``'s policy
net -> ``action_net``, :func:`actor_mean`, which is the deterministic action of SB3's
``predict(deterministic=True)`` before its clipping) by mean squared error in policy units; the critic and
``log_std`` are left untouched. A BC policy is thus the same object as ``PPO.policy`` and is scored by
the same evaluation code (:func:`policy_actions`).

Experts (R2 section 5.1; :data:`EXPERTS`)
----------------------------------------
- ``"simulator"`` (R2's "WeBots data expert"; PyBullet stands in for Webots): the recorded
  (observation, normalised delta) pairs, i.e. :meth:`~reprolib.lane.pose_env.LanePoseEnv.expert_action`'s
  labels along the recorded trajectories (:func:`simulator_demonstrations`: every robot of every given
  run, every ``stride``-th step ``t >= n_history - 1`` with a next step; the observation is the recorded
  poses ``t - n_history + 1 .. t``, the label the recorded delta ``pose[t + 1] - pose[t]``, theta wrapped).
- ``"rl"``: rollouts of a trained policy (R2: the PPO agent): its observations and its deterministic
  actions (:func:`policy_demonstrations`, episodes from seeded start points of the given runs).
- ``"hybrid"``: the union of both (:func:`expert_demonstrations` concatenates them).

DAgger (R2 section 5.2; :func:`dagger`)
---------------------------------------
Round ``i = 0 .. rounds - 1``: run ``episodes_per_round`` episodes (one per env of a
:class:`~reprolib.lane.pose_env.LanePoseVecEnv`, seeded start points) where at every step each env
independently takes the expert's action with probability ``beta_i`` and the current policy's
deterministic action otherwise (``beta_i`` linear from ``beta_start`` to ``beta_end``,
:func:`beta_schedule`; round 0 with ``beta_start = 1`` is the expert alone); every visited observation
is labelled with the **corrective action** ``clip((x_sim(t+1) - x_pred(t)) / POSE_SPAN)``, theta wrapped:
exactly :meth:`~reprolib.lane.pose_env.LanePoseVecEnv.expert_actions` (the action that puts the agent's
*current* pose onto the next recorded pose; it is the recorded delta while the agent is on the recorded
pose), which is reused, clipped to the action box. All rounds' data are aggregated and the same policy is
trained further (``bc.epochs`` epochs over the whole aggregate per round: R2's "building on the
experiences of its predecessor"). An episode ends where the env ends it (leaving the lane or
``episode_length`` steps), so the aggregate has exactly the sum over rounds of the steps taken.

Seeds: policy init and minibatch order use ``seed`` (:func:`~reprolib.common.torch_training.seeded_torch`,
``numpy.random.default_rng``); rollouts seed their env and their mixture coins from
``SeedSequence([seed, round])``. The same seed gives the same weights (one torch thread).
"""
from __future__ import annotations

import contextlib
import dataclasses
import math
import time
import warnings
import weakref
from collections.abc import Callable, Mapping

import gymnasium as gym
import numpy as np
import pandas as pd
import torch
from stable_baselines3.common.policies import ActorCriticPolicy, BaseModel
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper

from ..common.torch_training import (
    check_finite_loss,
    check_finite_weights,
    seeded_torch,
)
from .pose_env import (
    ACTION_HIGH,
    EPISODE_LENGTH,
    N_HISTORY,
    POSE_SPAN,
    LanePoseVecEnv,
    PoseScenarios,
    normalise_poses,
)
from .pose_reward import RewardParams
from .track import wrap_angle

EXPERTS = ("simulator", "rl", "hybrid")
#: the action box every agent acts in (policy units); the env gets ``u * ACTION_HIGH``
POLICY_ACTION_SPACE = gym.spaces.Box(-1.0, 1.0, (3,), dtype=np.float32)
SOURCES = ("simulator", "rl", "dagger")
DEFAULT_REWARD = RewardParams()       # the env's default reward parameters


def _stream(seed: int, *stream: int) -> int:
    return int(np.random.SeedSequence([int(seed), *map(int, stream)]).generate_state(1)[0])


def check_expert(expert: str) -> str:
    """``expert`` if it is one of :data:`EXPERTS`, else ValueError naming the allowed ones."""
    if expert not in EXPERTS:
        raise ValueError(f"unknown expert {expert!r}; allowed: {', '.join(repr(e) for e in EXPERTS)}")
    return expert


# -- policy units -------------------------------------------------------------------------------------
def to_policy_units(action) -> np.ndarray:
    """Normalised env actions ``(..., 3)`` to policy units: ``clip(a / ACTION_HIGH, -1, 1)``."""
    return np.clip(np.asarray(action, dtype=np.float64) / ACTION_HIGH, -1.0, 1.0)


def to_env_units(u) -> np.ndarray:
    """Policy units ``(..., 3)`` to normalised env actions: ``clip(u, -1, 1) * ACTION_HIGH``."""
    return np.clip(np.asarray(u, dtype=np.float64), -1.0, 1.0) * ACTION_HIGH


class ScaledActionVecEnv(VecEnvWrapper):
    """A :class:`~reprolib.lane.pose_env.LanePoseVecEnv` acting in policy units ``[-1, 1]^3`` (module
    docstring): actions are clipped to ``[-1, 1]`` and multiplied by ``ACTION_HIGH``; observations,
    rewards, dones and infos pass through unchanged. :meth:`expert_actions` returns the env's expert
    (corrective) actions in policy units."""

    def __init__(self, venv: VecEnv):
        super().__init__(venv, action_space=POLICY_ACTION_SPACE)

    def step_async(self, actions) -> None:
        a = np.asarray(actions, dtype=np.float64)
        if a.shape != (self.num_envs, 3) or not np.all(np.isfinite(a)):
            raise ValueError(f"actions must be finite policy units of shape ({self.num_envs}, 3), got {actions!r}")
        self.venv.step_async(to_env_units(a))

    def step_wait(self):
        return self.venv.step_wait()

    def reset(self):
        return self.venv.reset()

    def expert_actions(self) -> np.ndarray:
        """``(n_envs, 3)``: :meth:`LanePoseVecEnv.expert_actions` in policy units (clipped)."""
        return to_policy_units(self.unwrapped.expert_actions())


def scaled_vec_env(data: PoseScenarios, n_envs: int, n_history: int = N_HISTORY,
                   episode_length: int = EPISODE_LENGTH, reward_params: RewardParams = DEFAULT_REWARD
                   ) -> ScaledActionVecEnv:
    """``ScaledActionVecEnv(LanePoseVecEnv(...))``: the env every agent trains and is scored on."""
    return ScaledActionVecEnv(LanePoseVecEnv(data, n_envs, n_history, episode_length, reward_params))


# -- the policy network -------------------------------------------------------------------------------
def make_policy(observation_space: gym.spaces.Box, seed: int = 0, lr: float = 3e-4, **policy_kwargs) -> ActorCriticPolicy:
    """SB3 PPO's ``MlpPolicy`` (an ``ActorCriticPolicy`` with SB3's defaults) for ``observation_space`` and
    :data:`POLICY_ACTION_SPACE`, its weights initialised under ``seed`` (CPU, float32). ``lr`` only sets the
    policy's own optimiser (unused by :func:`train_bc`, which has its own Adam on the actor)."""
    with seeded_torch(int(seed), None):
        return ActorCriticPolicy(observation_space, POLICY_ACTION_SPACE, lambda _: lr, **policy_kwargs)


def actor_mean(policy: ActorCriticPolicy, obs: torch.Tensor) -> torch.Tensor:
    """The Gaussian's mean (policy units, unclipped) for a batch of observations: exactly the action of
    ``policy.predict(obs, deterministic=True)`` before SB3 clips it to the action box."""
    features = BaseModel.extract_features(policy, obs, policy.pi_features_extractor)
    return policy.action_net(policy.mlp_extractor.forward_actor(features))


@contextlib.contextmanager
def evaluating(policy: ActorCriticPolicy):
    """Scope: ``policy`` in evaluation mode under ``torch.no_grad`` (its training mode restored on exit), so a
    loop of :func:`mean_actions` pays the mode switch once, not per call."""
    was_training = policy.training
    policy.set_training_mode(False)
    try:
        with torch.no_grad():
            yield policy
    finally:
        policy.set_training_mode(was_training)


def mean_actions(policy: ActorCriticPolicy, obs, actor: Callable | None = None) -> np.ndarray:
    """:func:`policy_actions` without the mode switch: call it inside :func:`evaluating` (same values).
    ``actor``: a :func:`compiled_actor` of ``policy`` (None: :func:`actor_mean`, eager)."""
    obs_t = torch.as_tensor(np.asarray(obs), dtype=torch.float32, device=policy.device)
    mean = actor_mean(policy, obs_t) if actor is None else actor(obs_t)
    return np.clip(mean.cpu().numpy().astype(np.float64), -1.0, 1.0)


class _ActorMean(torch.nn.Module):
    def __init__(self, policy: ActorCriticPolicy):
        super().__init__()
        self.policy = policy

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return actor_mean(self.policy, obs)


_COMPILED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()   # policy -> {(shape, weights): frozen or None}


def compiled_actor(policy: ActorCriticPolicy, example_obs) -> Callable[[torch.Tensor], torch.Tensor]:
    """:func:`actor_mean` of ``policy`` (in evaluation mode, under ``no_grad``) as a traced and frozen TorchScript
    module, for a loop that calls it on batches shaped like ``example_obs``: the same kernels without Python's
    per-module dispatch (about 2x faster for SB3's 64 x 64 MLP on 20 observations here). It is used only if it
    reproduces the eager :func:`actor_mean` bit for bit on ``example_obs``; otherwise the eager function is returned.
    Tracing and freezing take ~30 ms, so the result is kept per policy and batch shape while the policy's weights
    are unchanged (their tensors' version counters, which every in-place update such as an optimiser step bumps).
    Hand-written on purpose: SB3 has no compiled inference path; this is torch.jit's trace + freeze, checked.
    torch 2.13 marks torch.jit deprecated in favour of ``torch.compile``, whose fused kernels are not bit-identical
    to the eager ones (the closed-loop results would change); where torch.jit is gone, the eager actor is used."""
    example_obs = torch.as_tensor(np.asarray(example_obs), dtype=torch.float32, device=policy.device)
    key = (tuple(example_obs.shape), tuple((p.data_ptr(), p._version) for p in policy.parameters()))
    cached = _COMPILED.setdefault(policy, {})
    if key not in cached:
        cached.clear()                                  # keep one: the weights or the batch shape changed
        cached[key] = _frozen_actor(policy, example_obs)
    frozen = cached[key]                                # None: the eager actor (no reference to policy kept)
    return frozen if frozen is not None else (lambda obs: actor_mean(policy, obs))


def _frozen_actor(policy: ActorCriticPolicy, example_obs: torch.Tensor):
    """The traced + frozen :func:`actor_mean` if it reproduces the eager one on ``example_obs`` exactly, else None."""
    eager = actor_mean(policy, example_obs)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            frozen = torch.jit.freeze(torch.jit.trace(_ActorMean(policy).eval(), example_obs, check_trace=False))
        same = torch.equal(frozen(example_obs), eager)
    except (AttributeError, RuntimeError, TypeError):   # no torch.jit, or an untraceable custom policy: stay eager
        same = False
    return frozen if same else None


def policy_actions(policy: ActorCriticPolicy, obs) -> np.ndarray:
    """Deterministic actions in policy units ``(n, 3)`` (float64, clipped to ``[-1, 1]``) for observations
    ``(n, n_history, 3)``: the network called directly on the whole batch (no ``predict``)."""
    with evaluating(policy):
        return mean_actions(policy, obs)


# -- demonstrations -----------------------------------------------------------------------------------
@dataclasses.dataclass
class Demonstrations:
    """Observation / action pairs: ``obs (n, n_history, 3)`` normalised poses, ``actions (n, 3)`` in policy
    units (``[-1, 1]``), ``source (n,)`` an index into :data:`SOURCES` (where each pair comes from)."""

    obs: np.ndarray
    actions: np.ndarray
    source: np.ndarray

    def __post_init__(self):
        self.obs = np.ascontiguousarray(self.obs, dtype=np.float32)
        self.actions = np.ascontiguousarray(self.actions, dtype=np.float32)
        self.source = np.asarray(self.source, dtype=np.int8)
        n = len(self.obs)
        if self.obs.ndim != 3 or self.obs.shape[2] != 3:
            raise ValueError(f"obs must be (n, n_history, 3), got shape {self.obs.shape}")
        if self.actions.shape != (n, 3) or self.source.shape != (n,):
            raise ValueError(f"actions must be ({n}, 3) and source ({n},), got {self.actions.shape}, {self.source.shape}")
        if not (np.all(np.isfinite(self.obs)) and np.all(np.isfinite(self.actions))):
            raise ValueError("demonstrations hold non-finite observations or actions")
        if n and np.abs(self.actions).max() > 1.0:
            raise ValueError("demonstration actions must be policy units in [-1, 1] (use to_policy_units)")

    def __len__(self) -> int:
        return len(self.obs)

    @staticmethod
    def concatenate(parts) -> Demonstrations:
        parts = list(parts)
        if not parts:
            raise ValueError("nothing to concatenate")
        return Demonstrations(np.concatenate([p.obs for p in parts]), np.concatenate([p.actions for p in parts]),
                              np.concatenate([p.source for p in parts]))

    def counts(self) -> dict:
        """``{source name: pairs}`` of the sources present."""
        return {SOURCES[int(s)]: int(n) for s, n in zip(*np.unique(self.source, return_counts=True))}


def simulator_demonstrations(data: PoseScenarios, n_history: int = N_HISTORY, stride: int = 1) -> Demonstrations:
    """The ``"simulator"`` expert: every robot of every run of ``data``, steps ``t = n_history - 1, ... ,
    T - 2`` (every ``stride``-th): the recorded poses ``t - n_history + 1 .. t`` normalised, and the
    recorded delta ``pose[t + 1] - pose[t]`` (theta wrapped) over ``POSE_SPAN`` in policy units, which is
    :meth:`LanePoseEnv.expert_action` along the recorded trajectory."""
    if not (isinstance(stride, (int, np.integer)) and stride >= 1):
        raise ValueError(f"stride must be an int >= 1, got {stride!r}")
    obs, act = [], []
    for j, (off, T) in enumerate(zip(data.offset, data.n_steps)):
        p = data.poses[off:off + T]
        t = np.arange(n_history - 1, T - 1, int(stride))
        if not len(t):
            continue
        win = np.lib.stride_tricks.sliding_window_view(p, (n_history, 3))[:, 0]     # (T - k + 1, k, 3)
        obs.append(normalise_poses(win[t - n_history + 1]))
        d = p[t + 1] - p[t]
        d[:, 2] = wrap_angle(d[:, 2])
        act.append(to_policy_units(d / POSE_SPAN))
    if not obs:
        raise ValueError(f"no run of {data.labels} has more than n_history = {n_history} steps")
    obs, act = np.concatenate(obs), np.concatenate(act)
    return Demonstrations(obs, act, np.full(len(obs), SOURCES.index("simulator")))


@dataclasses.dataclass
class Rollouts:
    """What :func:`rollouts` collected: the demonstrations, per-episode ``episodes`` (``env, scenario, robot,
    start, reward, steps, full_length``) and the steps taken."""

    demos: Demonstrations
    episodes: pd.DataFrame

    @property
    def steps(self) -> int:
        return len(self.demos)


def rollouts(data: PoseScenarios, n_episodes: int, act: Callable[[np.ndarray, ScaledActionVecEnv], np.ndarray],
             label: Callable[[np.ndarray, np.ndarray, ScaledActionVecEnv], np.ndarray], seed: int, source: str,
             n_history: int = N_HISTORY, episode_length: int = EPISODE_LENGTH,
             reward_params: RewardParams = DEFAULT_REWARD, options: list[dict] | None = None) -> Rollouts:
    """Run ``n_episodes`` episodes at once (one per env, start points from ``seed`` or fixed by ``options``,
    a list of reset options per episode), until each has ended once; ``act(obs, env)`` gives the actions
    taken (policy units), ``label(obs, actions, env)`` the recorded labels (policy units), both ``(n_envs, 3)``.
    Only steps of episodes still running are recorded (an ended env is auto-reset by the VecEnv and ignored)."""
    if not (isinstance(n_episodes, (int, np.integer)) and n_episodes >= 1):
        raise ValueError(f"n_episodes must be an int >= 1, got {n_episodes!r}")
    if options is not None and len(options) != n_episodes:
        raise ValueError(f"got {len(options)} reset options for {n_episodes} episodes")
    env = scaled_vec_env(data, int(n_episodes), n_history, episode_length, reward_params)
    env.seed(int(seed))
    if options is not None:
        env.set_options([dict(o) for o in options])
    obs = env.reset()
    starts = [dict(i) for i in env.unwrapped.reset_infos]
    active = np.ones(n_episodes, dtype=bool)
    reward = np.zeros(n_episodes)
    steps = np.zeros(n_episodes, dtype=np.int64)
    full = np.zeros(n_episodes, dtype=bool)
    o_parts, a_parts = [], []
    while active.any():
        actions = np.asarray(act(obs, env), dtype=np.float64)
        labels = np.asarray(label(obs, actions, env), dtype=np.float64)
        o_parts.append(obs[active].copy())
        a_parts.append(labels[active])
        obs, r, dones, infos = env.step(actions)
        reward[active] += r[active]
        steps[active] += 1
        for i in np.flatnonzero(dones & active):
            full[i] = bool(infos[i]["TimeLimit.truncated"])
        active &= ~dones
    demos = Demonstrations(np.concatenate(o_parts), np.concatenate(a_parts),
                           np.full(int(steps.sum()), SOURCES.index(source)))
    episodes = pd.DataFrame({"env": np.arange(n_episodes), "scenario": [s["scenario"] for s in starts],
                             "robot": [s["robot"] for s in starts], "start": [s["start"] for s in starts],
                             "reward": reward, "steps": steps, "full_length": full})
    return Rollouts(demos, episodes)


def policy_demonstrations(policy: ActorCriticPolicy, data: PoseScenarios, n_episodes: int, seed: int,
                          n_history: int = N_HISTORY, episode_length: int = EPISODE_LENGTH,
                          reward_params: RewardParams = DEFAULT_REWARD) -> Rollouts:
    """The ``"rl"`` expert: ``n_episodes`` rollouts of ``policy``'s deterministic actions on ``data``
    (start points from ``seed``), its observations and those actions (policy units)."""
    def act(obs, env):
        return policy_actions(policy, obs)

    return rollouts(data, n_episodes, act, lambda obs, a, env: a, seed, "rl", n_history, episode_length, reward_params)


def expert_demonstrations(expert: str, data: PoseScenarios, n_history: int = N_HISTORY, stride: int = 1,
                          rl_policy: ActorCriticPolicy | None = None, rl_episodes: int = 0, seed: int = 0,
                          episode_length: int = EPISODE_LENGTH,
                          reward_params: RewardParams = DEFAULT_REWARD) -> Demonstrations:
    """The demonstrations of one of :data:`EXPERTS` on ``data``: ``"simulator"``
    (:func:`simulator_demonstrations` with ``stride``), ``"rl"`` (:func:`policy_demonstrations` of
    ``rl_policy``, ``rl_episodes`` episodes from ``seed``) or ``"hybrid"`` (both, concatenated)."""
    check_expert(expert)
    parts = []
    if expert in ("simulator", "hybrid"):
        parts.append(simulator_demonstrations(data, n_history, stride))
    if expert in ("rl", "hybrid"):
        if rl_policy is None or rl_episodes < 1:
            raise ValueError(f"expert {expert!r} needs rl_policy (a trained PPO policy) and rl_episodes >= 1")
        parts.append(policy_demonstrations(rl_policy, data, rl_episodes, seed, n_history, episode_length,
                                           reward_params).demos)
    return Demonstrations.concatenate(parts)


# -- behaviour cloning --------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class BCConfig:
    """Adam on the actor mean, MSE in policy units: ``epochs`` passes over the data in shuffled minibatches."""

    epochs: int = 10
    batch_size: int = 256
    lr: float = 1e-3

    def __post_init__(self):
        for name in ("epochs", "batch_size"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1):
                raise ValueError(f"BCConfig.{name} must be an int >= 1, got {v!r}")
        if not (isinstance(self.lr, (int, float)) and math.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"BCConfig.lr must be a finite number > 0, got {self.lr!r}")


@dataclasses.dataclass
class BCRecord:
    """Mean minibatch loss per epoch, Adam steps and wall seconds of one :func:`train_bc` call."""

    losses: list
    steps: int
    seconds: float


def actor_parameters(policy: ActorCriticPolicy) -> list:
    """The parameters BC trains: actor features (none for SB3's flatten), actor MLP and ``action_net``."""
    params = [*policy.pi_features_extractor.parameters(), *policy.mlp_extractor.policy_net.parameters(),
              *policy.action_net.parameters()]
    return list({id(p): p for p in params}.values())


def train_bc(policy: ActorCriticPolicy, demos: Demonstrations, config: BCConfig = BCConfig(), seed: int = 0,
             label: str = "BC", num_threads: int | None = 1, optimizer: torch.optim.Optimizer | None = None,
             first_epoch: int = 1) -> BCRecord:
    """Train ``policy``'s actor mean on ``demos`` by MSE (in place; module docstring). Minibatch order from
    ``numpy.random.default_rng(seed)``, torch under ``seeded_torch(seed, num_threads)``. A non-finite loss
    raises :class:`~reprolib.common.torch_training.TrainingDiverged` naming the epoch and step (epochs count
    from ``first_epoch``, so DAgger's rounds name their epoch within the whole run); ``optimizer`` continues
    an earlier call's Adam (default: a fresh Adam on :func:`actor_parameters`)."""
    if not isinstance(policy, ActorCriticPolicy):
        raise TypeError(f"policy must be an SB3 ActorCriticPolicy (make_policy), got {type(policy).__name__}")
    if len(demos) == 0:
        raise ValueError("no demonstrations to train on")
    want = policy.observation_space.shape
    if demos.obs.shape[1:] != want:
        raise ValueError(f"demonstration observations {demos.obs.shape[1:]} do not match the policy's {want}")
    rng = np.random.default_rng(seed)
    obs = torch.from_numpy(demos.obs)
    target = torch.from_numpy(demos.actions)
    opt = optimizer or torch.optim.Adam(actor_parameters(policy), lr=config.lr)
    losses, steps = [], 0
    t0 = time.perf_counter()
    policy.set_training_mode(True)
    with seeded_torch(int(seed), num_threads):
        for epoch in range(first_epoch, first_epoch + config.epochs):
            order = torch.from_numpy(rng.permutation(len(demos)))
            total = 0.0
            for k, start in enumerate(range(0, len(demos), config.batch_size), 1):
                idx = order[start:start + config.batch_size]
                loss = torch.mean((actor_mean(policy, obs[idx]) - target[idx]) ** 2)
                value = float(loss.detach())
                check_finite_loss(value, label, epoch, k, config.lr)
                opt.zero_grad()
                loss.backward()
                opt.step()
                total += value * len(idx)
                steps += 1
            losses.append(total / len(demos))
    policy.set_training_mode(False)
    check_finite_weights(policy, label, first_epoch + config.epochs - 1, config.lr)
    return BCRecord(losses, steps, time.perf_counter() - t0)


def bc_loss(policy: ActorCriticPolicy, demos: Demonstrations) -> float:
    """Mean squared error of :func:`actor_mean` against ``demos.actions`` (policy units)."""
    with torch.no_grad():
        return float(torch.mean((actor_mean(policy, torch.from_numpy(demos.obs)) - torch.from_numpy(demos.actions)) ** 2))


# -- DAgger -------------------------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class DAggerConfig:
    """``rounds`` rounds of ``episodes_per_round`` episodes; beta linear from ``beta_start`` to ``beta_end``;
    ``bc`` the training after every round (``bc.epochs`` epochs over the whole aggregate)."""

    rounds: int = 10
    episodes_per_round: int = 20
    beta_start: float = 1.0
    beta_end: float = 0.0
    bc: BCConfig = BCConfig()

    def __post_init__(self):
        for name in ("rounds", "episodes_per_round"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1):
                raise ValueError(f"DAggerConfig.{name} must be an int >= 1, got {v!r}")
        for name in ("beta_start", "beta_end"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                raise ValueError(f"DAggerConfig.{name} must be in [0, 1], got {v!r}")


def beta_schedule(rounds: int, beta_start: float = 1.0, beta_end: float = 0.0) -> np.ndarray:
    """``beta_i`` of rounds ``0 .. rounds - 1``: linear from ``beta_start`` to ``beta_end`` (one round:
    ``beta_start``)."""
    if rounds == 1:
        return np.array([float(beta_start)])
    return np.linspace(float(beta_start), float(beta_end), int(rounds))


@dataclasses.dataclass
class DAggerResult:
    """The trained ``policy``, the aggregated ``dataset``, one row per round in ``rounds`` (``round, beta,
    steps, aggregated, episodes, episode_reward_mean, full_length_share, loss``), the training records
    per round and the wall seconds (rollouts and training)."""

    policy: ActorCriticPolicy
    dataset: Demonstrations
    rounds: pd.DataFrame
    records: list
    seconds: float


def dagger(data: PoseScenarios, config: DAggerConfig = DAggerConfig(), seed: int = 0, n_history: int = N_HISTORY,
           episode_length: int = EPISODE_LENGTH, reward_params: RewardParams = DEFAULT_REWARD,
           policy: ActorCriticPolicy | None = None, num_threads: int | None = 1, label: str = "DAgger") -> DAggerResult:
    """DAgger on the runs of ``data`` (module docstring): returns the trained policy (``policy``, trained in
    place, or a fresh :func:`make_policy` under ``seed``) and the aggregate. The expert is the corrective
    label of :meth:`LanePoseVecEnv.expert_actions` (clipped, policy units)."""
    t0 = time.perf_counter()
    betas = beta_schedule(config.rounds, config.beta_start, config.beta_end)
    probe = LanePoseVecEnv(data, 1, n_history, episode_length, reward_params)
    policy = policy if policy is not None else make_policy(probe.observation_space, seed)
    opt = torch.optim.Adam(actor_parameters(policy), lr=config.bc.lr)
    parts, rows, records = [], [], []
    for i, beta in enumerate(betas):
        rs = _stream(seed, i)
        coins = np.random.default_rng(rs)

        def act(obs, env, beta=beta, coins=coins):
            expert = env.expert_actions()
            if beta >= 1.0:
                return expert
            mine = policy_actions(policy, obs)
            take = coins.random(len(obs)) < beta
            return np.where(take[:, None], expert, mine)

        roll = rollouts(data, config.episodes_per_round, act, lambda obs, a, env: env.expert_actions(), rs,
                        "dagger", n_history, episode_length, reward_params)
        parts.append(roll.demos)
        aggregate = Demonstrations.concatenate(parts)
        rec = train_bc(policy, aggregate, config.bc, seed=_stream(seed, i, 1), label=f"{label} round {i}",
                       num_threads=num_threads, optimizer=opt, first_epoch=i * config.bc.epochs + 1)
        records.append(rec)
        rows.append({"round": i, "beta": float(beta), "steps": roll.steps, "aggregated": len(aggregate),
                     "episodes": len(roll.episodes), "episode_reward_mean": float(roll.episodes["reward"].mean()),
                     "full_length_share": float(roll.episodes["full_length"].mean()), "loss": rec.losses[-1]})
    return DAggerResult(policy, Demonstrations.concatenate(parts), pd.DataFrame(rows), records,
                        time.perf_counter() - t0)


def save_policy(policy: ActorCriticPolicy, path) -> None:
    """``policy.save(path)`` (SB3's format: constructor data and state dict; :func:`load_policy` reads it)."""
    policy.save(str(path))


def load_policy(path) -> ActorCriticPolicy:
    """An ``ActorCriticPolicy`` saved by :func:`save_policy`, on the CPU, in evaluation mode."""
    policy = ActorCriticPolicy.load(str(path), device="cpu")
    policy.set_training_mode(False)
    return policy


def describe(demos: Demonstrations) -> Mapping[str, int]:
    """``{"pairs": n, <source>: n ...}``."""
    return {"pairs": len(demos), **demos.counts()}
