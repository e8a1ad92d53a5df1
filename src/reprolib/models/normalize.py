"""Fitted per-feature scalers: z-score (:class:`Standardizer`) and min-max to a range (:class:`MinMaxScaler`).

Both fit over every leading axis and keep one statistic per feature (the last axis), so ``fit`` on
states ``(n, T+1, S)`` gives S means / ranges (S = 4 on the cartpole, 21 on the reacher); ``n_features``
reads that count back. ``transform`` / ``inverse`` broadcast over any
leading shape and accept NumPy arrays or torch tensors (returned in the input's type, dtype and
device). A feature with zero spread (constant on the training set) is scaled by 1 instead of
1/0, so it maps to a constant rather than to inf/NaN. ``to_dict`` / :func:`scaler_from_dict`
round-trip a scaler through a dict of NumPy arrays (``np.savez``-ready).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import torch

SCALER_KINDS = ("standard", "minmax")


def _as_features(x, name: str) -> np.ndarray:
    """``x`` as a float64 ``(rows, features)`` array, refusing empty or non-finite data."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 0:
        raise ValueError(f"{name}: need an array with a feature axis, got a scalar")
    a = a.reshape(-1, a.shape[-1])
    if a.shape[0] == 0:
        raise ValueError(f"{name}: cannot fit on zero rows")
    bad = ~np.isfinite(a)
    if bad.any():
        raise ValueError(f"{name}: cannot fit on non-finite data ({int(bad.sum())} inf/NaN values)")
    return a


def _like(param: np.ndarray, x):
    """``param`` as the array type of ``x`` (torch tensor of x's dtype/device, else NumPy)."""
    if isinstance(x, torch.Tensor):
        return torch.as_tensor(param, dtype=x.dtype, device=x.device)
    return param


def _check_fitted(scaler) -> None:
    if any(getattr(scaler, f.name) is None for f in dataclasses.fields(scaler) if f.name != "feature_range"):
        raise RuntimeError(f"{type(scaler).__name__} is not fitted; call fit(x) first")


@dataclasses.dataclass
class Standardizer:
    """``z = (x - mean) / std`` per feature; ``std`` is 1 where the training spread is zero."""

    mean: np.ndarray | None = None  # (features,)
    std: np.ndarray | None = None   # (features,), population std (ddof=0)

    def fit(self, x) -> "Standardizer":
        """Fit on ``x (..., features)``; returns ``self``."""
        a = _as_features(x, "Standardizer.fit")
        std = a.std(axis=0)
        self.mean, self.std = a.mean(axis=0), np.where(std > 0, std, 1.0)
        return self

    @property
    def n_features(self) -> int:
        """Number of features (last-axis length) the scaler was fitted on."""
        _check_fitted(self)
        return int(self.mean.size)

    def transform(self, x):
        _check_fitted(self)
        return (x - _like(self.mean, x)) / _like(self.std, x)

    def inverse(self, z):
        _check_fitted(self)
        return z * _like(self.std, z) + _like(self.mean, z)

    def to_dict(self) -> dict:
        _check_fitted(self)
        return {"kind": np.array("standard"), "mean": self.mean.copy(), "std": self.std.copy()}


@dataclasses.dataclass
class MinMaxScaler:
    """Affine map of the training ``[min, max]`` of each feature onto ``feature_range``.

    Where ``max == min`` the span is taken as 1, so that feature maps to ``lo + (x - min)``
    (``lo`` on the training set). Values outside the training range map outside ``feature_range``
    (no clipping).
    """

    feature_range: tuple[float, float] = (0.0, 1.0)
    min: np.ndarray | None = None   # (features,)
    span: np.ndarray | None = None  # (features,), max - min, or 1 where that is 0

    def __post_init__(self):
        lo, hi = (float(v) for v in self.feature_range)
        if not hi > lo:
            raise ValueError(f"feature_range must be (lo, hi) with hi > lo, got {self.feature_range}")
        self.feature_range = (lo, hi)

    def fit(self, x) -> "MinMaxScaler":
        """Fit on ``x (..., features)``; returns ``self``."""
        a = _as_features(x, "MinMaxScaler.fit")
        lo, hi = a.min(axis=0), a.max(axis=0)
        self.min, self.span = lo, np.where(hi > lo, hi - lo, 1.0)
        return self

    @property
    def n_features(self) -> int:
        """Number of features (last-axis length) the scaler was fitted on."""
        _check_fitted(self)
        return int(self.min.size)

    @property
    def _scale(self) -> float:
        return self.feature_range[1] - self.feature_range[0]

    def transform(self, x):
        _check_fitted(self)
        return (x - _like(self.min, x)) / _like(self.span, x) * self._scale + self.feature_range[0]

    def inverse(self, z):
        _check_fitted(self)
        return (z - self.feature_range[0]) / self._scale * _like(self.span, z) + _like(self.min, z)

    def to_dict(self) -> dict:
        _check_fitted(self)
        return {"kind": np.array("minmax"), "feature_range": np.array(self.feature_range),
                "min": self.min.copy(), "span": self.span.copy()}


Scaler = Standardizer | MinMaxScaler


def make_scaler(kind: str, feature_range: tuple[float, float] = (-1.0, 1.0)) -> Scaler:
    """An unfitted scaler: ``"standard"`` or ``"minmax"`` (onto ``feature_range``)."""
    if kind == "standard":
        return Standardizer()
    if kind == "minmax":
        return MinMaxScaler(feature_range)
    raise ValueError(f"unknown scaler kind {kind!r}; allowed: {', '.join(SCALER_KINDS)}")


def scaler_from_dict(d: dict) -> Scaler:
    """Inverse of ``to_dict`` (also accepts an ``np.load``-ed ``.npz``)."""
    kind = str(np.asarray(d["kind"]))
    if kind == "standard":
        return Standardizer(mean=np.asarray(d["mean"], dtype=float), std=np.asarray(d["std"], dtype=float))
    if kind == "minmax":
        return MinMaxScaler(tuple(np.asarray(d["feature_range"], dtype=float)),
                            min=np.asarray(d["min"], dtype=float), span=np.asarray(d["span"], dtype=float))
    raise ValueError(f"unknown scaler kind {kind!r}; allowed: {', '.join(SCALER_KINDS)}")
