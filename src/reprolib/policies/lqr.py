"""LQR state feedback (R1 eq. 17-20): ``u = -K s`` with ``K = R^-1 B' P`` and P from the CARE."""
from __future__ import annotations

import numpy as np
import scipy.linalg

from ..envs.cartpole import Q_LQR, R_LQR


def lqr_gain(A, B, Q=Q_LQR, R=R_LQR) -> np.ndarray:
    """Gain ``K`` (shape n_inputs x n_states) of the continuous-time infinite-horizon LQR.

    Solves eq. 20 ``0 = A'P + PA - PB R^-1 B'P + Q`` with SciPy, then eq. 19. Defaults are R1's
    cartpole weights Q = diag(.5, .05, 1, .05), R = 1.
    """
    A, B = np.atleast_2d(A), np.atleast_2d(B)
    Q, R = np.atleast_2d(Q), np.atleast_2d(R)
    n, k = B.shape
    if A.shape != (n, n) or Q.shape != (n, n) or R.shape != (k, k):
        raise ValueError(f"shape mismatch: A {A.shape}, B {B.shape}, Q {Q.shape}, R {R.shape}")
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P)


def lqr_action(state, K) -> np.ndarray:
    """Eq. 18 ``u = -K s`` for states ``(..., n)``; returns ``(...)`` for one input, else ``(..., k)``."""
    u = -np.asarray(state, dtype=float) @ np.asarray(K, dtype=float).T
    return u[..., 0] if u.shape[-1] == 1 else u


def sample_lqr_gains(K, n: int, rng: np.random.Generator, low: float = 0.5, high: float = 1.5) -> np.ndarray:
    """``n`` perturbed LQR gains ``(n, *K.shape)``: ``K * F`` with every factor ``F_ij ~ U(low, high)``.

    Each element of the optimal ``K`` is scaled by its own factor. The default range U(0.5, 1.5) is OUR
    choice (R1 only says "LQR policies"): it is not the reference implementation's. That code
    (natolambert/continuousprediction, ``cartpole_lqr.py``, ``collect_data_lqr``) also scales K element-wise,
    but draws U(1, 1.5) in its default ("stable") branch and U(0, 0.75) in its "chaotic" data mode
    (U(-0.75, 0.75) in "unstable"); ``r1/20`` takes the range from its ``lqr_gain_low`` / ``lqr_gain_high``
    parameters and ``r1/50`` measures the anchor's ranges. Such gains need not all stabilise the system:
    with R1's cartpole and the default range about 8-9 % of them do not (discrete-time, linearised;
    U(1, 1.5): none, U(0, 0.75): about 76 %).
    """
    K = np.asarray(K, dtype=float)
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    if not 0 <= low <= high:
        raise ValueError(f"need 0 <= low <= high, got low={low}, high={high}")
    return K * rng.uniform(low, high, size=(n,) + K.shape)
