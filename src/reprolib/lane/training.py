"""Training of the lane surrogates (R2 section 3.1, open loop) and two closed-loop fixes.

:func:`train_surrogate`: Adam on shuffled minibatches of windows (:class:`~reprolib.lane.windows.Windows`),
MSE between the model's scaled deltas and the scaled true deltas (the model's own
:class:`~reprolib.lane.windows.Scaler`), averaged over samples, robots, the ``m`` future steps and the
3 components. The validation loss is the same open-loop MSE on ``val_windows`` (no noise, one step).

"Beyond" options (R2 section 3.4 blames the closed-loop failure on accumulated errors pushing the
inputs off the training distribution):

- ``noise_std > 0`` — **noise injection** (the "noisy inputs" of DART, Laskey et al. 2017, as used for
  learned simulators by Sanchez-Gonzalez et al. 2020): each training history gets a Gaussian random
  walk added to its raw poses (x, y in m and theta in rad alike), with increments of std
  ``noise_std / sqrt(n)`` so the last pose is off by std ``noise_std``; the *first* target delta is
  corrected to lead from the noisy last pose back to the true next pose (``dtheta`` wrapped), so the
  model learns to steer back onto the data rather than only to tolerate noise. Later target deltas are
  the true ones. Drawn from the training generator (seeded).
- ``rollout_steps = k > 1`` — **multi-step rollout loss** (backpropagation through the model's own
  predictions): from each window's true history the model is stepped ``k`` times, each time feeding its
  first predicted delta back (:func:`~reprolib.lane.windows.shift_history`, as in closed loop); step
  ``j`` is scored against the true deltas ``j .. j+m-1``, and the loss is the mean over the ``k``
  steps. Gradients flow through the fed-back poses. Needs windows with ``n_future >= m + k - 1``.

Determinism: minibatch order and noise come from ``torch.Generator().manual_seed(seed)``, and the
whole call runs under ``torch.manual_seed(seed)`` in a forked RNG scope with ``num_threads`` torch
threads (default 1; the global RNG and thread count are restored), so the same initial weights
(:func:`~reprolib.lane.surrogates.make_surrogate` ``seed``), data and ``seed`` give bitwise-identical
trained weights on one machine and torch build.

Divergence: a non-finite minibatch loss (or weight at the end) raises
:class:`reprolib.common.torch_training.TrainingDiverged` naming the epoch and step.
"""
from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import torch

from reprolib.common.torch_training import check_finite_loss, check_finite_weights, seeded_torch

from .surrogates import Surrogate
from .windows import Windows, pose_features, shift_history


@dataclasses.dataclass(frozen=True)
class TrainingRecord:
    """Per-epoch mean losses (scaled-target MSE), wall seconds and the settings of one training."""

    train_loss: tuple[float, ...]
    val_loss: tuple[float, ...]     # empty without validation windows
    seconds: float
    steps: int                       # Adam steps
    seed: int
    noise_std: float
    rollout_steps: int


def _check_args(model, train_windows, val_windows, epochs, lr, batch_size, seed, noise_std, rollout_steps,
                num_threads):
    if not isinstance(model, Surrogate):
        raise TypeError(f"model must be a reprolib.lane.surrogates.Surrogate, got {type(model).__name__}")
    for name, v in (("epochs", epochs), ("batch_size", batch_size), ("rollout_steps", rollout_steps)):
        if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1):
            raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    if not (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    if not (isinstance(lr, (int, float)) and math.isfinite(lr) and lr > 0):
        raise ValueError(f"lr must be a finite number > 0, got {lr!r}")
    if not (isinstance(noise_std, (int, float)) and math.isfinite(noise_std) and noise_std >= 0):
        raise ValueError(f"noise_std must be a finite number >= 0, got {noise_std!r}")
    if num_threads is not None and not (isinstance(num_threads, int) and num_threads >= 1):
        raise ValueError(f"num_threads must be an integer >= 1 or None, got {num_threads!r}")
    need_future = model.n_future + rollout_steps - 1
    for label, w, need in (("train_windows", train_windows, need_future), ("val_windows", val_windows, model.n_future)):
        if w is None and label == "val_windows":
            continue
        if not isinstance(w, Windows):
            raise TypeError(f"{label} must be reprolib.lane.windows.Windows, got {type(w).__name__}")
        if w.n_samples == 0:
            raise ValueError(f"{label} is empty")
        if w.n_past != model.n_past:
            raise ValueError(f"{label} have n_past={w.n_past}, the model needs {model.n_past}")
        if w.n_future < need:
            raise ValueError(f"{label} have n_future={w.n_future}, need >= {need} (model m={model.n_future}"
                             + (f", rollout_steps={rollout_steps})" if label == "train_windows" else ")"))
        if model.fixed_robots and w.n_robots != model.n_robots:
            raise ValueError(f"{label} have {w.n_robots} robots, the model needs {model.n_robots}")
        if not (np.all(np.isfinite(w.past)) and np.all(np.isfinite(w.target))):
            raise ValueError(f"{label} contain non-finite poses or deltas")


def _perturb(past: torch.Tensor, target: torch.Tensor, noise_std: float, gen: torch.Generator):
    """Random-walk noise on the raw history and the corrected first target (module docstring)."""
    n = past.shape[2]
    steps = torch.randn(past.shape, generator=gen, dtype=past.dtype) * (noise_std / math.sqrt(n))
    noise = torch.cumsum(steps, dim=2)
    noisy = past + noise
    noisy[..., 2] = torch.remainder(noisy[..., 2] + torch.pi, 2.0 * torch.pi) - torch.pi
    target = target.clone()
    first = target[:, :, 0] - noise[:, :, -1]
    first[..., 2] = torch.remainder(first[..., 2] + torch.pi, 2.0 * torch.pi) - torch.pi
    target[:, :, 0] = first
    return noisy, target


def _loss(model: Surrogate, past: torch.Tensor, target: torch.Tensor, rollout_steps: int) -> torch.Tensor:
    """Mean over rollout steps of the scaled-target MSE; ``past`` raw poses in the model dtype."""
    sc, m = model.scaler, model.n_future
    total = 0.0
    for j in range(rollout_steps):
        pred = model(sc.transform_history(pose_features(past)))
        total = total + torch.mean((pred - sc.transform_targets(target[:, :, j:j + m])) ** 2)
        if j + 1 < rollout_steps:
            past = shift_history(past, sc.inverse_targets(pred[:, :, 0]))
    return total / rollout_steps


def _validation_loss(model: Surrogate, w: Windows, batch_size: int) -> float:
    past = torch.as_tensor(w.past, dtype=model.dtype)
    target = torch.as_tensor(w.target[:, :, :model.n_future], dtype=model.dtype)
    total = 0.0
    with torch.no_grad():
        for start in range(0, w.n_samples, batch_size):
            sl = slice(start, start + batch_size)
            total += _loss(model, past[sl], target[sl], 1).item() * len(past[sl])
    return total / w.n_samples


def train_surrogate(model: Surrogate, train_windows: Windows, val_windows: Windows | None, epochs: int, lr: float,
                    batch_size: int, seed: int, noise_std: float = 0.0, rollout_steps: int = 1,
                    progress: bool = False, num_threads: int | None = 1) -> TrainingRecord:
    """Train ``model`` in place on ``train_windows`` (module docstring); returns a :class:`TrainingRecord`.

    ``lr`` Adam learning rate, ``batch_size`` windows (scenes) per step, ``noise_std`` m / rad,
    ``rollout_steps`` k of the multi-step loss, ``progress`` a tqdm bar over epochs.
    """
    _check_args(model, train_windows, val_windows, epochs, lr, batch_size, seed, noise_std, rollout_steps,
                num_threads)
    k_future = model.n_future + rollout_steps - 1
    past_all = torch.as_tensor(train_windows.past, dtype=model.dtype)
    target_all = torch.as_tensor(train_windows.target[:, :, :k_future], dtype=model.dtype)
    S = train_windows.n_samples
    train_loss, val_loss, steps = [], [], 0
    t0 = time.perf_counter()
    with seeded_torch(int(seed), num_threads):
        gen = torch.Generator().manual_seed(int(seed))
        opt = torch.optim.Adam(model.parameters(), lr=lr)
        epoch_iter = range(epochs)
        if progress:
            from tqdm.auto import tqdm
            epoch_iter = tqdm(epoch_iter, desc=f"train {type(model).__name__}", unit="epoch")
        for epoch in epoch_iter:
            model.train()
            perm, total = torch.randperm(S, generator=gen), 0.0
            for step, start in enumerate(range(0, S, batch_size)):
                idx = perm[start:start + batch_size]
                past, target = past_all[idx], target_all[idx]
                if noise_std > 0:
                    past, target = _perturb(past, target, noise_std, gen)
                loss = _loss(model, past, target, rollout_steps)
                value = loss.item()
                check_finite_loss(value, type(model).__name__, epoch, step, lr)
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
                steps += 1
                total += value * len(idx)
            train_loss.append(total / S)
            model.eval()
            if val_windows is not None:
                val_loss.append(_validation_loss(model, val_windows, max(batch_size, 256)))
            if progress:
                epoch_iter.set_postfix(loss=f"{train_loss[-1]:.3g}",
                                       **({"val": f"{val_loss[-1]:.3g}"} if val_loss else {}))
    check_finite_weights(model, type(model).__name__, epochs - 1, lr)
    model.eval()
    return TrainingRecord(train_loss=tuple(train_loss), val_loss=tuple(val_loss), seconds=time.perf_counter() - t0,
                          steps=steps, seed=int(seed), noise_std=float(noise_std), rollout_steps=int(rollout_steps))
