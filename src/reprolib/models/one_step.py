"""One-step dynamics model of R1 section 6.1: an MLP ``(s_t, a_t) -> s_{t+1} - s_t``, rolled out by
feeding each prediction back (compounding error). Also the pieces both R1 models share: dataset
checks, the MLP, seeded training with a divergence check.

Dataset (dict of arrays, in the environment's units)
----------------------------------------------------
``theta (n, P)`` policy parameters, ``initial_states (n, S)`` (= ``states[:, 0]``),
``states (n, T+1, S)`` = s_0..s_T, and ``actions`` either ``(n, T)`` (one scalar action per step) or
``(n, T, A)`` (an action vector). The state dimension S and the action shape are taken from the data:
the cartpole has S = 4 and scalar forces in N, ``actions (n, T)``; the 5-joint reacher S = 21 and
``actions (n, T, 5)`` (normalised torques). The one-step model uses ``states`` and ``actions`` only.

Model (anchor: mbrl-lib's deterministic variant)
-----------------------------------------------
Inputs ``[s_t, a_t]`` (S + A features: the state, then the action, A = 1 for scalar actions; 5 on the
cartpole) and targets ``s_{t+1} - s_t`` (S) are z-scored with statistics of the training transitions;
the model keeps the action shape it was trained on (``()`` or ``(A,)``) and refuses other shapes in its
rollouts. MSE loss in the normalised target space; Adam on shuffled minibatches.
Default 2 hidden layers of 200 ReLU units, 60 epochs of batch 256 (about 6k Adam steps on R1's
100 x 250 transitions). Weights are float32; rollouts accumulate the state in float64 and add the
predicted delta, so an exact delta reproduces the data to float64 round-off.

Determinism: :func:`train_one_step` seeds weight init (``torch.manual_seed`` inside a forked RNG
scope, so the global torch RNG is untouched) and minibatch order (a ``torch.Generator``), and runs
with ``config.num_threads`` torch threads (default 1, restored afterwards): same seed and thread
count give bitwise-identical weights on one machine/torch build.

Divergence: a non-finite training loss (or non-finite weights at the end) raises
:class:`TrainingDiverged` naming epoch and step. Rollouts never clip or stop: once a prediction
overflows, inf/NaN is kept in the returned states (float32 weights overflow near 3.4e38).
"""
from __future__ import annotations

import dataclasses
from typing import Callable, Protocol

import numpy as np
import torch
from torch import nn

from ..common.torch_training import TrainingDiverged, check_finite_loss, check_finite_weights, seeded_torch  # noqa: F401
from .normalize import Standardizer

ACTIVATIONS = {"relu": nn.ReLU, "tanh": nn.Tanh, "silu": nn.SiLU}


def check_dataset(dataset: dict, need: tuple[str, ...]) -> dict:
    """Validate the R1 dataset dict and return the ``need``-ed arrays as float64 NumPy arrays.

    Checks shapes (``states (n, T+1, S)`` with S >= 1, ``actions (n, T)`` or ``(n, T, A)`` with A >= 1,
    ``theta (n, P)`` with P >= 1, ``initial_states (n, S)`` equal to ``states[:, 0]``) and that every
    array is finite.
    """
    allowed = ("states", "actions", "theta", "initial_states")
    unknown = [k for k in need if k not in allowed]
    if unknown:
        raise ValueError(f"unknown dataset keys {unknown}; allowed: {', '.join(allowed)}")
    missing = [k for k in set(need) | {"states"} if k not in dataset]
    if missing:
        raise KeyError(f"dataset lacks {sorted(missing)}; it has {sorted(dataset)}")
    out = {k: np.asarray(dataset[k], dtype=float) for k in set(need) | {"states"}}
    states = out["states"]
    if states.ndim != 3 or states.shape[2] < 1 or states.shape[1] < 2 or states.shape[0] < 1:
        raise ValueError(f"states must be (n >= 1, T+1 >= 2, S >= 1), got {states.shape}")
    n, T, S = states.shape[0], states.shape[1] - 1, states.shape[2]
    for key, arr in out.items():
        if key == "initial_states" and arr.shape != (n, S):
            raise ValueError(f"initial_states must be {(n, S)} to match states {states.shape}, got {arr.shape}")
        if key == "actions" and not (arr.shape == (n, T) or (arr.ndim == 3 and arr.shape[:2] == (n, T)
                                                              and arr.shape[2] >= 1)):
            raise ValueError(f"actions must be {(n, T)} or ({n}, {T}, A >= 1) to match states {states.shape}, "
                             f"got {arr.shape}")
        if key == "theta" and (arr.ndim != 2 or arr.shape[0] != n or arr.shape[1] < 1):
            raise ValueError(f"theta must be (n={n}, P >= 1), got {arr.shape}")
        bad = ~np.isfinite(arr)
        if bad.any():
            raise ValueError(f"dataset[{key!r}] has {int(bad.sum())} non-finite values")
    if "initial_states" in out and not np.array_equal(out["initial_states"], states[:, 0]):
        raise ValueError("initial_states differs from states[:, 0]")
    return {k: out[k] for k in need}


class MLP(nn.Module):
    """Fully connected net ``in_dim -> hidden... -> out_dim`` with an activation after each hidden layer."""

    def __init__(self, in_dim: int, out_dim: int, hidden: tuple[int, ...], activation: str = "relu"):
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(f"unknown activation {activation!r}; allowed: {', '.join(ACTIVATIONS)}")
        if any(h < 1 for h in hidden):
            raise ValueError(f"hidden sizes must be >= 1, got {hidden}")
        layers, d = [], in_dim
        for h in hidden:
            layers += [nn.Linear(d, h), ACTIVATIONS[activation]()]
            d = h
        layers.append(nn.Linear(d, out_dim))
        self.layers = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x)


def check_training_config(config) -> None:
    """Shared checks of the optimiser fields of a model config."""
    if not config.lr > 0:
        raise ValueError(f"lr must be > 0, got {config.lr}")
    if config.epochs < 1 or config.batch_size < 1:
        raise ValueError(f"epochs and batch_size must be >= 1, got {config.epochs}, {config.batch_size}")
    if config.weight_decay < 0:
        raise ValueError(f"weight_decay must be >= 0, got {config.weight_decay}")
    if config.num_threads is not None and config.num_threads < 1:
        raise ValueError(f"num_threads must be >= 1 or None, got {config.num_threads}")


def fit_regression(net: nn.Module, X: torch.Tensor, Y: torch.Tensor, config, generator: torch.Generator,
                   label: str) -> list[float]:
    """Adam on shuffled minibatches of MSE(net(X), Y); returns the per-epoch mean training loss.

    Raises :class:`TrainingDiverged` at the first non-finite minibatch loss, or if any weight is
    non-finite after the last step.
    """
    opt = torch.optim.Adam(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    n, losses = X.shape[0], []
    net.train()
    for epoch in range(config.epochs):
        perm, total = torch.randperm(n, generator=generator), 0.0
        for step, start in enumerate(range(0, n, config.batch_size)):
            idx = perm[start:start + config.batch_size]
            loss = torch.mean((net(X[idx]) - Y[idx]) ** 2)
            value = loss.item()
            check_finite_loss(value, label, epoch, step, config.lr)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += value * idx.numel()
        losses.append(total / n)
    check_finite_weights(net, label, config.epochs - 1, config.lr)
    net.eval()
    return losses


@dataclasses.dataclass(frozen=True)
class OneStepConfig:
    """Architecture and optimiser of the one-step model (defaults as in the module docstring)."""

    hidden: tuple[int, ...] = (200, 200)
    activation: str = "relu"
    lr: float = 1e-3
    epochs: int = 60
    batch_size: int = 256
    weight_decay: float = 0.0
    num_threads: int | None = 1     # torch threads while training; None keeps the current setting

    def __post_init__(self):
        check_training_config(self)
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"unknown activation {self.activation!r}; allowed: {', '.join(ACTIVATIONS)}")


class DeltaModel(Protocol):
    """Anything with ``predict_delta(states (N, S), actions (N,) or (N, A)) -> (N, S)`` in raw units
    (float64 tensors). Optional attributes ``state_dim`` (S) and ``action_shape`` (``()`` or ``(A,)``),
    when present, are checked by the rollouts."""

    def predict_delta(self, states: torch.Tensor, actions: torch.Tensor) -> torch.Tensor: ...


class OneStepModel(nn.Module):
    """MLP on z-scored ``[s_t, a_t]`` (S + A features) predicting the z-scored delta ``s_{t+1} - s_t`` (S).

    S and A are read from the fitted scalers (``out_scaler`` has S features, ``in_scaler`` S + A);
    ``action_shape`` is ``()`` for scalar actions or ``(A,)``; None means ``()`` if A == 1 else ``(A,)``.
    """

    def __init__(self, config: OneStepConfig, in_scaler: Standardizer, out_scaler: Standardizer,
                 action_shape: tuple[int, ...] | None = None):
        super().__init__()
        self.config, self.in_scaler, self.out_scaler = config, in_scaler, out_scaler
        self.state_dim = out_scaler.n_features
        self.action_dim = in_scaler.n_features - self.state_dim
        if self.action_dim < 1:
            raise ValueError(f"in_scaler has {in_scaler.n_features} features, out_scaler {self.state_dim}: "
                             f"need S + A inputs with A >= 1")
        if action_shape is None:
            action_shape = () if self.action_dim == 1 else (self.action_dim,)
        self.action_shape = tuple(int(v) for v in action_shape)
        if self.action_shape not in ((), (self.action_dim,)) or (self.action_shape == () and self.action_dim != 1):
            raise ValueError(f"action_shape {self.action_shape} does not fit A = {self.action_dim} action inputs")
        self.net = MLP(self.state_dim + self.action_dim, self.state_dim, config.hidden, config.activation)
        self.train_losses: list[float] = []  # per-epoch mean loss, normalised target units

    def predict_delta(self, states: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Raw ``s_{t+1} - s_t`` for raw ``states (N, S)`` and ``actions (N, *action_shape)`` (float64 out)."""
        n = states.shape[0]
        if tuple(states.shape) != (n, self.state_dim) or tuple(actions.shape) != (n, *self.action_shape):
            raise ValueError(f"predict_delta needs states ({n}, {self.state_dim}) and actions "
                             f"{(n, *self.action_shape)}, got {tuple(states.shape)} and {tuple(actions.shape)}")
        dtype = next(self.net.parameters()).dtype
        x = torch.cat([states, actions.reshape(n, self.action_dim)], dim=1).to(torch.float64)
        with torch.no_grad():
            z = self.net(self.in_scaler.transform(x).to(dtype))
        return self.out_scaler.inverse(z.to(torch.float64))


def train_one_step(dataset: dict, config: OneStepConfig = OneStepConfig(), seed: int = 0) -> OneStepModel:
    """Fit a :class:`OneStepModel` on every transition ``(s_t, a_t, s_{t+1})`` of ``dataset``
    (``actions (n, T)`` or ``(n, T, A)``; the model keeps that action shape)."""
    data = check_dataset(dataset, ("states", "actions"))
    s, a = data["states"], data["actions"]
    n, T, S = s.shape[0], s.shape[1] - 1, s.shape[2]
    x = np.concatenate([s[:, :-1].reshape(-1, S), a.reshape(n * T, -1)], axis=1)
    y = (s[:, 1:] - s[:, :-1]).reshape(-1, S)
    in_scaler, out_scaler = Standardizer().fit(x), Standardizer().fit(y)
    X = torch.as_tensor(in_scaler.transform(x), dtype=torch.float32)
    Y = torch.as_tensor(out_scaler.transform(y), dtype=torch.float32)
    with seeded_torch(seed, config.num_threads):
        model = OneStepModel(config, in_scaler, out_scaler, a.shape[2:])
        gen = torch.Generator().manual_seed(seed)
        model.train_losses = fit_regression(model.net, X, Y, config, gen, "one-step model")
    return model


def _initial_states(model, s0) -> torch.Tensor:
    """``s0`` as a float64 ``(N, S)`` tensor; S must match ``model.state_dim`` where the model has one."""
    s = torch.as_tensor(np.asarray(s0, dtype=float))
    want = getattr(model, "state_dim", None)
    if s.ndim != 2 or s.shape[1] < 1 or (want is not None and s.shape[1] != want):
        raise ValueError(f"s0 must be (N, {'S >= 1' if want is None else want}), got {tuple(s.shape)}")
    return s


def _action_shapes(model, n: int) -> str:
    """The action shapes ``model`` accepts for ``n`` rows, in words (for error messages)."""
    want = getattr(model, "action_shape", None)
    return f"{(n, *want)}" if want is not None else f"({n},) or ({n}, A >= 1)"


def rollout_open_loop(model: DeltaModel, s0, actions) -> np.ndarray:
    """Feed predictions back under the logged actions: ``s0 (N, S)``, ``actions (N, T)`` or ``(N, T, A)``
    (as the model was trained) -> ``(N, T+1, S)``.

    Slot 0 holds ``s0``; inf/NaN from a diverging model stay in the output.
    """
    s = _initial_states(model, s0)
    n, S = s.shape
    a = torch.as_tensor(np.asarray(actions, dtype=float))
    want = getattr(model, "action_shape", None)
    if (a.ndim not in (2, 3) or a.shape[0] != n or (a.ndim == 3 and a.shape[2] < 1)
            or (want is not None and tuple(a.shape[2:]) != tuple(want))):
        expected = f"({n}, T{''.join(f', {d}' for d in want)})" if want is not None else f"({n}, T) or ({n}, T, A >= 1)"
        raise ValueError(f"actions must be {expected} to match s0 {(n, S)}, got {tuple(a.shape)}")
    out = torch.empty((n, a.shape[1] + 1, S), dtype=torch.float64)
    out[:, 0] = s
    for t in range(a.shape[1]):
        out[:, t + 1] = out[:, t] + model.predict_delta(out[:, t], a[:, t])
    return out.numpy()


def rollout_closed_loop(model: DeltaModel, s0, policy: Callable[[np.ndarray], np.ndarray],
                        horizon: int) -> tuple[np.ndarray, np.ndarray]:
    """Roll the model with ``policy`` (NumPy states ``(N, S)`` -> actions ``(N,)`` or ``(N, A)``) in the loop.

    Returns predicted ``states (N, horizon+1, S)`` and the actions the policy chose, ``(N, horizon)`` or
    ``(N, horizon, A)``. The policy's action shape must be the model's (``action_shape``) where the model
    has one, else the same at every step. NumPy warnings from the policy on inf/NaN states are silenced;
    the values are kept.
    """
    if horizon < 0:
        raise ValueError(f"horizon must be >= 0, got {horizon}")
    s = _initial_states(model, s0)
    n, S = s.shape
    want = getattr(model, "action_shape", None)
    out = torch.empty((n, horizon + 1, S), dtype=torch.float64)
    chosen = None if want is None else torch.empty((n, horizon, *want), dtype=torch.float64)
    out[:, 0] = s
    for t in range(horizon):
        with np.errstate(all="ignore"):
            u = np.asarray(policy(out[:, t].numpy().copy()), dtype=float)
        if chosen is None and (u.shape == (n,) or (u.ndim == 2 and u.shape[0] == n and u.shape[1] >= 1)):
            chosen = torch.empty((n, horizon, *u.shape[1:]), dtype=torch.float64)   # model without action_shape
        if chosen is None or u.shape != (n, *chosen.shape[2:]):
            expected = _action_shapes(model, n) if chosen is None else f"{(n, *chosen.shape[2:])}"
            raise ValueError(f"policy must map states ({n}, {S}) to actions {expected}, got {u.shape} at step {t}")
        chosen[:, t] = torch.from_numpy(u)
        out[:, t + 1] = out[:, t] + model.predict_delta(out[:, t], chosen[:, t])
    if chosen is None:                                   # horizon 0 and no action_shape: scalar by default
        chosen = torch.empty((n, 0), dtype=torch.float64)
    return out.numpy(), chosen.numpy()
