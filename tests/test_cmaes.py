"""CMA-ES policy search: batched population rollouts, objectives, determinism, tiny-budget progress."""
import numpy as np
import pytest

from reprolib.envs.cartpole import CartPoleParams, dynamics, lqr_cost, rollout
from reprolib.policies.nn import forward, n_params
from reprolib.policies.cmaes import (LOST_STEP_PENALTY, cost_to_go_matrix, population_cost, search_policies,
                                     search_policy, steps_survived, trajectory_cost)

TINY = dict(popsize=8, max_iter=4, horizon=60)


@pytest.mark.parametrize("depth", [0, 3])
def test_population_rollout_equals_one_env_at_a_time(depth):
    rng = np.random.default_rng(depth)
    pop = rng.normal(size=(5, n_params(depth)))
    s0 = rng.uniform(-0.05, 0.05, size=(5, 4))
    states, forces = rollout(s0, lambda s: forward(pop, s, depth), 40, CartPoleParams())
    for j in range(5):
        s = s0[j]
        for t in range(40):
            u = forward(pop[j], s[None], depth)[0]
            np.testing.assert_allclose(forces[j, t], u, rtol=1e-12, atol=1e-12)
            s = dynamics(s, u)
            np.testing.assert_allclose(states[j, t + 1], s, rtol=1e-11, atol=1e-12)


def test_objectives_on_hand_made_trajectories():
    T = 10
    states = np.zeros((4, T + 1, 4))
    states[:, :, 2] = 0.1                       # all tilted by 0.1 rad, inside the limits
    states[1, 4:, 2] = 1.0                      # fails at s_4 -> survives 3 steps
    states[2, 6:] = np.nan                      # non-finite from s_6 -> survives 5 steps
    states[3, -1, 2] = 0.3                      # survives, larger final state
    forces = np.full((4, T), 2.0)
    assert steps_survived(states).tolist() == [10, 3, 5, 10]
    step = 1.0 * 0.1**2 + 4.0                   # s'Qs + u'Ru per step
    J = trajectory_cost(states, forces, "lqr_cost")
    np.testing.assert_allclose(J, [10 * step, 3 * step + 7 * LOST_STEP_PENALTY, 5 * step + 5 * LOST_STEP_PENALTY,
                                   10 * step])
    assert np.all(np.isfinite(J))
    np.testing.assert_allclose(J[0], lqr_cost(states[0, :-1], forces[0]).sum())
    P = cost_to_go_matrix()
    tail = [s @ P @ s for s in states[:, -1]]
    np.testing.assert_allclose(trajectory_cost(states, forces, "lqr_cost_to_go"),
                               J + np.array([tail[0], 0, 0, tail[3]]))
    np.testing.assert_array_equal(trajectory_cost(states, forces, "survival"), [-10, -3, -5, -10])
    with pytest.raises(ValueError, match="unknown objective 'reward'.*lqr_cost"):
        trajectory_cost(states, forces, "reward")


def test_exploding_states_give_a_finite_cost():
    pop = np.zeros((2, 31))
    pop[:, 30] = [0.0, 1e300]                   # output bias: one huge constant force
    J = population_cost(pop, np.array([0.0, 0.0, 0.01, 0.0]), 0, "lqr_cost_to_go", horizon=50)
    assert np.all(np.isfinite(J)) and J[1] >= LOST_STEP_PENALTY * 49


@pytest.mark.parametrize("objective", ["lqr_cost_to_go", "lqr_cost", "survival"])
def test_tiny_budget_improves_on_the_initial_mean(objective):
    res = search_policy(0, seed=3, objective=objective, **TINY)
    initial = population_cost(np.zeros((1, 31)), res.s0, 0, objective, horizon=60)[0]
    assert res.cost < initial
    assert res.theta.shape == (31,) and res.iterations == 4 and res.evaluations == 32
    np.testing.assert_allclose(population_cost(res.theta[None], res.s0, 0, objective, horizon=60)[0], res.cost)


def test_same_seed_same_result_and_no_global_side_effect(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    a, b = search_policy(1, 7, **TINY), search_policy(1, 7, **TINY)
    np.testing.assert_array_equal(a.theta, b.theta)
    np.testing.assert_array_equal(a.s0, b.s0)
    assert a.cost == b.cost
    np.testing.assert_array_equal(np.random.get_state()[1], before)
    c = search_policy(1, 8, **TINY)
    assert not np.array_equal(a.s0, c.s0) and not np.array_equal(a.theta, c.theta)
    assert np.all(np.abs(a.s0) <= 0.05)
    assert list(tmp_path.iterdir()) == []       # pycma wrote no log files


def test_lockstep_runs_equal_lone_runs_and_given_s0_is_used():
    s0s = [np.array([0.0, 0.0, 0.02, 0.0]), np.array([0.01, 0.0, -0.03, 0.0]), np.array([0.0, 0.1, 0.0, 0.0])]
    together = search_policies(0, [4, 5, 6], s0s=s0s, **TINY)
    for seed, s0, res in zip([4, 5, 6], s0s, together):
        alone = search_policy(0, seed, s0=s0, **TINY)
        np.testing.assert_array_equal(res.s0, s0)
        np.testing.assert_array_equal(res.theta, alone.theta)
        assert res.cost == alone.cost


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="seed.*-1"):
        search_policy(0, -1, **TINY)
    with pytest.raises(ValueError, match="popsize=1"):
        search_policy(0, 0, popsize=1)
    with pytest.raises(ValueError, match="unknown objective"):
        search_policy(0, 0, objective="return")
    with pytest.raises(ValueError, match="unknown depth 4"):
        search_policy(4, 0, **TINY)


def test_anchor_class_is_relu_with_a_clipped_10n_force():
    from reprolib.policies.nn import cartpole_policy, forward
    rng = np.random.default_rng(3)
    theta, s = rng.normal(scale=3, size=(6, n_params(1))), rng.normal(size=(6, 4))
    raw = forward(theta, s, 1, activation="relu")
    np.testing.assert_allclose(cartpole_policy(theta, 1, "nn_anchor")(s), 10 * np.clip(raw, -1, 1))
    np.testing.assert_array_equal(cartpole_policy(theta, 1)(s), forward(theta, s, 1))
    with pytest.raises(ValueError, match="unknown NN policy class 'nn_relu'; allowed: nn, nn_anchor"):
        cartpole_policy(theta, 1, "nn_relu")


def test_anchor_search_is_full_cmaes_capped_at_maxfevals():
    from reprolib.policies.cmaes import search_policies
    results = search_policies(0, [5, 6], objective="lqr_cost", policy="nn_anchor", horizon=40,
                              cma_options={"maxfevals": 60})
    popsize = 4 + int(3 * np.log(n_params(0)))           # pycma's default population
    for r in results:
        assert r.evaluations <= 60 + popsize and r.evaluations % popsize == 0
    again = search_policies(0, [6], objective="lqr_cost", policy="nn_anchor", horizon=40, cma_options={"maxfevals": 60})
    np.testing.assert_array_equal(results[1].theta, again[0].theta)
