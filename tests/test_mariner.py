"""MSS Mariner model: hand-derived values from the reference coefficients, rudder servo, sign, Nomoto K."""
import math

import numpy as np
import pytest

from reprolib.envs.mariner import MarinerParams, initial_state, mariner_derivatives, simulate, step

# Coefficients typed in from shared/reference/mariner_ship_model.md (x 1e-5), keyed by the exponents of
# the nondimensional (u, v, r, delta) in each polynomial term -- independent of the implementation.
L, U0 = 160.93, 7.7175
m, Iz, xG = 798e-5, 39.2e-5, -0.023
Xudot, Yvdot, Yrdot, Nvdot, Nrdot = -42e-5, -748e-5, -9.354e-5, 4.646e-5, -43.8e-5
X_TERMS = {(1, 0, 0, 0): -184, (2, 0, 0, 0): -110, (3, 0, 0, 0): -215, (0, 2, 0, 0): -899, (0, 0, 2, 0): 18,
           (0, 1, 1, 0): 798, (0, 0, 0, 2): -95, (1, 0, 0, 2): -190, (0, 1, 0, 1): 93, (1, 1, 0, 1): 93}
Y_TERMS = {(0, 1, 0, 0): -1160, (0, 0, 1, 0): -499, (0, 3, 0, 0): -8078, (0, 2, 1, 0): 15356,
           (1, 1, 0, 0): -1160, (1, 0, 1, 0): -499, (0, 0, 0, 1): 278, (0, 0, 0, 3): -90, (1, 0, 0, 1): 556,
           (2, 0, 0, 1): 278, (0, 1, 0, 2): -4, (0, 2, 0, 1): 1190, (0, 0, 0, 0): -4, (1, 0, 0, 0): -8,
           (2, 0, 0, 0): -4}
N_TERMS = {(0, 1, 0, 0): -264, (0, 0, 1, 0): -166, (0, 3, 0, 0): 1636, (0, 2, 1, 0): -5483,
           (1, 1, 0, 0): -264, (1, 0, 1, 0): -166, (0, 0, 0, 1): -139, (0, 0, 0, 3): 45, (1, 0, 0, 1): -278,
           (2, 0, 0, 1): -139, (0, 1, 0, 2): 13, (0, 2, 0, 1): -489, (0, 0, 0, 0): 3, (1, 0, 0, 0): 6,
           (2, 0, 0, 0): 3}


def poly(terms, u, v, r, d):
    return sum(c * 1e-5 * u ** a * v ** b * r ** k * d ** j for (a, b, k, j), c in terms.items())


def hand_derivatives(state, ui):
    """The reference's algorithm, written out independently (mass system solved with numpy)."""
    u_, v_, r_, _, _, psi, delta = state
    U = math.sqrt((U0 + u_) ** 2 + v_ ** 2)
    u, v, r = u_ / U, v_ / U, r_ * L / U
    dc = max(-math.radians(40), min(math.radians(40), -ui))
    dd = max(-math.radians(5), min(math.radians(5), dc - delta))
    X, Y, N = (poly(t, u, v, r, delta) for t in (X_TERMS, Y_TERMS, N_TERMS))
    M = np.array([[m - Yvdot, m * xG - Yrdot], [m * xG - Nvdot, Iz - Nrdot]])
    vd, rd = np.linalg.solve(M, [Y, N])
    return np.array([
        X / (m - Xudot) * U ** 2 / L, vd * U ** 2 / L, rd * U ** 2 / L ** 2,
        U * (math.cos(psi) * (U0 / U + u) - math.sin(psi) * v),
        U * (math.sin(psi) * (U0 / U + u) + math.cos(psi) * v),
        r * U / L, dd]), U


def test_at_rest_only_speed_and_bias_terms():
    xdot, U = mariner_derivatives(np.zeros(7), 0.0)
    assert float(U) == pytest.approx(U0)
    # u = v = r = delta = 0: X = 0; Y = Y0, N = N0 (MSS's constant asymmetry terms); sailing North at U0
    det = (m - Yvdot) * (Iz - Nrdot) - (m * xG - Yrdot) * (m * xG - Nvdot)
    vdot = ((Iz - Nrdot) * -4e-5 - (m * xG - Yrdot) * 3e-5) / det * U0 ** 2 / L
    rdot = ((m - Yvdot) * 3e-5 - (m * xG - Nvdot) * -4e-5) / det * U0 ** 2 / L ** 2
    np.testing.assert_allclose(xdot, [0.0, vdot, rdot, U0, 0.0, 0.0, 0.0], rtol=1e-12, atol=1e-15)
    assert vdot != 0 and rdot > 0  # the model is not symmetric: it drifts left at zero rudder


@pytest.mark.parametrize("state, ui", [
    ([0.3, -0.4, 0.002, 100.0, -50.0, 0.7, 0.1], 0.3),          # rate-limited servo
    ([-1.2, 0.8, -0.006, 0.0, 0.0, -2.5, -0.5], -0.01),          # large drift, rudder near the limit
    ([0.05, 0.02, 0.0004, 3.0, 4.0, 3.0, 0.03], 1.2),            # command beyond +-40 deg
    ([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], -0.02),                # small command: unit-gain servo
])
def test_derivatives_match_hand_derivation(state, ui):
    xdot, U = mariner_derivatives(state, ui)
    ref, U_ref = hand_derivatives(state, ui)
    assert float(U) == pytest.approx(U_ref, rel=1e-14)
    np.testing.assert_allclose(xdot, ref, rtol=1e-10, atol=1e-16)


def test_derivatives_vectorised_over_batch():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(4, 3, 7)) * [0.5, 0.5, 0.003, 100, 100, 2, 0.3]
    ui = rng.uniform(-1, 1, size=(4, 3))
    xdot, U = mariner_derivatives(x, ui)
    assert xdot.shape == (4, 3, 7) and U.shape == (4, 3)
    for i in range(4):
        for j in range(3):
            ref, U_ref = hand_derivatives(x[i, j], ui[i, j])
            np.testing.assert_allclose(xdot[i, j], ref, rtol=1e-10, atol=1e-16)
    # the scalar fast path of step() and the batched path agree
    p = MarinerParams(dt=2.0)
    np.testing.assert_allclose(step(x, ui, p)[1, 2], step(x[1, 2], float(ui[1, 2]), p), rtol=1e-12, atol=1e-12)


def test_rudder_saturation_and_rate_limit():
    p = MarinerParams(dt=1.0)
    for sign in (1.0, -1.0):
        xs = simulate(initial_state(), [sign * math.radians(70)] * 40, p)
        delta = xs[:, 6]
        assert np.all(np.abs(delta) <= math.radians(40) + 1e-12)
        assert np.all(np.abs(np.diff(delta)) <= math.radians(5) * p.dt + 1e-12)
        assert delta[-1] == pytest.approx(-sign * math.radians(40))  # MSS: delta_c = -ui
        assert np.diff(delta)[0] == pytest.approx(-sign * math.radians(5))
    xdot, _ = mariner_derivatives(np.zeros(7), 0.5)
    assert xdot[6] == pytest.approx(-math.radians(5))


@pytest.mark.parametrize("ui_deg", [5.0, 20.0, 40.0])
def test_positive_command_gives_positive_yaw_rate(ui_deg):
    p = MarinerParams(dt=10.0)
    for sign in (1.0, -1.0):
        xs = simulate(initial_state(), [sign * math.radians(ui_deg)] * 12, p)
        assert np.sign(xs[-1, 2]) == sign and np.sign(xs[-1, 5]) == sign
        assert np.sign(xs[-1, 4]) == sign  # turns towards +y for positive ui (left in an x-right, y-up plot)


def test_linear_nomoto_gain_matches_mss():
    """MSS SIMmariner.m: K = 0.185 1/s from the linear sway-yaw model about straight sailing."""
    def f(z):  # (v, r, delta) -> (vdot, rdot), holding delta (ui = -delta so the servo is at rest)
        s = np.zeros(7)
        s[1], s[2], s[6] = z
        return mariner_derivatives(s, -z[2])[0][1:3]
    eps = 1e-7
    J = np.column_stack([(f(d) - f(-d)) / (2 * eps) for d in np.eye(3) * eps])
    v_r = -np.linalg.solve(J[:, :2], J[:, 2])   # steady (v, r) per unit delta
    assert -v_r[1] == pytest.approx(0.185, abs=5e-4)  # per unit ui = -delta


def test_params_validation():
    assert MarinerParams().n_substeps == 100 and MarinerParams(dt=1.0).n_substeps == 10
    with pytest.raises(ValueError, match="integer multiple"):
        MarinerParams(dt=1.05)
    with pytest.raises(ValueError, match="dt"):
        MarinerParams(dt=0.0)
    with pytest.raises(ValueError, match="substep"):
        MarinerParams(substep=2.0)
    with pytest.raises(ValueError, match="trailing dimension of 7"):
        mariner_derivatives(np.zeros(6), 0.0)
