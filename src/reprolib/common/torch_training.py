"""Seeded, single-threaded torch training scopes and the divergence checks shared by R1's dynamics
models (:mod:`reprolib.models`) and R2's lane surrogates (:mod:`reprolib.lane.training`)."""
from __future__ import annotations

import contextlib
import math

import torch


class TrainingDiverged(RuntimeError):
    """The training loss (or a weight) became inf/NaN."""


@contextlib.contextmanager
def seeded_torch(seed: int, num_threads: int | None):
    """Scope: torch's global RNG seeded with ``seed`` (restored on exit) and ``num_threads`` threads."""
    old_threads = torch.get_num_threads()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        if num_threads is not None:
            torch.set_num_threads(num_threads)
        try:
            yield
        finally:
            torch.set_num_threads(old_threads)


def check_finite_loss(value: float, label: str, epoch: int, step: int, lr: float) -> None:
    """Raise :class:`TrainingDiverged` naming ``epoch`` and ``step`` if a minibatch loss is inf/NaN."""
    if not math.isfinite(value):
        raise TrainingDiverged(f"{label}: training loss is {value} at epoch {epoch}, step {step} "
                               f"(lr={lr}); lower the learning rate or check the data")


def check_finite_weights(net: torch.nn.Module, label: str, last_epoch: int, lr: float) -> None:
    """Raise :class:`TrainingDiverged` naming the first non-finite weight after training."""
    for name, p in net.named_parameters():
        if not torch.isfinite(p).all():
            raise TrainingDiverged(f"{label}: weight {name} is non-finite after epoch {last_epoch} (lr={lr})")
