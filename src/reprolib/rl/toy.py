"""A tiny 1-D tracking task. It exists for the A3C tests and examples only; no report uses it.

``reprolib/Tracking1D-v0`` (registered here, not in :mod:`reprolib.envs`, so the reports' env list stays
the reports' own). A3C starts its workers with the ``spawn`` method, so every env a worker builds must be
importable by id from a fresh interpreter: that is why this env lives in the package and not in a test
file. Importing this module (as :mod:`reprolib.rl.a3c` does) registers it.

- State: a target ``g ~ U(-start_range, start_range)`` drawn at reset and a position ``x`` starting at 0.
- Observation: ``[g - x]`` (float64, shape (1,)).
- Action: ``Box(-1, 1, (1,), float64)`` (clipped); ``x += step_size * a``.
- Reward: ``exp(-(g - x)^2 / (2 width^2))`` after the move, so an episode scores at most
  ``episode_steps``, exposed as ``max_episode_reward``. A trained A3C policy scores about 0.95 of the maximum,
  a uniformly random policy about 0.27.
- End: never terminated; truncated after ``episode_steps`` (default 30) steps.
- Faults, for testing error handling: ``fault="raise"`` raises ``RuntimeError``, ``"nan"`` returns a NaN
  reward, ``"exit"`` ends the process at once (``os._exit(3)``, no Python clean-up, like a kill), each at the
  env instance's ``fault_step``-th step counted over its whole life (all episodes).
"""
from __future__ import annotations

import math
import os

import gymnasium as gym
import numpy as np

ENV_ID = "reprolib/Tracking1D-v0"
FAULTS = (None, "raise", "nan", "exit")


class Tracking1DEnv(gym.Env):
    """Move a point onto a target on a line; see the module docstring."""

    metadata = {"render_modes": []}

    def __init__(self, episode_steps: int = 30, step_size: float = 0.25, width: float = 0.25,
                 start_range: float = 1.0, fault: str | None = None, fault_step: int = 1):
        if fault not in FAULTS:
            raise ValueError(f"unknown fault {fault!r}; allowed: {', '.join(map(repr, FAULTS))}")
        if int(episode_steps) < 1 or int(fault_step) < 1:
            raise ValueError(f"episode_steps and fault_step must be >= 1, got {episode_steps}, {fault_step}")
        if not (step_size > 0 and width > 0 and start_range >= 0):
            raise ValueError(f"need step_size > 0, width > 0, start_range >= 0; got {step_size}, {width}, "
                             f"{start_range}")
        self.episode_steps, self.step_size, self.width = int(episode_steps), float(step_size), float(width)
        self.start_range, self.fault, self.fault_step = float(start_range), fault, int(fault_step)
        self.max_episode_reward = float(self.episode_steps)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float64)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(1,), dtype=np.float64)
        self._lifetime_steps = 0
        self._error = None

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._error = float(self.np_random.uniform(-self.start_range, self.start_range))
        self._t = 0
        return np.array([self._error]), {"error": self._error}

    def step(self, action):
        if self._error is None:
            raise RuntimeError("call reset() before step()")
        self._lifetime_steps += 1
        if self.fault is not None and self._lifetime_steps == self.fault_step:
            if self.fault == "raise":
                raise RuntimeError(f"Tracking1DEnv: injected fault at step {self._lifetime_steps}")
            if self.fault == "exit":
                os._exit(3)
        a = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], -1.0, 1.0))
        self._error -= self.step_size * a
        reward = math.exp(-self._error ** 2 / (2 * self.width ** 2))
        if self.fault == "nan" and self._lifetime_steps == self.fault_step:
            reward = float("nan")
        self._t += 1
        return np.array([self._error]), reward, False, self._t >= self.episode_steps, {"error": self._error}


if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="reprolib.rl.toy:Tracking1DEnv")
