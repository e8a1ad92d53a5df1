"""Cartpole of report R1 (section 5.1.1): eq. 14 dynamics, eq. 15/16 linearisation, a gymnasium env.

Conventions
-----------
State ``s = [x, x_dot, theta, theta_dot]`` in m, m/s, rad, rad/s; ``theta = 0`` is the pole upright.
The pole is a point mass ``m`` on a massless rod of length ``L`` (eq. 11/12), at
``(x - L sin theta, L cos theta)``: a positive force ``u`` (N, on the cart, along +x) makes
``theta`` grow (B[3] = +1/(M L) in eq. 16). With R1's defaults (M = 1 kg, m = 0.1 kg, L = 1 m)
this is not gym's CartPole (half-length 0.5 m, distributed mass).

Eq. 14 as printed has ``L (M + m) - m cos^2 theta`` as the theta_ddot denominator; the Lagrangian
gives ``L (M + m - m cos^2 theta)`` -- identical at R1's L = 1 m, and the form used here (the tests
derive eq. 14 independently with sympy). Eq. 11's cross-term sign is inconsistent with eq. 14-16;
we follow eq. 14-16.

Time stepping: the force is held constant over ``tau`` (zero-order hold, as in the ZOH analysis of
Figure 4) and the state is advanced by one classic Runge-Kutta 4 step (``integrator="rk4"``) or by
explicit Euler (``"euler"``, as gym's cartpole does).

Environment ``reprolib/CartPole-v0``
-----------------------------------
- Action: ``Box(-force_limit, force_limit, (1,), float64)``, the force in N (clipped to the box).
- Observation: the state, ``Box(4,)`` float64.
- Start: every state component ~ U(-init_scale, init_scale) (default 0.05, as gym).
- Reward: ``"survival"`` gives +1 per step (R1's "default cartpole reward"); ``"lqr_cost"`` gives
  ``-(s'Qs + u'Ru)`` with R1's Q = diag(.5, .05, 1, .05), R = 1 (eq. 17 summed over steps).
- End: terminated when ``|theta| > 24 deg`` or ``|x| > 9.6 m`` (R1's thresholds); truncated after
  250 steps by the registered TimeLimit.
"""
from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np

from .registry import register

INTEGRATORS = ("rk4", "euler")
REWARDS = ("survival", "lqr_cost")
THETA_LIMIT_RAD = np.deg2rad(24.0)
X_LIMIT_M = 9.6
Q_LQR = np.diag([0.5, 0.05, 1.0, 0.05])
R_LQR = np.array([[1.0]])


@dataclasses.dataclass(frozen=True)
class CartPoleParams:
    """Physical parameters (SI units) and the control step of R1's cartpole."""

    M: float = 1.0      # cart mass, kg
    m: float = 0.1      # pole point mass, kg
    L: float = 1.0      # pivot to pole mass, m
    g: float = 9.8      # gravity, m/s^2
    tau: float = 0.02   # control step, s
    integrator: str = "rk4"

    def __post_init__(self):
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {self.integrator!r}; allowed: {', '.join(INTEGRATORS)}")
        for name in ("M", "m", "L", "g", "tau"):
            if not getattr(self, name) > 0:
                raise ValueError(f"CartPoleParams.{name} must be > 0, got {getattr(self, name)}")


def derivatives(state, force, params: CartPoleParams = CartPoleParams()):
    """Eq. 14: ``ds/dt`` for states ``(..., 4)`` and forces broadcastable to ``(...)``."""
    state = np.asarray(state, dtype=float)
    u = np.asarray(force, dtype=float)
    x_dot, theta, theta_dot = state[..., 1], state[..., 2], state[..., 3]
    M, m, L, g = params.M, params.m, params.L, params.g
    sin, cos = np.sin(theta), np.cos(theta)
    den = M + m - m * cos**2
    x_ddot = (-m * L * sin * theta_dot**2 + u + m * g * cos * sin) / den
    theta_ddot = (-m * L * cos * sin * theta_dot**2 + u * cos + (m + M) * g * sin) / (L * den)
    return np.stack(np.broadcast_arrays(x_dot, x_ddot, theta_dot, theta_ddot), axis=-1)


def dynamics(state, force, params: CartPoleParams = CartPoleParams()):
    """The state one control step ``tau`` later, with ``force`` held constant (pure, vectorised)."""
    state = np.asarray(state, dtype=float)
    h = params.tau
    k1 = derivatives(state, force, params)
    if params.integrator == "euler":
        return state + h * k1
    k2 = derivatives(state + 0.5 * h * k1, force, params)
    k3 = derivatives(state + 0.5 * h * k2, force, params)
    k4 = derivatives(state + h * k3, force, params)
    return state + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)


def linearize(params: CartPoleParams = CartPoleParams()):
    """Eq. 15/16: ``(A, B)`` of ``ds/dt = A s + B u`` about the upright equilibrium (shapes 4x4, 4x1)."""
    M, m, L, g = params.M, params.m, params.L, params.g
    A = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, m * g / M, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, 0.0, (m + M) * g / (M * L), 0.0],
    ])
    B = np.array([[0.0], [1.0 / M], [0.0], [1.0 / (M * L)]])
    return A, B


def lqr_cost(state, force, Q=Q_LQR, R=R_LQR):
    """Per-step eq. 17 integrand ``s'Qs + u'Ru`` for states ``(..., 4)`` and forces ``(...)``."""
    state = np.asarray(state, dtype=float)
    u = np.asarray(force, dtype=float)
    return np.einsum("...i,ij,...j->...", state, Q, state) + R[0, 0] * u**2


def sample_initial_states(rng: np.random.Generator, n: int, scale: float = 0.05):
    """``n`` start states, each component ~ U(-scale, scale)."""
    if n < 0 or scale < 0:
        raise ValueError(f"n and scale must be >= 0, got n={n}, scale={scale}")
    return rng.uniform(-scale, scale, size=(n, 4))


def failed(state):
    """R1's end condition: ``|theta| > 24 deg`` or ``|x| > 9.6 m`` (boolean, vectorised)."""
    state = np.asarray(state)
    return (np.abs(state[..., 2]) > THETA_LIMIT_RAD) | (np.abs(state[..., 0]) > X_LIMIT_M)


class CartPoleEnv(gym.Env):
    """Gymnasium env over :func:`dynamics`; see the module docstring for spaces, reward, start, end."""

    metadata = {"render_modes": []}

    def __init__(self, params: CartPoleParams = CartPoleParams(), reward: str = "survival",
                 force_limit: float = 50.0, init_scale: float = 0.05):
        if reward not in REWARDS:
            raise ValueError(f"unknown reward {reward!r}; allowed: {', '.join(REWARDS)}")
        if force_limit <= 0 or init_scale < 0:
            raise ValueError(f"force_limit must be > 0 and init_scale >= 0, got {force_limit}, {init_scale}")
        self.params, self.reward_kind, self.init_scale = params, reward, init_scale
        self.action_space = gym.spaces.Box(-force_limit, force_limit, shape=(1,), dtype=np.float64)
        high = np.array([2 * X_LIMIT_M, np.inf, 2 * THETA_LIMIT_RAD, np.inf])
        self.observation_space = gym.spaces.Box(-high, high, dtype=np.float64)
        self.state = None

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.state = sample_initial_states(self.np_random, 1, self.init_scale)[0]
        return self.state.copy(), {}

    def step(self, action):
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        force = float(np.clip(np.asarray(action, dtype=float).reshape(-1)[0], self.action_space.low[0], self.action_space.high[0]))
        cost = float(lqr_cost(self.state, force))
        self.state = dynamics(self.state, force, self.params)
        terminated = bool(failed(self.state))
        reward = 1.0 if self.reward_kind == "survival" else -cost
        return self.state.copy(), reward, terminated, False, {}


def rollout(initial_states, policy, horizon: int, params: CartPoleParams = CartPoleParams()):
    """Roll many cartpoles forward at once under a state-feedback ``policy``.

    ``initial_states`` is ``(N, 4)``; ``policy`` maps states ``(N, 4)`` to forces ``(N,)``.
    Returns ``states (N, horizon + 1, 4)`` (s_0..s_T) and ``forces (N, horizon)``. No early
    termination: failure is a property of the trajectory (see :func:`failed`), not of the array shape.
    """
    if horizon < 0:
        raise ValueError(f"horizon must be >= 0, got {horizon}")
    s = np.asarray(initial_states, dtype=float)
    states = np.empty((s.shape[0], horizon + 1, 4))
    forces = np.empty((s.shape[0], horizon))
    states[:, 0] = s
    for t in range(horizon):
        forces[:, t] = policy(states[:, t])
        states[:, t + 1] = dynamics(states[:, t], forces[:, t], params)
    return states, forces


register("reprolib/CartPole-v0", f"{__name__}:CartPoleEnv", max_episode_steps=250)
