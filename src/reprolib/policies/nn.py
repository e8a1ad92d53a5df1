"""Neural-network state-feedback policies of report R1 (section 5.2): ``u = pi_theta(s)``.

Architecture: ``n_inputs -> width -> (depth extra hidden layers of width) -> n_outputs``, the same
``activation`` on every hidden layer (``"tanh"``, the default, or ``"relu"``), a linear output.
``depth`` counts the EXTRA hidden layers, so depth 0 is ``4 -> 5 -> 1`` (31 parameters) and depth
1, 3, 5 give 61, 121, 181 parameters with R1's 4 cartpole states, width 5 and one output (the force
in N). With tanh units, ``|u| <= sum|W_out| + |b_out|``. The reacher (21 inputs) has 116, 146, 206,
266 parameters with one output (R1's counts: that one output drives all five torques) and 140, 170,
230, 290 with five.

Flat parameter layout (``theta``, shape ``(P,)``): layer by layer from the input, each layer as its
weight matrix ``W`` of shape ``(n_out, n_in)`` flattened row-major (C order, ``W[o, i]`` at
``o * n_in + i``) followed by its bias ``b`` of shape ``(n_out,)``; a layer computes
``W @ h + b``. A population is a stack ``(N, P)`` of such vectors.
"""
from __future__ import annotations

import numpy as np

DEPTHS = (0, 1, 3, 5)
ACTIVATIONS = {"tanh": np.tanh, "relu": lambda h: np.maximum(h, 0.0)}


def _check_depth(depth: int) -> None:
    if depth not in DEPTHS:
        raise ValueError(f"unknown depth {depth!r}; allowed: {', '.join(map(str, DEPTHS))}")


def layer_sizes(depth: int, n_inputs: int = 4, width: int = 5, n_outputs: int = 1) -> list[int]:
    """Unit counts from input to output, e.g. ``[4, 5, 5, 1]`` for depth 1."""
    _check_depth(depth)
    if n_inputs < 1 or width < 1 or n_outputs < 1:
        raise ValueError(f"n_inputs, width and n_outputs must be >= 1, got n_inputs={n_inputs}, width={width}, "
                         f"n_outputs={n_outputs}")
    return [n_inputs] + [width] * (depth + 1) + [n_outputs]


def n_params(depth: int, n_inputs: int = 4, width: int = 5, n_outputs: int = 1) -> int:
    """Number of weights and biases ``P`` (31, 61, 121, 181 for depth 0, 1, 3, 5 with defaults)."""
    sizes = layer_sizes(depth, n_inputs, width, n_outputs)
    return sum(o * (i + 1) for i, o in zip(sizes[:-1], sizes[1:]))


def unflatten(theta, depth: int, n_inputs: int = 4, width: int = 5,
              n_outputs: int = 1) -> list[tuple[np.ndarray, np.ndarray]]:
    """Flat ``theta (..., P)`` -> ``[(W (..., n_out, n_in), b (..., n_out)), ...]`` (views, input first)."""
    theta = np.asarray(theta, dtype=float)
    sizes = layer_sizes(depth, n_inputs, width, n_outputs)
    P = n_params(depth, n_inputs, width, n_outputs)
    if theta.ndim not in (1, 2) or theta.shape[-1] != P:
        raise ValueError(f"theta must have shape (P,) or (N, P) with P={P} for depth {depth}, got {theta.shape}")
    lead = theta.shape[:-1]
    layers, k = [], 0
    for n_in, n_out in zip(sizes[:-1], sizes[1:]):
        W = theta[..., k:k + n_out * n_in].reshape(lead + (n_out, n_in))
        k += n_out * n_in
        b = theta[..., k:k + n_out]
        k += n_out
        layers.append((W, b))
    return layers


def flatten(layers) -> np.ndarray:
    """Inverse of :func:`unflatten`: ``[(W, b), ...]`` -> ``theta (..., P)``."""
    parts = []
    for W, b in layers:
        W, b = np.asarray(W, dtype=float), np.asarray(b, dtype=float)
        parts += [W.reshape(W.shape[:-2] + (-1,)), b]
    return np.concatenate(parts, axis=-1)


def make_policy(theta, depth: int, n_inputs: int = 4, width: int = 5, n_outputs: int = 1,
                activation: str = "tanh"):
    """``states (N, n_inputs) -> outputs (N,)`` (one output) or ``(N, n_outputs)`` for fixed ``theta``
    (unflattened once, for rollouts)."""
    if activation not in ACTIVATIONS:
        raise ValueError(f"unknown activation {activation!r}; allowed: {', '.join(ACTIVATIONS)}")
    act = ACTIVATIONS[activation]
    theta = np.asarray(theta, dtype=float)
    layers = unflatten(theta, depth, n_inputs, width, n_outputs)
    population = theta.ndim == 2

    def policy(states):
        h = np.asarray(states, dtype=float)
        if h.ndim != 2 or h.shape[1] != n_inputs:
            raise ValueError(f"states must have shape (N, {n_inputs}), got {h.shape}")
        if population and h.shape[0] != theta.shape[0]:
            raise ValueError(f"population theta {theta.shape} and states {h.shape} differ in N")
        for idx, (W, b) in enumerate(layers):
            h = (np.einsum("noi,ni->no", W, h) if population else h @ W.T) + b
            if idx < len(layers) - 1:
                h = act(h)
        return h[:, 0] if n_outputs == 1 else h

    return policy


def forward(theta, states, depth: int, n_inputs: int = 4, width: int = 5, n_outputs: int = 1,
            activation: str = "tanh") -> np.ndarray:
    """Outputs ``u (N,)`` (or ``(N, n_outputs)``) for states ``(N, n_inputs)``.

    ``theta`` is one policy ``(P,)`` (applied to every state) or a population ``(N, P)`` (row j
    applied to state j); all N policies are evaluated at once, one einsum per layer.
    """
    return make_policy(theta, depth, n_inputs, width, n_outputs, activation)(states)


#: The cartpole's NN policy classes: ``"nn"`` (ours: tanh units, the output is the force in N, unbounded) and
#: ``"nn_anchor"`` (the anchor code's: ReLU units, force = 10 N x clip(output, -1, 1); issue 12's variant).
CARTPOLE_NN_CLASSES = {"nn": ("tanh", None), "nn_anchor": ("relu", 10.0)}


def cartpole_policy(theta, depth: int, policy: str = "nn"):
    """``states (N, 4) -> forces (N,)`` (N) of a cartpole NN policy class (:data:`CARTPOLE_NN_CLASSES`)."""
    if policy not in CARTPOLE_NN_CLASSES:
        raise ValueError(f"unknown NN policy class {policy!r}; allowed: {', '.join(CARTPOLE_NN_CLASSES)}")
    activation, force_limit = CARTPOLE_NN_CLASSES[policy]
    net = make_policy(theta, depth, activation=activation)
    if force_limit is None:
        return net
    return lambda states: force_limit * np.clip(net(states), -1.0, 1.0)
