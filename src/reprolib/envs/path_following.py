"""Path following of report R3 (sections 4.5, 4.10, 4.11): observation, reward, and the Mariner env.

The episode logic (path, start draw, observation history, reward bookkeeping) lives in
:class:`PathFollowingEnv`, shared by :class:`MarinerPathEnv` and the car's
:class:`reprolib.envs.car.CarPathEnv` (``reprolib/CarPath-v0``, plain SI units, 0.1 s step); each
vehicle supplies only its dynamics, pose and ``info`` entries.

Observation (section 4.11), in *network units*
----------------------------------------------
``[e, e_dot, alpha, alpha_dot]`` (float64): cross-track error ``e`` (left of the path positive, see
:func:`reprolib.paths.cross_track_error`), heading error ``alpha = psi - path tangent`` in [-pi, pi),
and their rates, taken as finite differences over the control step (zero at reset). For the ship the
path is the car's scaled x200 and the control step 100x longer (section 4.3), so the ship's
observation is expressed in the car's units: lengths divided by ``e_scale = 200`` (the report's
"cross-track error scaled down by 200 before the network") and times by ``time_scale = 100``, i.e.
``e_dot = (delta e / e_scale) / (dt / time_scale)``, ``alpha_dot = delta alpha / (dt / time_scale)``.
At the 10 s step a ship rate then reads like the car's at its 0.1 s step (7.7 m/s x 100/200 =
3.9 "car m/s" vs the car's 3.5 m/s). Both scales are parameters (1 and 1 give plain SI rates).

Reward (section 4.5, eq. 33/34)
-------------------------------
``r = G(e) + p``: ``G`` is, while ``-90 deg < alpha < 90 deg`` (else 0),

- ``"gaussian"``: ``amplitude * exp(-e^2 / (2 width^2))`` -- amplitude 2 (section 5), ``width`` (sigma)
  1.0 in network units (1 m for the car, 200 m for the ship). Figure 15 (not in our copy) showed two
  Gaussians; the narrower one of section 5.2 is ``width=0.5``.
- ``"uniform"``: ``amplitude`` where ``|e| <= width``, else 0 (Figure 15's uniform variant).

``e`` here is the network-unit ``e``. The steering-rate penalty ``p = -beta |a_t - a_{t-1}|`` acts on
the normalised command ``a`` in [-1, 1] per control step (eq. 34's ``a_dot`` as a per-step
difference; ``a_{-1} = 0``), and applies whatever ``alpha``. Eq. 34 writes a rate, ``a_dot``, without
units; ``penalty_per="second"`` reads it per second, ``p = -beta |a_t - a_{t-1}| / dt`` with ``dt``
the vehicle's control step in seconds (10x the per-step penalty for the car at 0.1 s, 1/10 of it for
the Mariner at 10 s). The default ``"step"`` is the reading of our primary runs. Since ``p <= 0`` an episode's reward is at
most ``amplitude * episode_steps`` (600 by default), exposed as ``max_episode_reward``; with
``normalize_reward=True`` each step's reward is divided by it (so an episode scores at most 1, as the
report's training curves).

Environment ``reprolib/MarinerPath-v0``
--------------------------------------
- Vehicle: :mod:`reprolib.envs.mariner` (MSS Mariner), control step ``dt`` (10 s; 1 s for section
  5.2's second experiment), forward Euler with 0.1 s sub-steps.
- Path: ``"straight"`` or ``"curved"`` of :mod:`reprolib.paths`, scaled x``path_scale`` (200).
- Action: ``Box(-1, 1, (1,), float64)``, the commanded rudder ``ui = a * 40 deg`` (clipped to the box);
  positive turns the ship left (towards positive e).
- Start (section 4.10): at the path start, offset sideways by U(-100, 100) m (0-100 m to either side),
  heading U(-45, 45) deg relative to the tangent, sailing at U0, rudder amidships; drawn from
  ``reset(seed=...)``. ``options={"offset": m, "heading": rad}`` fixes either.
- End: never terminated; truncated after ``episode_steps = 300`` steps (also the registered TimeLimit).
- ``info``: ``e`` (m, unscaled), ``alpha``, ``index`` (closest path sample), ``ui`` and ``rudder``
  (commanded and actual rudder, rad, both in the command's sign), ``state`` (MSS 7-state), ``G``, ``p``.

Step timing (Table 2 of the report)
-----------------------------------
Every env keeps ``phase_seconds``, the cumulative wall-clock of its ``step`` calls split into
``"action"`` (turning the command into actuator inputs: scaling, servo and drive-motor commands),
``"simulation"`` (integrating the dynamics: ``stepSimulation`` / the Euler sub-steps) and ``"sensors"``
(reading the pose back and computing e, alpha, the observation and the reward). The A3C worker turns
their per-episode differences into the per-step columns of its records. V-REP's split (blocking remote
API calls for action and sensors) has no exact counterpart in an in-process simulator; this is ours.
"""
from __future__ import annotations

import math
import time

import gymnasium as gym
import numpy as np

from reprolib import paths as P
from reprolib.envs import mariner
from reprolib.envs.registry import register

REWARDS = ("gaussian", "uniform")
PENALTY_READINGS = ("step", "second")   # eq. 34's a_dot per control step, or per second (divided by dt)
AMPLITUDE = 2.0
GAUSSIAN_WIDTH = 1.0
ALPHA_LIMIT = math.pi / 2
EPISODE_STEPS = 300
RUDDER_MAX = math.radians(mariner.DELTA_MAX_DEG)
PHASES = ("action", "simulation", "sensors")


def path_reward(e, alpha, kind: str = "gaussian", width: float = GAUSSIAN_WIDTH, amplitude: float = AMPLITUDE):
    """Section 4.5's ``G(e)`` (network-unit ``e``), zero unless ``-90 deg < alpha < 90 deg`` (vectorised)."""
    if kind not in REWARDS:
        raise ValueError(f"unknown reward {kind!r}; allowed: {', '.join(REWARDS)}")
    if not width > 0:
        raise ValueError(f"width must be > 0, got {width}")
    e = np.asarray(e, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    if kind == "gaussian":
        g = amplitude * np.exp(-(e ** 2) / (2 * width ** 2))
    else:
        g = np.where(np.abs(e) <= width, amplitude, 0.0)
    return np.where(np.abs(alpha) < ALPHA_LIMIT, g, 0.0)


def steering_penalty(a, a_prev, beta: float):
    """Eq. 34: ``p = -beta |a - a_prev|`` for normalised commands ``a`` (vectorised)."""
    if beta < 0:
        raise ValueError(f"beta must be >= 0, got {beta}")
    return -beta * np.abs(np.asarray(a, dtype=float) - np.asarray(a_prev, dtype=float))


def observation(e, e_prev, alpha, alpha_prev, dt: float, e_scale: float = 1.0, time_scale: float = 1.0):
    """``[e, e_dot, alpha, alpha_dot]`` in network units (``(..., 4)``) from the errors at two control steps."""
    if not (dt > 0 and e_scale > 0 and time_scale > 0):
        raise ValueError(f"dt, e_scale, time_scale must be > 0, got {dt}, {e_scale}, {time_scale}")
    e = np.asarray(e, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    tau = dt / time_scale
    e_dot = (e - np.asarray(e_prev, dtype=float)) / e_scale / tau
    alpha_dot = P.wrap_angle(alpha - np.asarray(alpha_prev, dtype=float)) / tau
    return np.stack(np.broadcast_arrays(e / e_scale, e_dot, alpha, alpha_dot), axis=-1)


def start_pose(path: P.Path, offset: float, heading_offset: float):
    """``(x, y, psi)`` at ``path``'s start, ``offset`` m to the left (negative: right), heading tangent + offset."""
    th = float(path.heading[0])
    x0, y0 = path.points[0] + offset * np.array([-math.sin(th), math.cos(th)])
    return x0, y0, th + heading_offset


def start_state(path: P.Path, offset: float, heading_offset: float):
    """MSS state at ``path``'s start, ``offset`` m to the left (negative: right), heading tangent + offset."""
    return mariner.initial_state(*start_pose(path, offset, heading_offset))


class PathFollowingEnv(gym.Env):
    """What the path-following envs share: path, reward, start draw, observation history, bookkeeping.

    A vehicle subclass calls :meth:`_setup` from its ``__init__`` and implements ``_place(x, y, psi)``
    (put the vehicle at a start pose), ``_advance(a)`` (one control step under the normalised command
    ``a``), ``_pose() -> (xy, psi)`` and ``_vehicle_info() -> dict`` (its entries of ``info``, between
    ``index`` and ``G``). Spaces, reward, start and end are as in the module docstring; ``options`` of
    ``reset`` may fix ``"offset"`` (m) and ``"heading"`` (rad).
    """

    metadata = {"render_modes": []}

    def _setup(self, path, path_scale: float, reward: str, beta: float, width: float, amplitude: float,
               e_scale: float, time_scale: float, start_offset: float, start_heading_deg: float,
               episode_steps: int, normalize_reward: bool, penalty_per: str = "step"):
        if isinstance(path, P.Path):
            self.path = P.scaled(path, path_scale) if path_scale != 1.0 else path
            self.path_kind = "custom"
        else:
            if path not in P.PATH_KINDS:
                raise ValueError(f"unknown path kind {path!r}; allowed: {', '.join(P.PATH_KINDS)}")
            self.path = P.make_path(path, path_scale)
            self.path_kind = path
        if reward not in REWARDS:
            raise ValueError(f"unknown reward {reward!r}; allowed: {', '.join(REWARDS)}")
        if penalty_per not in PENALTY_READINGS:
            raise ValueError(f"unknown penalty_per {penalty_per!r}; allowed: {', '.join(PENALTY_READINGS)}")
        self.penalty_per = penalty_per
        if beta < 0 or not width > 0 or not amplitude > 0:
            raise ValueError(f"need beta >= 0, width > 0, amplitude > 0; got {beta}, {width}, {amplitude}")
        if start_offset < 0 or not 0 <= start_heading_deg < 90:
            raise ValueError(f"need start_offset >= 0 and 0 <= start_heading_deg < 90; got {start_offset}, "
                             f"{start_heading_deg}")
        if int(episode_steps) < 1:
            raise ValueError(f"episode_steps must be >= 1, got {episode_steps}")
        if not (e_scale > 0 and time_scale > 0):
            raise ValueError(f"e_scale and time_scale must be > 0, got {e_scale}, {time_scale}")
        self.reward_kind, self.beta, self.width, self.amplitude = reward, float(beta), float(width), float(amplitude)
        self.e_scale, self.time_scale = float(e_scale), float(time_scale)
        self.start_offset, self.start_heading = float(start_offset), math.radians(start_heading_deg)
        self.episode_steps, self.normalize_reward = int(episode_steps), bool(normalize_reward)
        self._reward_divisor = self.amplitude * self.episode_steps if self.normalize_reward else 1.0
        self.max_episode_reward = self.amplitude * self.episode_steps / self._reward_divisor
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float64)
        high = np.array([np.inf, np.inf, np.pi, np.inf])
        self.observation_space = gym.spaces.Box(-high, high, dtype=np.float64)
        self._t = None
        self.phase_seconds = dict.fromkeys(PHASES, 0.0)   # cumulative step() time per phase (see above)
        self.simulation_seconds = 0.0                      # a vehicle adds its integration time here

    # vehicle hooks
    dt: float

    def _place(self, x, y, psi):
        raise NotImplementedError

    def _advance(self, a: float):
        raise NotImplementedError

    def _pose(self):
        raise NotImplementedError

    def _vehicle_info(self) -> dict:
        return {}

    # shared logic
    def _errors(self, hint):
        xy, psi = self._pose()
        e, idx = P.cross_track_error(self.path, xy, hint_index=hint)
        return float(e), int(idx), float(P.heading_error(self.path, idx, psi))

    def _info(self, G=0.0, p=0.0):
        return {"e": self._e, "alpha": self._alpha, "index": self._index, **self._vehicle_info(),
                "G": float(G), "p": float(p)}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = options or {}
        offset = self.np_random.uniform(-self.start_offset, self.start_offset)
        heading = self.np_random.uniform(-self.start_heading, self.start_heading)
        offset = float(options.get("offset", offset))
        heading = float(options.get("heading", heading))
        self._place(*start_pose(self.path, offset, heading))
        self._e, self._index, self._alpha = self._errors(0)
        self._a_prev, self._t = 0.0, 0
        obs = observation(self._e, self._e, self._alpha, self._alpha, self.dt, self.e_scale, self.time_scale)
        return obs, self._info()

    def step(self, action):
        if self._t is None:
            raise RuntimeError("call reset() before step()")
        t0, sim0 = time.perf_counter(), self.simulation_seconds
        a = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        self._advance(a)
        t1 = time.perf_counter()
        e_prev, alpha_prev = self._e, self._alpha
        self._e, self._index, self._alpha = self._errors(self._index)
        obs = observation(self._e, e_prev, self._alpha, alpha_prev, self.dt, self.e_scale, self.time_scale)
        G = float(path_reward(self._e / self.e_scale, self._alpha, self.reward_kind, self.width, self.amplitude))
        p = float(steering_penalty(a, self._a_prev, self.beta))
        if self.penalty_per == "second":
            p /= self.dt
        self._a_prev = a
        self._t += 1
        reward = (G + p) / self._reward_divisor
        info = self._info(G, p)
        simulation = self.simulation_seconds - sim0
        self.phase_seconds["simulation"] += simulation
        self.phase_seconds["action"] += (t1 - t0) - simulation
        self.phase_seconds["sensors"] += time.perf_counter() - t1
        return obs, reward, False, self._t >= self.episode_steps, info


class MarinerPathEnv(PathFollowingEnv):
    """The Mariner following a path; see the module docstring for spaces, reward, start, end."""

    def __init__(self, path="straight", dt: float = 10.0, reward: str = "gaussian", beta: float = 0.0,
                 width: float = GAUSSIAN_WIDTH, amplitude: float = AMPLITUDE, path_scale: float = P.SHIP_SCALE,
                 e_scale: float = P.SHIP_SCALE, time_scale: float = 100.0, start_offset: float = 100.0,
                 start_heading_deg: float = 45.0, episode_steps: int = EPISODE_STEPS,
                 normalize_reward: bool = False, substep: float = 0.1, penalty_per: str = "step"):
        self._setup(path, path_scale, reward, beta, width, amplitude, e_scale, time_scale, start_offset,
                    start_heading_deg, episode_steps, normalize_reward, penalty_per)
        self.params = mariner.MarinerParams(dt=dt, substep=substep)
        self.state = None

    @property
    def dt(self) -> float:
        return self.params.dt

    def _place(self, x, y, psi):
        self.state = mariner.initial_state(x, y, psi)

    def _advance(self, a):
        ui = a * RUDDER_MAX
        t0 = time.perf_counter()
        self.state = mariner.step(self.state, ui, self.params)
        self.simulation_seconds += time.perf_counter() - t0

    def _pose(self):
        return self.state[3:5], self.state[5]

    def _vehicle_info(self):
        return {"ui": self._a_prev * RUDDER_MAX, "rudder": float(mariner.rudder_command_frame(self.state[6])),
                "state": self.state.copy()}


register("reprolib/MarinerPath-v0", f"{__name__}:MarinerPathEnv", max_episode_steps=EPISODE_STEPS)
