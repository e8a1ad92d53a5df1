"""Poles and zeros of zero-order-hold discretised linear systems (R1 Figure 4)."""
from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.signal

POLE_KINDS = ("stable", "marginal", "unstable")


def zoh_discretize(A, B, tau: float):
    """``(Ad, Bd)`` of ``ds/dt = A s + B u`` sampled every ``tau`` s with the input held constant."""
    n, k = np.shape(B)
    Ad, Bd, *_ = scipy.signal.cont2discrete((A, B, np.eye(n), np.zeros((n, k))), tau, method="zoh")
    return Ad, Bd


def discrete_poles(Ad) -> np.ndarray:
    """Eigenvalues of ``Ad``, sorted by modulus then angle (deterministic order)."""
    poles = np.linalg.eigvals(Ad)
    return poles[np.lexsort((np.angle(poles), np.abs(poles)))]


def classify_discrete_poles(poles, tol: float = 1e-6) -> np.ndarray:
    """'stable' inside the unit circle, 'unstable' outside, 'marginal' on it (within ``tol``)."""
    r = np.abs(np.asarray(poles))
    return np.where(r < 1 - tol, "stable", np.where(r > 1 + tol, "unstable", "marginal"))


def siso_zeros(Ad, Bd, output: int) -> np.ndarray:
    """Invariant zeros from the single input to state ``output`` of the discrete system.

    Finite generalised eigenvalues of the Rosenbrock pencil ``([[A, B], [C, 0]], [[I, 0], [0, 0]])``:
    numerically sturdier than the roots of the transfer-function numerator.
    """
    Ad, Bd = np.asarray(Ad, dtype=float), np.asarray(Bd, dtype=float)
    n, k = Bd.shape
    if k != 1:
        raise ValueError(f"siso_zeros needs one input, the system has {k}")
    C = np.eye(n)[[output]]
    system = np.block([[Ad, Bd], [C, np.zeros((1, 1))]])
    descriptor = np.block([[np.eye(n), np.zeros((n, 1))], [np.zeros((1, n + 1))]])
    zeros = scipy.linalg.eigvals(system, descriptor)
    zeros = zeros[np.isfinite(zeros)]
    return zeros[np.lexsort((zeros.imag, zeros.real))]
