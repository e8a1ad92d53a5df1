"""The Mariner class cargo ship of report R3 (section 4.2): MSS ``mariner.m``, translated exactly.

Source: cybergalactic/MSS ``VESSELS/mariner.m`` (T. Lauvdal 1994; data from Chislett & Stroem-Tejsen
1965; rudder limit 40 deg since the 2003-07-11 revision). The coefficients, the mass matrix, the
rudder servo and the force polynomials below are MSS's, term by term (see
``shared/reference/mariner_ship_model.md``).

State and input (MSS layout)
----------------------------
``x = [u, v, r, x, y, psi, delta]``:

- ``u`` surge velocity *perturbation* about ``U0`` (m/s), ``v`` sway velocity (m/s), ``r`` yaw rate (rad/s);
- ``x, y`` position (m; MSS calls them North/East), ``psi`` yaw (rad), ``delta`` actual rudder angle (rad).

``ui`` is the commanded rudder (rad). Output ``U = sqrt((U0 + u)^2 + v^2)`` is the speed.

Sign convention. MSS itself negates the command (``delta_c = -ui``), and its ``Nd < 0``, so a positive
``ui`` drives ``delta`` negative, makes ``N > 0`` and hence ``r > 0`` (``psi`` grows). We keep MSS
exactly, negation included: "positive ``ui`` -> positive yaw rate" is MSS's own net convention, and the
state's ``delta`` is MSS's (it settles at ``-ui``). :func:`rudder_command_frame` maps ``delta`` back into
the command's sign for plotting "actual vs commanded steering". The kinematics are
``x' = U cos psi ..., y' = U sin psi ...``, so if (x, y) is drawn as an ordinary right-handed plane
(x right, y up), a growing ``psi`` turns the ship to the *left* (counter-clockwise), the same sense as a car
with positive steering -- this is the frame :mod:`reprolib.paths` uses (left of the path = positive e).

Rudder servo (MSS): ``delta_c = clip(-ui, +-40 deg)``; ``delta_dot = clip(delta_c - delta, +-5 deg/s)``
(unit gain, 1 s time constant, then the rate limit). The state ``delta`` itself is not clipped by
MSS; with the Euler sub-step of :class:`MarinerParams` it never leaves +-40 deg (``delta`` moves by at
most ``|delta_c - delta| * h`` toward ``delta_c`` per sub-step, ``h <= 1 s``).

Time stepping: MSS integrates with forward Euler, ``h = 0.1 s`` in its turn-circle / zig-zag scripts.
R3 steps the control every 10 s (1 s in section 5.2's second experiment) with "basic Euler
integration". A single 10 s Euler step is not usable (the 1 s rudder lag is unstable for
``h > 2 s``; the ship states diverge too), so :func:`step` holds ``ui`` over the control step and takes
``dt / substep`` forward-Euler sub-steps of ``substep = 0.1 s`` (MSS's own step) by default.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

U0_DEFAULT = 7.7175          # m/s (15 knots)
L_DEFAULT = 160.93           # m
DELTA_MAX_DEG = 40.0         # rudder angle limit (MSS since 2003)
DDELTA_MAX_DEG = 5.0         # rudder rate limit, deg/s
STATE_NAMES = ("u", "v", "r", "x", "y", "psi", "delta")

# Nondimensional rigid body (prime system)
M_ND = 798e-5
IZ_ND = 39.2e-5
XG_ND = -0.023

# Hydrodynamic coefficients (MSS mariner.m, all x 1e-5)
E5 = 1e-5
Xudot, Xu, Xuu, Xuuu, Xvv, Xrr, Xdd, Xudd, Xrv, Xvd, Xuvd = (
    c * E5 for c in (-42, -184, -110, -215, -899, 18, -95, -190, 798, 93, 93))
Yvdot, Yrdot, Yv, Yr, Yvvv, Yvvr, Yvu, Yru, Yd, Yddd, Yud, Yuud, Yvdd, Yvvd, Y0, Y0u, Y0uu = (
    c * E5 for c in (-748, -9.354, -1160, -499, -8078, 15356, -1160, -499, 278, -90, 556, 278, -4, 1190,
                     -4, -8, -4))
Nvdot, Nrdot, Nv, Nr, Nvvv, Nvvr, Nvu, Nru, Nd, Nddd, Nud, Nuud, Nvdd, Nvvd, N0, N0u, N0uu = (
    c * E5 for c in (4.646, -43.8, -264, -166, 1636, -5483, -264, -166, -139, 45, -278, -139, 13, -489,
                     3, 6, 3))

# Masses and moments of inertia (MSS)
M11 = M_ND - Xudot
M22 = M_ND - Yvdot
M23 = M_ND * XG_ND - Yrdot
M32 = M_ND * XG_ND - Nvdot
M33 = IZ_ND - Nrdot
DET_M22 = M22 * M33 - M23 * M32


@dataclasses.dataclass(frozen=True)
class MarinerParams:
    """Speed/length of the Mariner and the time stepping of :func:`step` (SI units)."""

    U0: float = U0_DEFAULT   # nominal speed, m/s
    L: float = L_DEFAULT     # length between perpendiculars, m
    dt: float = 10.0         # control step (R3: 10 s; 1 s in section 5.2's second experiment), s
    substep: float = 0.1     # forward-Euler sub-step inside one control step (MSS's h), s

    def __post_init__(self):
        for name in ("U0", "L", "dt", "substep"):
            if not getattr(self, name) > 0:
                raise ValueError(f"MarinerParams.{name} must be > 0, got {getattr(self, name)}")
        if self.substep > 1.0:
            raise ValueError(f"MarinerParams.substep must be <= 1 s (rudder servo time constant), got {self.substep}")
        n = self.dt / self.substep
        if abs(n - round(n)) > 1e-9 * max(1.0, n):
            raise ValueError(f"MarinerParams.dt ({self.dt}) must be an integer multiple of substep ({self.substep})")

    @property
    def n_substeps(self) -> int:
        return int(round(self.dt / self.substep))


def _rhs(u_, v_, r_, psi, delta, ui, U0, L, sqrt, cos, sin, clip):
    """MSS ``mariner.m`` body on components (floats with ``math`` or arrays with numpy)."""
    U = sqrt((U0 + u_) ** 2 + v_ ** 2)
    u = u_ / U
    v = v_ / U
    r = r_ * L / U
    d = delta
    dmax = DELTA_MAX_DEG * math.pi / 180.0
    delta_c = clip(-ui, dmax)
    delta_dot = clip(delta_c - d, DDELTA_MAX_DEG * math.pi / 180.0)
    X = (Xu * u + Xuu * u ** 2 + Xuuu * u ** 3 + Xvv * v ** 2 + Xrr * r ** 2 + Xrv * r * v + Xdd * d ** 2
         + Xudd * u * d ** 2 + Xvd * v * d + Xuvd * u * v * d)
    Y = (Yv * v + Yr * r + Yvvv * v ** 3 + Yvvr * v ** 2 * r + Yvu * v * u + Yru * r * u + Yd * d
         + Yddd * d ** 3 + Yud * u * d + Yuud * u ** 2 * d + Yvdd * v * d ** 2 + Yvvd * v ** 2 * d
         + (Y0 + Y0u * u + Y0uu * u ** 2))
    N = (Nv * v + Nr * r + Nvvv * v ** 3 + Nvvr * v ** 2 * r + Nvu * v * u + Nru * r * u + Nd * d
         + Nddd * d ** 3 + Nud * u * d + Nuud * u ** 2 * d + Nvdd * v * d ** 2 + Nvvd * v ** 2 * d
         + (N0 + N0u * u + N0uu * u ** 2))
    c, s = cos(psi), sin(psi)
    return (
        X * (U ** 2 / L) / M11,
        -(-M33 * Y + M23 * N) * (U ** 2 / L) / DET_M22,
        (-M32 * Y + M22 * N) * (U ** 2 / L ** 2) / DET_M22,
        (c * (U0 / U + u) - s * v) * U,
        (s * (U0 / U + u) + c * v) * U,
        r * (U / L),
        delta_dot,
    ), U


def _clip_float(a, lim):
    return -lim if a < -lim else (lim if a > lim else a)


def _clip_array(a, lim):
    return np.clip(a, -lim, lim)


def mariner_derivatives(x, ui, U0: float = U0_DEFAULT, L: float = L_DEFAULT):
    """MSS ``[xdot, U] = mariner(x, ui, U0)``: state derivative ``(..., 7)`` and speed ``U`` ``(...)``.

    ``x`` is ``(..., 7)`` in the MSS layout, ``ui`` (commanded rudder, rad) broadcastable to ``x[..., 0]``.
    """
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (7,):
        raise ValueError(f"x must have a trailing dimension of 7 {STATE_NAMES}, got shape {x.shape}")
    ui = np.asarray(ui, dtype=float)
    parts, U = _rhs(x[..., 0], x[..., 1], x[..., 2], x[..., 5], x[..., 6], ui, U0, L,
                    np.sqrt, np.cos, np.sin, _clip_array)
    return np.stack(np.broadcast_arrays(*parts), axis=-1), np.asarray(U)


def step(x, ui, params: MarinerParams = MarinerParams()):
    """The state one control step ``params.dt`` later with ``ui`` held: ``n_substeps`` forward-Euler steps.

    ``x`` is ``(7,)`` (fast scalar path) or ``(..., 7)`` with ``ui`` broadcastable to ``x[..., 0]``.
    Pure: returns a new array.
    """
    x = np.asarray(x, dtype=float)
    if x.shape[-1:] != (7,):
        raise ValueError(f"x must have a trailing dimension of 7 {STATE_NAMES}, got shape {x.shape}")
    h, U0, L = params.substep, params.U0, params.L
    if x.ndim == 1 and np.ndim(ui) == 0:
        s = [float(v) for v in x]
        c = float(ui)
        for _ in range(params.n_substeps):
            (du, dv, dr, dx, dy, dpsi, dd), _U = _rhs(s[0], s[1], s[2], s[5], s[6], c, U0, L,
                                                       math.sqrt, math.cos, math.sin, _clip_float)
            s = [s[0] + h * du, s[1] + h * dv, s[2] + h * dr, s[3] + h * dx, s[4] + h * dy,
                 s[5] + h * dpsi, s[6] + h * dd]
        return np.array(s)
    out = x.copy()
    for _ in range(params.n_substeps):
        xdot, _U = mariner_derivatives(out, ui, U0, L)
        out = out + h * xdot
    return out


def rudder_command_frame(delta):
    """The actual rudder ``delta`` (MSS sign) in the sign of the command ``ui`` (``= -delta``)."""
    return -np.asarray(delta)


def initial_state(x0: float = 0.0, y0: float = 0.0, psi0: float = 0.0):
    """Ship at ``(x0, y0)`` with heading ``psi0``, sailing at ``U0`` (u = v = r = 0), rudder amidships."""
    return np.array([0.0, 0.0, 0.0, x0, y0, psi0, 0.0])


def simulate(x0, ui_sequence, params: MarinerParams = MarinerParams()):
    """States ``(T + 1, ...)`` from ``x0`` under the commands ``ui_sequence`` (one per control step)."""
    xs = [np.asarray(x0, dtype=float)]
    for ui in ui_sequence:
        xs.append(step(xs[-1], ui, params))
    return np.stack(xs)
