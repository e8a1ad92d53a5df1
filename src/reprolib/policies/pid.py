"""Joint-space PD policies of the R1 reacher (section 5.1.2, "PID, 15 parameters").

R1 says the PID "uses the difference between the target goal and the current position". Its 15
parameters match the joint-space PD of its code lineage (``shared/reference/reacher3d.md``), which we
follow: per joint ``e_t = q_target - q_t`` and the torque (N m)

    tau_t = P * e_t + D * (e_t - e_{t-1}),    e_{-1} = 0

(a discrete derivative per 0.04 s control step, no division by dt; the integral gain is 0; as in the
lineage the first step's derivative is ``D * e_0``). The env's normalised action is ``tau / 20 N m``,
clipped to [-1, 1] by the rollout, i.e. the torque is clipped to +-20 N m as in the lineage.

Parameters, one draw per trajectory: ``P ~ U(0, 5)^5``, ``D ~ U(0, 1)^5``, ``q_target ~ U(-1, 1)^5``
(rad). The vector fed to the trajectory model is ``theta = [P / 5, D, q_target]`` (15 numbers, each
range scaled to about one). Some targets lie outside a joint's range (e.g. the elbow's [-2.32, 0]):
the joint then rests on its limit, which is physics (the datasets report the share).

Angle read by the controller (``angle_input``): ``"q"`` (primary, as the issue asks) reads the
joint angles themselves. ``"cos_q"``: the lineage's quirk, which feeds its PID the first five
observation entries, ``cos q``, in place of ``q`` (a declared variant). ``atan2(sin q, cos q)``
would not do for the primary: the upper-arm roll's range [-3.9, 0.8] passes -pi and the forearm
roll is unlimited, so the angle would wrap.
"""
from __future__ import annotations

import numpy as np

from ..envs.reacher import N_JOINTS, TORQUE_LIMIT

N_PARAMS = 3 * N_JOINTS
P_MAX, D_MAX, TARGET_MAX = 5.0, 1.0, 1.0
ANGLE_INPUTS = ("q", "cos_q")


def sample_pid_params(rng: np.random.Generator, n: int) -> np.ndarray:
    """``theta (n, 15) = [P / 5, D, q_target]`` with the lineage's ranges (module docstring)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"n must be an int >= 0, got {n!r}")
    P = rng.uniform(0.0, P_MAX, (n, N_JOINTS))
    D = rng.uniform(0.0, D_MAX, (n, N_JOINTS))
    target = rng.uniform(-TARGET_MAX, TARGET_MAX, (n, N_JOINTS))
    return np.concatenate([P / P_MAX, D, target], axis=1)


def check_pid_params(theta) -> np.ndarray:
    """``theta`` as float ``(n, 15)``; ValueError if its shape is wrong or a value lies outside the
    sampling ranges (``P / 5`` and ``D`` in [0, 1], ``q_target`` in [-1, 1])."""
    theta = np.atleast_2d(np.asarray(theta, dtype=float))
    if theta.ndim != 2 or theta.shape[1] != N_PARAMS:
        raise ValueError(f"PID parameters must have shape (n, {N_PARAMS}) = [P / 5, D, q_target], got {theta.shape}")
    if not np.all(np.isfinite(theta)):
        raise ValueError("PID parameters must be finite")
    gains, target = theta[:, :2 * N_JOINTS], theta[:, 2 * N_JOINTS:]
    if gains.min() < 0 or gains.max() > 1 or np.abs(target).max() > TARGET_MAX:
        raise ValueError(f"PID parameters outside their sampling ranges: P / 5 and D must lie in [0, 1] "
                         f"(got [{gains.min():.3g}, {gains.max():.3g}]), q_target in [-1, 1] "
                         f"(got [{target.min():.3g}, {target.max():.3g}])")
    return theta


class PDPolicy:
    """A batch of ``n`` PD controllers (row k: ``theta[k]``); call it once per control step, in order.

    ``policy(q (n, 5)) -> normalised actions (n, 5)`` (torque / 20 N m, unclipped: the rollout clips).
    ``angle_input="cos_q"`` feeds ``cos q`` instead (the lineage's quirk). :meth:`reset` forgets the
    previous error (``e_{-1} = 0``).
    """

    def __init__(self, theta, angle_input: str = "q"):
        if angle_input not in ANGLE_INPUTS:
            raise ValueError(f"unknown angle_input {angle_input!r}; allowed: {', '.join(ANGLE_INPUTS)}")
        theta = check_pid_params(theta)
        self.P = theta[:, :N_JOINTS] * P_MAX
        self.D = theta[:, N_JOINTS:2 * N_JOINTS]
        self.target = theta[:, 2 * N_JOINTS:]
        self.angle_input = angle_input
        self.reset()

    def reset(self) -> None:
        self.prev_error = np.zeros_like(self.target)

    def __call__(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != self.target.shape:
            raise ValueError(f"q must have shape {self.target.shape}, got {q.shape}")
        error = self.target - (np.cos(q) if self.angle_input == "cos_q" else q)
        torque = self.P * error + self.D * (error - self.prev_error)
        self.prev_error = error
        return torque / TORQUE_LIMIT
