"""The pose-generator environment of report R2 chapter 4: an agent replays one robot of a recorded run.

R2 sections 4.1 and 4.4 (Figure 4.1): the agent is a *pose generator* for one robot. From the robot's
recent poses it outputs a normalised pose change; its pose becomes ``pose + denormalised action``; the
rewards (:mod:`reprolib.lane.pose_reward`, section 4.3) compare that pose with the one recorded at the
same step (``x_sim``). It trains on recorded runs of our simulator (``reprolib.lane/1`` files, e.g.
``data/r2/lane_runs/scenario_*.npz`` of stage r2_10; :mod:`reprolib.lane.dataset`): no live PyBullet and
no learned surrogate. The other robots of the run only shape the recorded trajectory (the agent sees its
own poses only, as R2's observation).

Normalisation (**defined here**: :mod:`reprolib.lane.dataset` has the generic :func:`minmax_scale`, and
stage r2_10 fits bounds on its training split, but neither uses Table 2.1's)
--------------------------------------------------------------------------------------------------
Min-max with R2 Table 2.1's bounds (:data:`POSE_LO`, :data:`POSE_HI`): x in [-2.119, 2.369] m, y in
[-1.1267, 1.13] m, theta in [-pi, pi) rad, so ``x_n = (x + 2.119) / 4.488``, ``y_n = (y + 1.1267) / 2.2567``,
``theta_n = (theta + pi) / (2 pi)`` (:func:`normalise_poses`; stage r2_10's training bounds differ from
Table 2.1's by < 2 mm).

Environment ``reprolib/LanePose-v0`` (:class:`LanePoseEnv`)
----------------------------------------------------------
- Observation: the robot's last ``n_history`` poses (default 5; R2 gives no number, 5 is its rewards'
  window), oldest first, normalised: ``Box((n_history, 3), float64)``. Normalised x, y lie in [0, 1] on
  Table 2.1's box; the space allows [-0.25, 1.25] because recorded runs may reach a little beyond it
  (ours by 2 mm) and the agent's pose may be up to ``w / 2`` plus one step off the recorded one when the
  episode ends; theta_n in [0, 1]. Theta_n jumps between 1 and 0 where a robot crosses ``theta = -pi``
  (the upper straight; R2's representation, kept: :mod:`reprolib.lane.windows` uses cos/sin instead).
- Action: ``Box(-high, high, (3,), float32)``, ``high = (0.015, 0.03, 0.5)`` (section 4.1), the change
  ``(dx, dy, dtheta)`` in **normalised units** (our reading: the 1 : 2 ratio of the dx and dy bounds is
  the inverse of the ratio of Table 2.1's x and y ranges, 4.488 / 2.2567 = 1.99, so both bound the same
  0.067 m per step; that is 5.3 times the largest recorded step, 0.0127 m). Denormalised:
  ``dx = 4.488 a_0`` m, ``dy = 2.2567 a_1`` m, ``dtheta = 2 pi a_2`` rad (up to +-pi per step, against
  0.053 rad recorded). A finite action outside the box is clipped to it; a wrongly shaped or non-finite
  one raises ValueError.
- Dynamics: ``pose <- pose + denormalised action``, theta wrapped to ``[-pi, pi)``.
- Start: ``reset(seed=...)`` draws uniformly one (scenario, robot, start step ``t0``) among all valid
  ones of the given scenarios; the agent's history is the recorded poses ``t0 - n_history + 1 .. t0``
  (and ``t0 - 5 .. t0`` for the 5-step rewards, which thus compare recorded with recorded before the
  episode began), so ``t0 >= max(n_history, 6) - 1`` and ``t0 + episode_length`` must be a recorded step.
  ``options={"scenario": i, "robot": j, "start": t0}`` fixes any of them (i indexes the ``scenarios``
  given); other names raise ValueError.
- Reward: the mean of the six terms of section 4.3 (:func:`~reprolib.lane.pose_reward.step_terms`) for
  the pose after the step, ``RewardParams`` (``reward_params``), lane width ``w`` from the run's track,
  the track tangent at the predicted position, ``total_length = episode_length``.
- End: **terminated** when term 1 is -1 (the predicted position is ``w / 2`` = 0.1 m or more from the
  recorded one: the robot has left the recorded robot's lane); that step's reward counts.
  **Truncated** after ``episode_length`` steps (default 288; also the registered TimeLimit). *Inference*:
  R2 never states its episode length; 288 is the denominator of its scores (section 5.1: the recorded
  expert scores 288/288, section 5.3: 80/288 ...), and the step reward is at most 1, so an episode is 288
  steps (9.2 s). Replaying the recorded poses scores
  :func:`~reprolib.lane.pose_reward.expert_replay_score` (272.9 with the default parameters), below 288
  because term 5 is below 1 before the end.
- ``info``: ``scenario``, ``robot``, ``start``, ``step`` (steps done), and after a step ``pose``
  (m, m, rad), ``x_sim`` (the recorded pose), ``deviation_m`` and ``reward_terms`` (name -> value).
- Stepping after the episode ended raises RuntimeError (call ``reset``).
- :meth:`LanePoseEnv.expert_action`: the normalised action that puts the pose onto the next recorded one
  (the recorded delta while on it: the WeBots-data expert of section 5.1, and DAgger's labeller).

:class:`LanePoseVecEnv` is the same environment for ``n_envs`` robots at once (one NumPy step for all,
an SB3 :class:`~stable_baselines3.common.vec_env.VecEnv` with SB3's auto-reset): env ``i`` seeded with
``s`` steps exactly as ``LanePoseEnv`` reset with seed ``s`` and then reset without one after every
episode. :class:`PoseScenarios` holds the validated runs and can be shared by many envs.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import gymnasium as gym
import numba
import numpy as np
from gymnasium.utils import seeding
from stable_baselines3.common.vec_env import VecEnv

from reprolib.envs.registry import register

from .dataset import _check, load_run, minmax_scale
from .pose_reward import TERMS, WINDOW, RewardParams, step_reward, step_terms
from .track import TABLE_2_1_X, TABLE_2_1_Y, Track, wrap_angle, wrap_scalar

POSE_LO = np.array([TABLE_2_1_X[0], TABLE_2_1_Y[0], -math.pi])     # m, m, rad (R2 Table 2.1)
POSE_HI = np.array([TABLE_2_1_X[1], TABLE_2_1_Y[1], math.pi])
POSE_SPAN = POSE_HI - POSE_LO                                      # 4.488 m, 2.2567 m, 2 pi rad
ACTION_HIGH = np.array([0.015, 0.03, 0.5])                         # normalised (R2 section 4.1)
ACTION_ALLOWED = ("3 finite normalised pose changes (dx, dy, dtheta), clipped to "
                  "[-0.015, 0.015] x [-0.03, 0.03] x [-0.5, 0.5]")
EPISODE_LENGTH = 288          # steps (inference, module docstring)
N_HISTORY = 5                 # poses in the observation
OBS_LOW = np.array([-0.25, -0.25, 0.0])
OBS_HIGH = np.array([1.25, 1.25, 1.0])
RESET_OPTIONS = ("scenario", "robot", "start")


def normalise_poses(poses):
    """Poses ``(..., 3)`` (m, m, rad) to Table 2.1's normalised units (theta wrapped first)."""
    p = np.array(poses, dtype=np.float64)
    p[..., 2] = wrap_angle(p[..., 2])
    return minmax_scale(p, POSE_LO, POSE_HI)[0]


# Compiled because a policy's closed loop makes one such update per step and NumPy's ~15 small array ops cost
# more than the policy network itself (issue "R2 part 2": 100x the simulator); no library has this update.
@numba.njit(cache=True)
def advance_poses(mean, pose, window, new_pose):  # pragma: no cover (compiled; tests compare it with NumPy)
    """One closed-loop step from a policy's mean outputs, in place, bit for bit the NumPy composition
    ``pose <- pose + denormalise_action(clip(mean, -1, 1) * ACTION_HIGH)`` (theta wrapped), the normalised
    observation window ``(M, k, 3)`` shifted by one with ``normalise_poses(pose)`` appended, and ``new_pose (M, 3)``
    the new pose. ``mean (M, 3)`` (policy units, any float dtype), ``pose (M, 3)`` (m, m, rad)."""
    M, k = window.shape[0], window.shape[1]
    for m in range(M):
        for c in range(3):
            u = min(max(np.float64(mean[m, c]), -1.0), 1.0)
            p = pose[m, c] + u * ACTION_HIGH[c] * POSE_SPAN[c]
            if c == 2:
                p = wrap_scalar(p)
            pose[m, c] = new_pose[m, c] = p
            for j in range(k - 1):
                window[m, j, c] = window[m, j + 1, c]
            if c == 2:                       # normalise_poses wraps theta again (a no-op but for round-off)
                p = wrap_scalar(p)
            window[m, k - 1, c] = (p - POSE_LO[c]) / POSE_SPAN[c]


def denormalise_action(action):
    """Normalised pose changes ``(..., 3)`` to m, m, rad (``action * POSE_SPAN``)."""
    return np.asarray(action, dtype=np.float64) * POSE_SPAN


def _is_int(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def _check_actions(action, shape) -> np.ndarray:
    """``action`` as finite float64 of ``shape``, clipped to the action box; else ValueError."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action must be {ACTION_ALLOWED}, shape {shape}; got {action!r}") from None
    if a.shape != shape:
        raise ValueError(f"action must be {ACTION_ALLOWED}, shape {shape}; got shape {a.shape}: {action!r}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite ({ACTION_ALLOWED}); got {action!r}")
    return np.clip(a, -ACTION_HIGH, ACTION_HIGH)


def _reward_params(value) -> RewardParams:
    if isinstance(value, RewardParams):
        return value
    if isinstance(value, Mapping):
        allowed = [f.name for f in RewardParams.__dataclass_fields__.values()]
        unknown = sorted(set(value) - set(allowed))
        if unknown:
            raise ValueError(f"unknown reward parameter(s) {unknown}; allowed: {', '.join(allowed)}")
        return RewardParams(**value)
    raise ValueError(f"reward_params must be a RewardParams or a mapping of its fields, got {value!r}")


class PoseScenarios:
    """Recorded runs for the pose envs, validated with :mod:`reprolib.lane.dataset`'s schema check.

    ``scenarios``: paths of ``reprolib.lane/1`` files (read with :func:`~reprolib.lane.dataset.load_run`)
    and/or runs already loaded (mappings as ``load_run`` returns them, checked again), all on one track.
    Every robot of every run is one trajectory; :attr:`poses` holds them all, robot after robot, run
    after run (``(sum T_i N_i, 3)``, m, m, rad), trajectory ``j`` starting at ``offset[j]``.
    """

    def __init__(self, scenarios):
        if isinstance(scenarios, (str, Path, Mapping)):
            scenarios = [scenarios]
        try:
            scenarios = list(scenarios)
        except TypeError:
            raise ValueError(f"scenarios must be a sequence of run files or loaded runs, got {scenarios!r}") from None
        if not scenarios:
            raise ValueError("scenarios is empty; pass reprolib.lane/1 run files (e.g. data/r2/lane_runs/"
                             "scenario_000.npz) or runs loaded with reprolib.lane.dataset.load_run")
        runs, labels = [], []
        for i, sc in enumerate(scenarios):
            if isinstance(sc, (str, Path)):
                runs.append(load_run(sc))
                labels.append(str(sc))
            elif isinstance(sc, Mapping):
                label = f"scenarios[{i}]" + (f" ({sc['path']})" if "path" in sc else "")
                arrays = {k: v for k, v in sc.items() if k != "path"}
                if "state_names" in arrays:
                    arrays["state_names"] = np.asarray(list(arrays["state_names"]), dtype=str)
                arrays = {k: (np.asarray(v) if not isinstance(v, np.ndarray) else v) for k, v in arrays.items()}
                _check(arrays, label)
                runs.append(arrays)
                labels.append(label)
            else:
                raise ValueError(f"scenarios[{i}] must be a path of a reprolib.lane/1 .npz file or a loaded run "
                                 f"(a mapping), got {type(sc).__name__}: {sc!r}")
        track0 = np.asarray(runs[0]["track"], dtype=float)
        for label, run in zip(labels, runs):
            if not np.array_equal(np.asarray(run["track"], dtype=float), track0):
                raise ValueError(f"{label}: track {list(run['track'])} differs from {labels[0]}'s {list(track0)}; "
                                 "the pose envs need one track")
        self.track = Track(half_length=track0[0], radius=track0[1], n_lanes=int(track0[2]),
                           lane_width=track0[3], cx=track0[4], cy=track0[5])
        self.labels = labels
        # a recorded pose may be at most `margin` (normalised) inside the observation bounds: the agent's
        # pose is within w/2 of it before a step, and one action and one recorded step further after it
        parts, n_steps, scen, robot = [], [], [], []
        for i, (label, run) in enumerate(zip(labels, runs)):
            poses = np.stack([np.asarray(run[k], dtype=np.float64) for k in ("x", "y", "theta")], axis=-1)
            step = np.abs(np.diff(poses[..., :2], axis=0)).max(initial=0.0, axis=(0, 1))
            margin = (0.5 * self.track.lane_width + ACTION_HIGH[:2] * POSE_SPAN[:2] + step) / POSE_SPAN[:2]
            lo, hi = OBS_LOW[:2] + margin, OBS_HIGH[:2] - margin
            norm = minmax_scale(poses[..., :2], POSE_LO[:2], POSE_HI[:2])[0]
            for c, name in enumerate("xy"):
                if norm[..., c].size and (norm[..., c].min() < lo[c] or norm[..., c].max() > hi[c]):
                    allowed = POSE_LO[c] + POSE_SPAN[c] * np.array([lo[c], hi[c]])
                    raise ValueError(f"{label}: recorded {name} spans [{poses[..., c].min():.4f}, "
                                     f"{poses[..., c].max():.4f}] m; allowed: within [{allowed[0]:.4f}, "
                                     f"{allowed[1]:.4f}] m (Table 2.1's box widened to the observation bounds)")
            poses[..., 2] = wrap_angle(poses[..., 2])
            T, N = poses.shape[:2]
            parts.append(poses.transpose(1, 0, 2).reshape(-1, 3))
            n_steps += [T] * N
            scen += [i] * N
            robot += list(range(N))
        self.poses = np.ascontiguousarray(np.concatenate(parts))
        self.n_steps = np.asarray(n_steps, dtype=np.int64)               # (J,) steps of trajectory j
        self.scenario = np.asarray(scen, dtype=np.int64)                 # (J,) its run
        self.robot = np.asarray(robot, dtype=np.int64)                   # (J,) its robot
        self.offset = np.concatenate([[0], np.cumsum(self.n_steps)[:-1]]).astype(np.int64)
        self.n_robots = [int(np.asarray(r["x"]).shape[1]) for r in runs]

    @property
    def n_scenarios(self) -> int:
        return len(self.labels)

    def __len__(self) -> int:
        return self.n_scenarios


class _Episodes:
    """The state of ``n`` episodes and their batched step (shared by both envs)."""

    def __init__(self, data: PoseScenarios, n: int, n_history: int, episode_length: int, params: RewardParams):
        self.data, self.n, self.k, self.L, self.params = data, n, n_history, episode_length, params
        self.H = max(n_history, WINDOW + 1)                 # poses kept: observation and 5-step rewards
        self.n_starts = np.maximum(data.n_steps - self.L - self.H + 1, 0)   # valid t0 per trajectory
        short = [label for i, label in enumerate(data.labels) if not np.any(self.n_starts[data.scenario == i])]
        if short:
            raise ValueError(f"scenario(s) {short} have fewer than episode_length + max(n_history, {WINDOW + 1}) = "
                             f"{self.L + self.H} steps (steps recorded: "
                             f"{sorted({int(t) for t in data.n_steps})}); allowed: runs at least that long")
        self.traj = np.zeros(n, dtype=np.int64)
        self.t0 = np.zeros(n, dtype=np.int64)
        self.steps = np.zeros(n, dtype=np.int64)
        self.pred = np.zeros((n, self.H, 3))
        self.ended = np.ones(n, dtype=bool)

    def draw(self, rng: np.random.Generator, options: Mapping | None) -> tuple[int, int]:
        """One ``(trajectory, t0)``, uniform over the valid ones that match ``options``."""
        options = {} if options is None else dict(options)
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset options {unknown}; allowed: {', '.join(RESET_OPTIONS)}")
        d = self.data
        ok = np.ones(len(d.n_steps), dtype=bool)
        if "scenario" in options:
            v = options["scenario"]
            if not (_is_int(v) and 0 <= v < d.n_scenarios):
                raise ValueError(f"reset option scenario = {v!r}; allowed: an int in 0..{d.n_scenarios - 1}")
            ok &= d.scenario == v
        if "robot" in options:
            v = options["robot"]
            n_rob = max(d.n_robots[i] for i in (np.unique(d.scenario[ok])))
            if not (_is_int(v) and 0 <= v < n_rob):
                raise ValueError(f"reset option robot = {v!r}; allowed: an int in 0..{n_rob - 1}")
            ok &= d.robot == v
        counts = np.where(ok, self.n_starts, 0)
        if "start" in options:
            v = options["start"]
            last = int((d.n_steps[ok] - 1 - self.L).max()) if ok.any() else -1
            if not (_is_int(v) and self.H - 1 <= v <= last):
                raise ValueError(f"reset option start = {v!r}; allowed: an int in {self.H - 1}..{last} "
                                 f"(max(n_history, {WINDOW + 1}) - 1 .. steps - 1 - episode_length)")
            counts = np.where(ok & (d.n_steps - 1 - self.L >= v), 1, 0)
        cum = np.cumsum(counts)
        if cum[-1] == 0:
            raise ValueError(f"no episode matches reset options {options}; allowed: scenario, robot and start "
                             "of a recorded robot with episode_length steps after start")
        u = int(rng.integers(cum[-1]))
        j = int(np.searchsorted(cum, u, side="right"))
        t0 = int(options["start"]) if "start" in options else self.H - 1 + u - int(cum[j] - counts[j])
        return j, t0

    def start(self, rows, draws) -> None:
        rows = np.asarray(rows, dtype=np.int64)
        traj = np.array([j for j, _ in draws], dtype=np.int64)
        t0 = np.array([t for _, t in draws], dtype=np.int64)
        self.traj[rows], self.t0[rows], self.steps[rows], self.ended[rows] = traj, t0, 0, False
        idx = self.data.offset[traj][:, None] + t0[:, None] + np.arange(-self.H + 1, 1)
        self.pred[rows] = self.data.poses[idx]

    def obs(self, rows=slice(None)) -> np.ndarray:
        return normalise_poses(self.pred[rows, -self.k:])

    def info(self, i: int) -> dict:
        d, j = self.data, self.traj[i]
        return {"scenario": int(d.scenario[j]), "robot": int(d.robot[j]), "start": int(self.t0[i]),
                "step": int(self.steps[i])}

    def expert_actions(self) -> np.ndarray:
        """``(n, 3)`` normalised actions that move each current pose onto the next recorded one."""
        if np.any(self.ended):
            raise RuntimeError("an episode has ended (or was never started): call reset() first")
        nxt = self.data.poses[self.data.offset[self.traj] + self.t0 + self.steps + 1]
        d = nxt - self.pred[:, -1]
        d[:, 2] = wrap_angle(d[:, 2])
        return d / POSE_SPAN

    def step(self, action: np.ndarray):
        """One step of every episode with (validated, clipped) ``action (n, 3)``."""
        if np.any(self.ended):
            raise RuntimeError("an episode has ended (or was never started): call reset() before step()")
        new = self.pred[:, -1] + denormalise_action(action)
        new[:, 2] = wrap_angle(new[:, 2])
        self.pred[:, :-1] = self.pred[:, 1:]
        self.pred[:, -1] = new
        self.steps += 1
        now = self.data.offset[self.traj] + self.t0 + self.steps
        sim = self.data.poses[now[:, None] + np.arange(-WINDOW, 1)]            # (n, W + 1, 3)
        s, _ = self.data.track.frenet(new[:, 0], new[:, 1])
        terms = step_terms(self.pred[:, -WINDOW - 1:], sim, self.data.track.heading(s), self.steps, self.L,
                           self.data.track.lane_width, self.params)
        terminated = terms[:, 0] < 0
        truncated = self.steps >= self.L
        self.ended = terminated | truncated
        return self.obs(), step_reward(terms), terminated, truncated, terms, sim[:, -1]


def _spaces(n_history: int):
    obs = gym.spaces.Box(np.tile(OBS_LOW, (n_history, 1)), np.tile(OBS_HIGH, (n_history, 1)), dtype=np.float64)
    act = gym.spaces.Box(-ACTION_HIGH.astype(np.float32), ACTION_HIGH.astype(np.float32), dtype=np.float32)
    return obs, act


def _check_sizes(n_history, episode_length):
    for name, v in (("n_history", n_history), ("episode_length", episode_length)):
        if not (_is_int(v) and v >= 1):
            raise ValueError(f"{name} must be an int >= 1, got {v!r}")


def _data(scenarios) -> PoseScenarios:
    return scenarios if isinstance(scenarios, PoseScenarios) else PoseScenarios(scenarios)


class LanePoseEnv(gym.Env):
    """One robot's pose generator over recorded runs; see the module docstring for spaces, reward, start, end."""

    metadata = {"render_modes": []}

    def __init__(self, scenarios, n_history: int = N_HISTORY, episode_length: int = EPISODE_LENGTH,
                 reward_params: RewardParams | Mapping = RewardParams()):
        _check_sizes(n_history, episode_length)
        self.data = _data(scenarios)
        self.reward_params = _reward_params(reward_params)
        self.n_history, self.episode_length = int(n_history), int(episode_length)
        self._ep = _Episodes(self.data, 1, self.n_history, self.episode_length, self.reward_params)
        self.observation_space, self.action_space = _spaces(self.n_history)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._ep.start([0], [self._ep.draw(self.np_random, options)])
        return self._ep.obs()[0], self._ep.info(0)

    def step(self, action):
        a = _check_actions(action, (3,))
        obs, reward, terminated, truncated, terms, sim = self._ep.step(a[None])
        info = self._ep.info(0)
        pose = self._ep.pred[0, -1].copy()
        info.update(pose=pose, x_sim=sim[0].copy(), deviation_m=float(np.hypot(*(pose[:2] - sim[0, :2]))),
                    reward_terms=dict(zip(TERMS, map(float, terms[0]))))
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), info

    def expert_action(self) -> np.ndarray:
        """The normalised action that moves the current pose onto the next recorded one (the recorded
        delta when the pose is on the recorded one; float64, maybe outside the action box)."""
        return self._ep.expert_actions()[0]


class LanePoseVecEnv(VecEnv):
    """``n_envs`` :class:`LanePoseEnv` episodes stepped at once (an SB3 VecEnv with auto-reset).

    ``seed(s)`` seeds env ``i`` with ``s + i`` at the next :meth:`reset` (SB3's rule); an env without a
    seed draws a fresh one the first time. After an episode ends, the env resets from its own generator
    (as ``LanePoseEnv.reset()`` without a seed) and ``infos[i]`` carries ``terminal_observation`` and
    ``TimeLimit.truncated``; every info also has ``reward_terms`` (6 values, :data:`TERMS` order) and
    ``deviation_m``. Rewards are float64. :attr:`last_terms` holds the last step's terms ``(n_envs, 6)``.
    """

    def __init__(self, scenarios, n_envs: int, n_history: int = N_HISTORY, episode_length: int = EPISODE_LENGTH,
                 reward_params: RewardParams | Mapping = RewardParams()):
        if not (_is_int(n_envs) and n_envs >= 1):
            raise ValueError(f"n_envs must be an int >= 1, got {n_envs!r}")
        _check_sizes(n_history, episode_length)
        self.data = _data(scenarios)
        self.reward_params = _reward_params(reward_params)
        self.n_history, self.episode_length = int(n_history), int(episode_length)
        self._ep = _Episodes(self.data, int(n_envs), self.n_history, self.episode_length, self.reward_params)
        self._rngs: list[np.random.Generator | None] = [None] * int(n_envs)
        self._actions = None
        self.render_mode = None
        self.last_terms = np.zeros((int(n_envs), len(TERMS)))
        super().__init__(int(n_envs), *_spaces(self.n_history))

    def _reset_env(self, i: int, seed=None, options=None) -> None:
        if seed is not None or self._rngs[i] is None:
            self._rngs[i], _ = seeding.np_random(seed)
        self._ep.start([i], [self._ep.draw(self._rngs[i], options)])
        self.reset_infos[i] = self._ep.info(i)

    def reset(self) -> np.ndarray:
        for i in range(self.num_envs):
            self._reset_env(i, self._seeds[i], self._options[i] or None)
        self._reset_seeds()
        self._reset_options()
        return self._ep.obs()

    def step_async(self, actions) -> None:
        self._actions = _check_actions(actions, (self.num_envs, 3))

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("call step_async() before step_wait()")
        actions, self._actions = self._actions, None
        obs, reward, terminated, truncated, terms, sim = self._ep.step(actions)
        self.last_terms = terms
        dev = np.hypot(*(self._ep.pred[:, -1, :2] - sim[:, :2]).T)
        infos = [{"reward_terms": terms[i], "deviation_m": float(dev[i]),
                  "TimeLimit.truncated": bool(truncated[i] and not terminated[i])} for i in range(self.num_envs)]
        dones = terminated | truncated
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = obs[i].copy()
            self._reset_env(int(i))
            obs[i] = self._ep.obs(slice(i, i + 1))[0]
        return obs, reward, dones, infos

    def expert_actions(self) -> np.ndarray:
        """``(n_envs, 3)``: :meth:`LanePoseEnv.expert_action` of every env."""
        return self._ep.expert_actions()

    def close(self) -> None:
        pass

    def _indices(self, indices) -> list[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self, attr_name) for _ in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        raise NotImplementedError(f"LanePoseVecEnv has no sub-environments to call {method_name!r} on")

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._indices(indices)]


register("reprolib/LanePose-v0", f"{__name__}:LanePoseEnv", max_episode_steps=EPISODE_LENGTH)
