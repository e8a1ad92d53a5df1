"""Trajectory-based dynamics model of R1 (Figure 2, section 5.2.2): ``(s_i, j - i, theta) -> s_j``.

States are ``(n, T+1, S)`` for any state dimension S >= 1, taken from the data (cartpole S = 4,
reacher S = 21); ``theta (n, P)``. The network input is ``[s_i (S), j - i (1), theta (P)]`` and its
output ``s_j (S)``; actions are not used.

Training samples
----------------
- ``all_pairs=False`` (R1 as written): for each training trajectory the inputs ``(s_0, t, theta)``
  with targets ``s_t``, t = 1..T.
- ``all_pairs=True`` (the reference implementation): every pair ``0 <= i < j <= T`` of each
  trajectory, input ``(s_i, j - i, theta)``, target ``s_j``, each pair kept independently with
  probability ``pair_fraction`` (default 0.05; a ``np.random.default_rng`` stream of the seed).
- ``max_samples`` (default None: all): if more samples than that were built, a random subset of
  ``max_samples`` of them (without replacement, drawn from the same stream after the thinning) is kept --
  the reference implementation's ``max_size`` cap (its cartpole recipe: 5 % of the pairs, at most 50k).

The time input is the horizon ``j - i`` in control steps (not seconds). Each input block has its own
scaler fitted on the training samples: states z-scored, time and theta min-max to [-1, 1]; the
output (absolute state ``s_j``) is z-scored -- the reference's cartpole choices. MSE loss in the
normalised output space, Adam on shuffled minibatches; default MLP 3 x 250 ReLU (the reference),
30 epochs of batch 256.

"No-policy" test (R1 section 6.3, ``zero_theta=True``): by default (``zero_in="raw"``) the RAW policy
parameters are set to zero and then pass through the fitted theta scaler, as zeroing the parameters
"before inputting them into the dynamics model" means; raw zero is generally not zero after min-max
scaling (for LQR gains K* scaled by U(0.5, 1.5) it maps to about +-2, outside the training range
[-1, 1]). ``zero_in="scaled"`` is the other reading: the SCALED theta input is zero, i.e. the raw
parameters are the midpoint of their training range (:func:`scaled_zero_theta`).

Seeding, thread count and :class:`~reprolib.models.one_step.TrainingDiverged` follow
:mod:`reprolib.models.one_step`. Predictions keep inf/NaN.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import torch
from torch import nn

from .normalize import SCALER_KINDS, Scaler, make_scaler
from .one_step import ACTIVATIONS, MLP, check_dataset, check_training_config, fit_regression, seeded_torch

PREDICT_CHUNK = 65536  # rows per forward pass in predict()


@dataclasses.dataclass(frozen=True)
class TrajectoryConfig:
    """Architecture, sampling and optimiser of the trajectory-based model (see module docstring)."""

    hidden: tuple[int, ...] = (250, 250, 250)
    activation: str = "relu"
    lr: float = 1e-3
    epochs: int = 30
    batch_size: int = 256
    weight_decay: float = 0.0
    all_pairs: bool = False
    pair_fraction: float = 0.05       # used only with all_pairs=True
    max_samples: int | None = None    # keep at most this many samples (random subset); None keeps all
    state_scaler: str = "standard"    # on s_i inputs
    time_scaler: str = "minmax"       # on j - i, onto [-1, 1]
    theta_scaler: str = "minmax"      # on theta, onto [-1, 1]
    output_scaler: str = "standard"   # on the s_j targets
    num_threads: int | None = 1       # torch threads while training; None keeps the current setting

    def __post_init__(self):
        check_training_config(self)
        if self.activation not in ACTIVATIONS:
            raise ValueError(f"unknown activation {self.activation!r}; allowed: {', '.join(ACTIVATIONS)}")
        if not 0 < self.pair_fraction <= 1:
            raise ValueError(f"pair_fraction must be in (0, 1], got {self.pair_fraction}")
        if self.max_samples is not None and self.max_samples < 1:
            raise ValueError(f"max_samples must be >= 1 or None, got {self.max_samples}")
        for name in ("state_scaler", "time_scaler", "theta_scaler", "output_scaler"):
            if getattr(self, name) not in SCALER_KINDS:
                raise ValueError(f"{name}={getattr(self, name)!r}; allowed: {', '.join(SCALER_KINDS)}")


class TrajectoryModel(nn.Module):
    """MLP on scaled ``[s_i (S), j - i (1), theta (P)]`` predicting the scaled absolute state ``s_j (S)``.

    S (``state_dim``) is read from the fitted ``scalers["output"]`` (and must match ``scalers["state"]``).
    """

    def __init__(self, config: TrajectoryConfig, n_theta: int, scalers: dict[str, Scaler]):
        super().__init__()
        self.config, self.n_theta, self.scalers = config, n_theta, scalers
        self.state_dim = scalers["output"].n_features
        if scalers["state"].n_features != self.state_dim:
            raise ValueError(f"state scaler has {scalers['state'].n_features} features, output scaler {self.state_dim}")
        self.net = MLP(self.state_dim + 1 + n_theta, self.state_dim, config.hidden, config.activation)
        self.train_losses: list[float] = []  # per-epoch mean loss, normalised output units

    def encode(self, s_i: np.ndarray, dt: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """Scaled network input ``(M, S + 1 + P)`` from raw ``s_i (M, S)``, ``dt (M,)`` steps, ``theta (M, P)``."""
        sc = self.scalers
        return np.concatenate([sc["state"].transform(s_i), sc["time"].transform(dt.reshape(-1, 1)),
                               sc["theta"].transform(theta)], axis=1)

    def predict_states(self, s_i, dt, theta) -> np.ndarray:
        """Raw ``s_j (M, S)`` (float64) for raw inputs as in :meth:`encode`; inf/NaN pass through."""
        s_i, dt, theta = (np.asarray(v, dtype=float) for v in (s_i, dt, theta))
        dtype = next(self.net.parameters()).dtype
        out = np.empty((s_i.shape[0], self.state_dim))
        with np.errstate(all="ignore"), torch.no_grad():
            x = self.encode(s_i, dt, theta)
            for start in range(0, x.shape[0], PREDICT_CHUNK):
                z = self.net(torch.as_tensor(x[start:start + PREDICT_CHUNK], dtype=dtype))
                out[start:start + PREDICT_CHUNK] = self.scalers["output"].inverse(z.to(torch.float64).numpy())
        return out


def training_samples(states: np.ndarray, theta: np.ndarray, config: TrajectoryConfig,
                     rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Raw ``(s_i (M, S), dt (M,), theta (M, P), s_j (M, S))`` training samples from ``states (n, T+1, S)``
    and ``theta (n, P)`` (see module docstring)."""
    n, T1, _ = states.shape
    if config.all_pairs:
        i, j = np.triu_indices(T1, k=1)                 # all 0 <= i < j <= T
        keep = rng.random((n, i.size)) < config.pair_fraction
        traj, pair = np.nonzero(keep)
        if traj.size == 0:
            raise ValueError(f"pair_fraction={config.pair_fraction} kept no pairs of {n * i.size}; raise it")
        i, j = i[pair], j[pair]
    else:
        traj = np.repeat(np.arange(n), T1 - 1)
        i = np.zeros(traj.size, dtype=int)
        j = np.tile(np.arange(1, T1), n)
    if config.max_samples is not None and traj.size > config.max_samples:
        keep = np.sort(rng.choice(traj.size, size=config.max_samples, replace=False))
        traj, i, j = traj[keep], i[keep], j[keep]
    return states[traj, i], (j - i).astype(float), theta[traj], states[traj, j]


def train_trajectory(dataset: dict, config: TrajectoryConfig = TrajectoryConfig(), seed: int = 0) -> TrajectoryModel:
    """Fit a :class:`TrajectoryModel` on ``dataset`` (needs ``states`` and ``theta``)."""
    data = check_dataset(dataset, ("states", "theta"))
    rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))  # pair thinning stream
    s_i, dt, theta, s_j = training_samples(data["states"], data["theta"], config, rng)
    scalers = {
        "state": make_scaler(config.state_scaler).fit(s_i),
        "time": make_scaler(config.time_scaler).fit(dt.reshape(-1, 1)),
        "theta": make_scaler(config.theta_scaler).fit(theta),
        "output": make_scaler(config.output_scaler).fit(s_j),
    }
    with seeded_torch(seed, config.num_threads):
        model = TrajectoryModel(config, theta.shape[1], scalers)
        X = torch.as_tensor(model.encode(s_i, dt, theta), dtype=torch.float32)
        Y = torch.as_tensor(scalers["output"].transform(s_j), dtype=torch.float32)
        gen = torch.Generator().manual_seed(seed)
        model.train_losses = fit_regression(model.net, X, Y, config, gen, "trajectory model")
    return model


ZERO_IN = ("raw", "scaled")


def scaled_zero_theta(model: TrajectoryModel) -> np.ndarray:
    """The raw policy parameters ``(P,)`` whose scaled input is zero: the midpoint of the training range
    for the min-max theta scaler (the mean for a z-scoring one)."""
    return np.asarray(model.scalers["theta"].inverse(np.zeros((1, model.n_theta))), dtype=float)[0]


def predict(model: TrajectoryModel, s0, theta, T: int, zero_theta: bool = False, zero_in: str = "raw") -> np.ndarray:
    """Predicted trajectories ``(n, T+1, S)`` from ``s0 (n, S)`` and ``theta (n, P)``; slot 0 is ``s0``.

    ``zero_theta=True`` is R1's "no-policy" test: ``zero_in="raw"`` (default) zeroes the raw policy
    parameters before scaling, ``zero_in="scaled"`` makes the scaled input zero (:func:`scaled_zero_theta`).
    """
    s0, theta = np.asarray(s0, dtype=float), np.asarray(theta, dtype=float)
    if s0.ndim != 2 or s0.shape[1] != model.state_dim:
        raise ValueError(f"s0 must be (n, S={model.state_dim}), got {s0.shape}")
    if theta.shape != (s0.shape[0], model.n_theta):
        raise ValueError(f"theta must be (n={s0.shape[0]}, P={model.n_theta}), got {theta.shape}")
    if T < 0:
        raise ValueError(f"T must be >= 0, got {T}")
    if zero_in not in ZERO_IN:
        raise ValueError(f"unknown zero_in {zero_in!r}; allowed: {', '.join(ZERO_IN)}")
    n = s0.shape[0]
    if zero_theta:
        theta = np.zeros_like(theta) if zero_in == "raw" else np.broadcast_to(scaled_zero_theta(model), theta.shape)
    out = np.empty((n, T + 1, model.state_dim))
    out[:, 0] = s0
    if T > 0:
        t = np.tile(np.arange(1, T + 1, dtype=float), n)
        rows = np.repeat(np.arange(n), T)
        out[:, 1:] = model.predict_states(s0[rows], t, theta[rows]).reshape(n, T, model.state_dim)
    return out


def train_ensemble(dataset: dict, config: TrajectoryConfig = TrajectoryConfig(), seeds=(0, 1, 2, 3, 4),
                   bootstrap: bool = False) -> list[TrajectoryModel]:
    """One :class:`TrajectoryModel` per seed (R1 future work 7.3 suggests >= 5 members).

    Members differ by init, minibatch order and pair thinning; with ``bootstrap=True`` each also
    trains on the trajectories resampled with replacement (``default_rng([seed, 2])``).
    """
    seeds = [int(s) for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be non-empty and distinct, got {seeds}")
    members = []
    for seed in seeds:
        data = dataset
        if bootstrap:
            n = np.asarray(dataset["states"]).shape[0]
            pick = np.random.default_rng(np.random.SeedSequence([seed, 2])).integers(0, n, n)
            data = {k: np.asarray(v)[pick] for k, v in dataset.items() if k in ("states", "theta", "initial_states")}
        members.append(train_trajectory(data, config, seed))
    return members


def predict_ensemble(models: list[TrajectoryModel], s0, theta, T: int,
                     zero_theta: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Member mean and spread (population std, ddof=0) of :func:`predict`, each ``(n, T+1, S)``."""
    if not models:
        raise ValueError("predict_ensemble needs at least one model")
    preds = np.stack([predict(m, s0, theta, T, zero_theta) for m in models])
    with np.errstate(invalid="ignore"):
        return preds.mean(axis=0), preds.std(axis=0)
