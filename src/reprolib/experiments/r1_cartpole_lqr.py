"""R1 section 5.1.1, Figures 4 and 5a: the cartpole's poles and zeros, open loop and under LQR,
and the nonlinear cartpole stabilised by the LQR gain (notebook ``r1/10_cartpole_lqr``)."""
from __future__ import annotations

from typing import Literal

import numpy as np
import pandas as pd
from pydantic import NonNegativeFloat, NonNegativeInt, PositiveInt

from ..analysis.linear_systems import classify_discrete_poles, discrete_poles, siso_zeros, zoh_discretize
from ..envs.cartpole import CartPoleParams, derivatives, linearize, rollout, sample_initial_states
from ..pipeline.params import notebook_params
from ..policies.lqr import lqr_action, lqr_gain

STATE_NAMES = ("x", "x_dot", "theta", "theta_dot")
ZERO_CHANNELS = {"u->x": 0, "u->theta": 2}


@notebook_params
class CartpoleLQRParams:
    seed: NonNegativeInt = 0            # draws the initial states
    n_rollouts: PositiveInt = 20        # nonlinear LQR rollouts from random initial states
    horizon: PositiveInt = 250          # control steps per rollout (tau = 0.02 s)
    init_scale: NonNegativeFloat = 0.2  # initial state components ~ U(-init_scale, init_scale)
    integrator: Literal["rk4", "euler"] = "rk4"
    output_root: str = "scratch"        # "." in the DVC stage; interactive runs never overwrite reports/


def pole_zero_table(Ad, Bd, K) -> pd.DataFrame:
    """Poles (open loop and under ``u = -K s``) and per-channel zeros of the discrete system."""
    rows = []
    for system, A_sys in (("open_loop", Ad), ("lqr", Ad - Bd @ K)):
        poles = discrete_poles(A_sys)
        for z, kind in zip(poles, classify_discrete_poles(poles)):
            rows.append((system, "pole", "", z.real, z.imag, abs(z), kind))
        for channel, output in ZERO_CHANNELS.items():
            for z in siso_zeros(A_sys, Bd, output):
                rows.append((system, "zero", channel, z.real, z.imag, abs(z), ""))
    df = pd.DataFrame(rows, columns=["system", "type", "channel", "real", "imag", "modulus", "stability"])
    # exact zeros print as 0, not -0 or 1e-17 round-off
    df[["real", "imag"]] = df[["real", "imag"]].round(12) + 0.0
    return df


def jacobian_at_origin(cp: CartPoleParams, eps: float = 1e-6) -> np.ndarray:
    """Central finite-difference Jacobian ``[d f/d s, d f/d u]`` of eq. 14 at the upright origin (4x5)."""
    columns = []
    for i in range(5):
        step = np.zeros(5)
        step[i] = eps
        plus, minus = derivatives(step[:4], step[4], cp), derivatives(-step[:4], -step[4], cp)
        columns.append((plus - minus) / (2 * eps))
    return np.stack(columns, axis=1)


def analyse(params: CartpoleLQRParams) -> dict:
    """Everything the notebook shows: the gain, pole/zero table, LQR rollouts and headline metrics."""
    cp = CartPoleParams(integrator=params.integrator)
    A, B = linearize(cp)
    K = lqr_gain(A, B)
    Ad, Bd = zoh_discretize(A, B, cp.tau)
    pz = pole_zero_table(Ad, Bd, K)

    rng = np.random.default_rng(params.seed)
    s0 = sample_initial_states(rng, params.n_rollouts, params.init_scale)
    states, forces = rollout(s0, lambda s: lqr_action(s, K), params.horizon, cp)

    eigvals, eigvecs = np.linalg.eig(A)
    unstable = int(np.argmax(eigvals.real))
    mode = np.abs(eigvecs[:, unstable])
    open_poles = pz[(pz.system == "open_loop") & (pz.type == "pole")]
    lqr_poles = pz[(pz.system == "lqr") & (pz.type == "pole")]
    # continue the same rollouts to 4x the horizon: asymptotic, not merely bounded, convergence
    long_states, _ = rollout(states[:, -1], lambda s: lqr_action(s, K), 3 * params.horizon, cp)
    peak = np.abs(states[..., [0, 2]]).max(axis=1)
    final_over_peak = np.abs(states[:, -1, [0, 2]]) / np.where(peak > 0, peak, 1.0)
    norm0 = np.linalg.norm(s0, axis=1)
    long_ratio = np.linalg.norm(long_states[:, -1], axis=1) / np.where(norm0 > 0, norm0, 1.0)
    metrics = {
        "n_stable_open_loop": int((open_poles.stability == "stable").sum()),
        "n_marginal_open_loop": int((open_poles.stability == "marginal").sum()),
        "n_unstable_open_loop": int((open_poles.stability == "unstable").sum()),
        # share of the unstable eigenvector in (theta, theta_dot) rather than (x, x_dot)
        "unstable_mode_theta_share": float((mode[2] + mode[3]) / mode.sum()),
        "max_pole_modulus_lqr": float(lqr_poles.modulus.max()),
        "n_poles_outside_unit_circle_lqr": int((lqr_poles.modulus >= 1).sum()),
        "time_constant_s": float(1.0 / eigvals.real.max()),
        "sqrt_L_over_g_s": float(np.sqrt(cp.L / cp.g)),
        # R1 states no definition of its time constant: both readings, as <reading>__<metric> (claims.ABLATIONS)
        "unstable_eigenvalue__time_constant_s": float(1.0 / eigvals.real.max()),
        "sqrt_l_over_g__time_constant_s": float(np.sqrt(cp.L / cp.g)),
        "linearize_max_abs_error": float(np.abs(jacobian_at_origin(cp) - np.hstack([A, B])).max()),
        "lqr_x_theta_final_over_peak_max": float(final_over_peak.max()),
        "lqr_norm_ratio_at_4x_horizon_max": float(long_ratio.max()),
        "lqr_max_abs_theta_rad": float(np.abs(states[..., 2]).max()),
        "lqr_max_abs_force_n": float(np.abs(forces).max()),
        **{f"K_{name}": float(k) for name, k in zip(STATE_NAMES, K[0])},
    }
    return {"cartpole": cp, "A": A, "B": B, "K": K, "Ad": Ad, "Bd": Bd, "pole_zero": pz,
            "initial_states": s0, "states": states, "forces": forces, "metrics": metrics}


def trajectory_table(states, forces, tau: float) -> pd.DataFrame:
    """One trajectory as a table: time (s), the four states and the applied force (N)."""
    df = pd.DataFrame(states, columns=list(STATE_NAMES))
    df.insert(0, "t_s", np.arange(len(states)) * tau)
    df["force_n"] = np.append(forces, np.nan)  # no force is applied after the last state
    return df
