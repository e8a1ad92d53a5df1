"""Cartpole dynamics against independent derivations, the LQR closed loop, and the gymnasium env."""
import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import sympy as sp
from gymnasium.utils.env_checker import check_env

from reprolib.analysis.linear_systems import zoh_discretize
from reprolib.envs.registry import make, registered
from reprolib.envs.cartpole import (
    CartPoleEnv, CartPoleParams, derivatives, dynamics, failed, linearize, rollout, sample_initial_states,
)
from reprolib.policies.lqr import lqr_action, lqr_gain

ODD = CartPoleParams(M=1.3, m=0.25, L=1.7, g=9.81)  # L != 1 exposes eq. 14's printed denominator


def lagrangian_derivatives(params: CartPoleParams):
    """Eq. 14 derived from scratch with sympy: pole mass at (x - L sin th, L cos th), force u on x."""
    t = sp.symbols("t")
    M, m, L, g = (sp.Float(v) for v in (params.M, params.m, params.L, params.g))
    u = sp.symbols("u")
    x, th = sp.Function("x")(t), sp.Function("th")(t)
    xp, yp = x - L * sp.sin(th), L * sp.cos(th)
    T = M * x.diff(t) ** 2 / 2 + m * (xp.diff(t) ** 2 + yp.diff(t) ** 2) / 2
    lag = T - m * g * yp
    eqs = [sp.diff(lag.diff(q.diff(t)), t) - lag.diff(q) - f for q, f in ((x, u), (th, 0))]
    xdd, thdd = sp.symbols("xdd thdd")
    sub = {x.diff(t, 2): xdd, th.diff(t, 2): thdd}
    sol = sp.solve([e.subs(sub) for e in eqs], [xdd, thdd], dict=True)[0]
    xd, thv, thd = sp.symbols("xd thv thd")
    back = {x.diff(t): xd, th.diff(t): thd, th: thv}
    return sp.lambdify((xd, thv, thd, u), [sol[xdd].subs(back), sol[thdd].subs(back)], "numpy")


@pytest.mark.parametrize("params", [CartPoleParams(), ODD], ids=["R1", "L=1.7"])
def test_derivatives_match_independent_lagrangian(params):
    f = lagrangian_derivatives(params)
    rng = np.random.default_rng(1)
    s = rng.uniform(-1.5, 1.5, size=(50, 4))
    u = rng.uniform(-20, 20, size=50)
    xdd, thdd = f(s[:, 1], s[:, 2], s[:, 3], u)
    ds = derivatives(s, u, params)
    np.testing.assert_allclose(ds[:, 0], s[:, 1])
    np.testing.assert_allclose(ds[:, 2], s[:, 3])
    np.testing.assert_allclose(ds[:, 1], xdd, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(ds[:, 3], thdd, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("params", [CartPoleParams(), ODD], ids=["R1", "L=1.7"])
def test_linearize_equals_finite_difference_jacobian(params):
    A, B = linearize(params)
    eps = 1e-6
    J = np.zeros((4, 5))
    for i in range(5):
        d = np.zeros(5)
        d[i] = eps
        J[:, i] = (derivatives(d[:4], d[4], params) - derivatives(-d[:4], -d[4], params)) / (2 * eps)
    np.testing.assert_allclose(np.hstack([A, B]), J, atol=1e-8)


def test_rk4_step_matches_adaptive_integrator():
    s0, u = np.array([0.1, -0.3, 0.4, 1.0]), 3.0
    ref = scipy.integrate.solve_ivp(lambda t, s: derivatives(s, u), (0, 0.02), s0, rtol=1e-12, atol=1e-12).y[:, -1]
    np.testing.assert_allclose(dynamics(s0, u), ref, atol=1e-9)
    euler = dynamics(s0, u, CartPoleParams(integrator="euler"))
    assert np.abs(euler - ref).max() > 1e-5  # Euler is first order: visibly less accurate


def test_dynamics_is_vectorised_over_leading_dims():
    rng = np.random.default_rng(0)
    s, u = rng.normal(size=(3, 5, 4)), rng.normal(size=(3, 5))
    batched = dynamics(s, u)
    looped = np.array([[dynamics(s[i, j], u[i, j]) for j in range(5)] for i in range(3)])
    np.testing.assert_array_equal(batched, looped)
    assert dynamics(s, 0.0).shape == (3, 5, 4)  # a scalar force broadcasts


def test_invalid_params_are_refused():
    with pytest.raises(ValueError, match="integrator.*allowed: rk4, euler"):
        CartPoleParams(integrator="verlet")
    with pytest.raises(ValueError, match="L must be > 0"):
        CartPoleParams(L=-1.0)
    with pytest.raises(ValueError, match="horizon"):
        rollout(np.zeros((1, 4)), lambda s: 0.0 * s[:, 0], -1)


def test_lqr_gain_solves_the_riccati_equation_and_stabilises():
    A, B = linearize()
    Q, R = np.diag([0.5, 0.05, 1.0, 0.05]), np.eye(1)
    K = lqr_gain(A, B)
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    np.testing.assert_allclose(A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T @ P) + Q, 0, atol=1e-8)
    np.testing.assert_allclose(K, B.T @ P)  # eq. 19 with R = 1
    assert np.linalg.eigvals(A - B @ K).real.max() < 0
    Ad, Bd = zoh_discretize(A, B, 0.02)
    assert np.abs(np.linalg.eigvals(Ad - Bd @ K)).max() < 1
    with pytest.raises(ValueError, match="shape mismatch"):
        lqr_gain(A, B, Q=np.eye(3))


def test_nonlinear_lqr_rollout_converges_and_tracks_the_linear_model():
    A, B = linearize()
    K = lqr_gain(A, B)
    s0 = np.array([[0.05, 0.0, 0.05, 0.0]])
    states, forces = rollout(s0, lambda s: lqr_action(s, K), 250)
    assert states.shape == (1, 251, 4) and forces.shape == (1, 250)
    norms = np.linalg.norm(states[0], axis=1)
    assert norms[-1] < 0.25 * norms.max()  # slowest closed-loop pole |z| = 0.9886: ~1.7 s time constant
    assert np.all(np.diff(norms[-100:]) < 0)  # and still decaying at the end of the 250 steps
    # near the origin the nonlinear closed loop follows the ZOH-discretised linear one
    small = s0 / 5
    near, _ = rollout(small, lambda s: lqr_action(s, K), 250)
    Ad, Bd = zoh_discretize(A, B, 0.02)
    linear = [small[0]]
    for _ in range(250):
        linear.append((Ad - Bd @ K) @ linear[-1])
    np.testing.assert_allclose(near[0], np.array(linear), atol=1e-3 * np.abs(near).max())
    long, _ = rollout(states[:, -1], lambda s: lqr_action(s, K), 750)
    assert np.linalg.norm(long[0, -1]) < 1e-3 * np.linalg.norm(s0)


def test_env_passes_gymnasium_checker_and_is_seeded():
    check_env(CartPoleEnv(), skip_render_check=True)
    env = make("reprolib/CartPole-v0")
    assert "reprolib/CartPole-v0" in registered()
    obs_a, _ = env.reset(seed=3)
    obs_b, _ = env.reset(seed=3)
    np.testing.assert_array_equal(obs_a, obs_b)
    np.testing.assert_array_equal(env.step(np.array([1.0]))[0], dynamics(obs_a, 1.0))


def test_env_terminates_rewards_and_truncates():
    env = make("reprolib/CartPole-v0")
    env.reset(seed=0)
    steps, terminated = 0, False
    while not terminated:  # no control: the pole falls past 24 deg
        _, reward, terminated, truncated, _ = env.step(np.array([0.0]))
        steps += 1
        assert reward == 1.0 and not truncated
    assert failed(env.unwrapped.state) and steps < 250
    lqr_env = make("reprolib/CartPole-v0", reward="lqr_cost")
    obs, _ = lqr_env.reset(seed=0)
    K = lqr_gain(*linearize())
    for step in range(250):
        obs, reward, terminated, truncated, _ = lqr_env.step(np.atleast_1d(lqr_action(obs, K)))
        assert reward <= 0 and not terminated
    assert truncated and step == 249  # the registered TimeLimit: 250-step episodes


def test_env_rejects_unknown_names_and_values():
    with pytest.raises(ValueError, match="unknown env 'reprolib/Nope-v0'; registered reprolib envs: .*reprolib/CartPole-v0"):
        make("reprolib/Nope-v0")
    with pytest.raises(ValueError, match="unknown reward 'score'; allowed: survival, lqr_cost"):
        CartPoleEnv(reward="score")
    with pytest.raises(ValueError, match="n and scale must be >= 0"):
        sample_initial_states(np.random.default_rng(0), -1)
