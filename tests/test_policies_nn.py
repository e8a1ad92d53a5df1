"""NN policies (parameter counts, flat layout, batched forward) and perturbed LQR gains."""
import numpy as np
import pytest

from reprolib.envs.cartpole import linearize
from reprolib.policies.nn import DEPTHS, flatten, forward, layer_sizes, make_policy, n_params, unflatten
from reprolib.policies.lqr import lqr_gain, sample_lqr_gains


@pytest.mark.parametrize("depth, count", [(0, 31), (1, 61), (3, 121), (5, 181)])
def test_parameter_counts(depth, count):
    assert n_params(depth) == count
    assert layer_sizes(depth) == [4] + [5] * (depth + 1) + [1]
    assert sum(W.size + b.size for W, b in unflatten(np.zeros(count), depth)) == count


def test_unknown_depth_names_allowed_values():
    with pytest.raises(ValueError, match=r"unknown depth 2.*0, 1, 3, 5"):
        n_params(2)


def test_flat_layout_is_W_row_major_then_b_per_layer():
    theta = np.arange(31.0)
    (W1, b1), (W2, b2) = unflatten(theta, 0)
    assert W1.shape == (5, 4) and b1.shape == (5,) and W2.shape == (1, 5) and b2.shape == (1,)
    assert W1[0, 1] == 1 and W1[1, 0] == 4 and b1[0] == 20 and W2[0, 4] == 29 and b2[0] == 30
    np.testing.assert_array_equal(flatten(unflatten(theta, 0)), theta)
    pop = np.random.default_rng(0).normal(size=(3, 61))
    np.testing.assert_array_equal(flatten(unflatten(pop, 1)), pop)


def test_depth0_forward_is_the_written_out_network():
    rng = np.random.default_rng(1)
    theta, s = rng.normal(size=31), rng.normal(size=(7, 4))
    (W1, b1), (W2, b2) = unflatten(theta, 0)
    expected = np.array([W2 @ np.tanh(W1 @ si + b1) + b2 for si in s])[:, 0]
    np.testing.assert_allclose(forward(theta, s, 0), expected, rtol=1e-12)


@pytest.mark.parametrize("depth", DEPTHS)
def test_batched_forward_equals_per_theta_loop(depth):
    rng = np.random.default_rng(depth)
    pop, s = rng.normal(size=(9, n_params(depth))), rng.normal(scale=0.3, size=(9, 4))
    loop = np.array([forward(pop[j], s[j:j + 1], depth)[0] for j in range(9)])
    np.testing.assert_allclose(forward(pop, s, depth), loop, rtol=1e-12, atol=1e-12)
    # one theta for every state == a population of copies of it
    np.testing.assert_allclose(forward(pop[0], s, depth), forward(np.tile(pop[0], (9, 1)), s, depth), rtol=1e-12)
    np.testing.assert_array_equal(make_policy(pop, depth)(s), forward(pop, s, depth))


def test_forward_shape_errors():
    with pytest.raises(ValueError, match="P=61"):
        forward(np.zeros(31), np.zeros((2, 4)), 1)
    with pytest.raises(ValueError, match=r"shape \(N, 4\)"):
        forward(np.zeros(31), np.zeros(4), 0)
    with pytest.raises(ValueError, match="differ in N"):
        forward(np.zeros((3, 31)), np.zeros((2, 4)), 0)


def test_output_is_bounded_by_the_output_layer():
    rng = np.random.default_rng(2)
    theta = rng.normal(size=121)
    W, b = unflatten(theta, 3)[-1]
    u = forward(theta, rng.normal(scale=100, size=(50, 4)), 3)
    assert np.all(np.abs(u) <= np.abs(W).sum() + abs(b[0]) + 1e-12)


def test_sample_lqr_gains_shape_range_and_seeding():
    K = lqr_gain(*linearize())
    gains = sample_lqr_gains(K, 200, np.random.default_rng(3))
    assert gains.shape == (200, 1, 4)
    factors = gains / K
    assert factors.min() >= 0.5 and factors.max() < 1.5
    assert factors.min() < 0.6 and factors.max() > 1.4  # element-wise, spread over the range
    assert np.std(factors[:, 0, 0] - factors[:, 0, 1]) > 0.1  # independent per element
    np.testing.assert_array_equal(gains, sample_lqr_gains(K, 200, np.random.default_rng(3)))
    assert not np.array_equal(gains, sample_lqr_gains(K, 200, np.random.default_rng(4)))
    narrow = sample_lqr_gains(K, 10, np.random.default_rng(0), low=0.9, high=1.1) / K
    assert narrow.min() >= 0.9 and narrow.max() < 1.1
    with pytest.raises(ValueError, match="low=2"):
        sample_lqr_gains(K, 3, np.random.default_rng(0), low=2, high=1)

