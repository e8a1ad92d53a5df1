"""The neural surrogates of R2 chapter 3: MLP, CNN, LSTM (section 3.2) and GCN, GAT (section 3.3).

One interface for all (:class:`Surrogate`): ``forward(history)`` maps the scaled input history
``(B, N, n, F)`` (``F = 4`` features ``x, y, cos theta, sin theta`` of the ``n`` past poses, min-max
scaled by a :class:`~reprolib.lane.windows.Scaler`, see :mod:`reprolib.lane.windows`) to the scaled
deltas ``(B, N, m, 3)`` of the ``m`` next steps (``dx, dy, dtheta``). ``B`` scenes (simulation steps)
of ``N`` robots, in the run's robot order (index ``0..N-1``).

Every surrogate is built with the :class:`Scaler` of its training windows and keeps its bounds as
float buffers (they follow ``.to(dtype)``), so it can map its own inputs back to metres (the GNN
graphs) and :meth:`Surrogate.predict_deltas` goes from raw poses to raw deltas. Weights are float32
by default.

Architectures (hidden sizes are constructor arguments; defaults in brackets)
------------------------------------------------------------------------------
- ``mlp``: per robot, ``n*F -> hidden -> hidden -> m*3`` with ReLU [128, 128]; N-agnostic.
- ``cnn``: per scene, the (N robots x n*F features) matrix; two ``Conv1d`` (kernel ``kernel`` [3],
  ``channels`` [32], zero "same" padding, ReLU) slide **along the robot axis** (the n*F features are the
  input channels, robots sorted by index are the sequence), then two fully connected layers
  (``channels*N -> hidden -> N*m*3``, ReLU) [256]. The robot index has no spatial meaning, so the
  kernels mix robots with neighbouring *indices*; the fully connected layers see every robot. Needs
  exactly ``n_robots`` robots.
- ``lstm``: per robot, an ``LSTM(F, hidden)`` over its n past poses (oldest first), the last hidden
  state through a linear head to ``m*3`` [64]; N-agnostic. Never sees the other robots (an extra row).
- ``lstm_matrix``: R2 section 3.2's reading of its LSTM: per scene, the input of time step ``k`` (of the n
  past steps, oldest first) is the **20-robot matrix** of that step flattened, ``N*F`` features (robots in
  index order), one ``LSTM(N*F, hidden)`` over the n steps, its last hidden state through a linear head to
  ``N*m*3`` (R2's "20 x 3 x m" output) [256]. Every output sees every robot. Needs exactly ``n_robots``.
- ``gcn``: two GCN layers (``n*F -> hidden -> hidden``, ReLU) and two fully connected layers
  (``hidden -> hidden -> m*3``, ReLU between) [64]; N-agnostic.
- ``gat``: two GAT layers with 2 heads each, concatenated (``n*F -> 2*hidden -> 2*hidden``, ReLU), and
  two fully connected layers (``2*hidden -> hidden -> m*3``, ReLU) [32], as R2 section 3.3; N-agnostic.

The GNNs rebuild their graph on **every** forward pass (R2 section 3.4: the graph is dynamic) from the
robots' last positions in the history, unscaled to metres, with :func:`reprolib.lane.graphs.radius_adjacency`
(``radius`` [0.5 m]: a robot sees the robots ahead and behind in its lane and those in the adjacent lanes,
0.2 m apart; ``max_neighbours`` [None]). Both conv layers add self-loops, so a robot with no neighbour
keeps its own features. The layers are PyG's *dense* ones (``DenseGCNConv``, ``DenseGATConv``) on the
``(B, N, N)`` adjacency: the same functions as ``GCNConv`` / ``GATConv`` with self-loops (same parameters;
equal outputs, tested), but batched matrix products instead of edge-list gathers and scatters, which for
N = 20 robots per scene is ~3x faster in the closed loop (one scene) and no graph is flattened to an
``edge_index``. The time spent building graphs accumulates in ``graph_seconds`` (and
``graph_calls``); the caller resets it with :meth:`Surrogate.reset_graph_timer`.
"""
from __future__ import annotations

import time

import torch
from torch import nn

from .graphs import radius_adjacency
from .windows import N_FEATURES, Scaler, pose_features

#: the architectures of R2 chapter 3 (and the per-robot LSTM); the declared extensions beyond R2 live in
#: :mod:`reprolib.lane.extensions` (:data:`ALL_SURROGATES` lists both)
SURROGATES = ("mlp", "cnn", "lstm", "lstm_matrix", "gcn", "gat")
DEFAULT_RADIUS = 0.5   # m


def _check_count(name: str, v, lo: int = 1) -> int:
    if not (isinstance(v, int) and not isinstance(v, bool) and v >= lo):
        raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
    return v


class Surrogate(nn.Module):
    """Base class: sizes, the scaler's bounds as buffers, the graph timer and the raw-units wrapper."""

    #: whether :meth:`forward` needs exactly ``n_robots`` robots per scene
    fixed_robots = False

    def __init__(self, n_past: int, n_future: int, n_robots: int, scaler: Scaler,
                 n_features: int = N_FEATURES, dtype: torch.dtype = torch.float32):
        super().__init__()
        self.n_past = _check_count("n_past", n_past)
        self.n_future = _check_count("n_future", n_future)
        self.n_robots = _check_count("n_robots", n_robots)
        if n_features != N_FEATURES:
            raise ValueError(f"n_features must be {N_FEATURES} ({'x, y, cos, sin'}), got {n_features}")
        if not isinstance(scaler, Scaler):
            raise TypeError(f"scaler must be a reprolib.lane.windows.Scaler, got {type(scaler).__name__}")
        self.n_features = n_features
        self.scaler = scaler
        self.register_buffer("in_lo", torch.tensor(scaler.in_lo, dtype=dtype))
        self.register_buffer("in_span", torch.tensor(scaler.in_span, dtype=dtype))
        self.register_buffer("out_lo", torch.tensor(scaler.out_lo, dtype=dtype))
        self.register_buffer("out_span", torch.tensor(scaler.out_span, dtype=dtype))
        self.graph_seconds = 0.0
        self.graph_calls = 0

    @property
    def dtype(self) -> torch.dtype:
        """Floating dtype the model computes in (that of its buffers and weights)."""
        return self.in_lo.dtype

    def reset_graph_timer(self) -> None:
        self.graph_seconds = 0.0
        self.graph_calls = 0

    def check_history(self, history: torch.Tensor) -> tuple[int, int]:
        """``(B, N)`` of a history, or ValueError if its shape does not fit the model."""
        if history.ndim != 4 or tuple(history.shape[2:]) != (self.n_past, self.n_features):
            raise ValueError(f"history must be (B, N, n_past={self.n_past}, F={self.n_features}), "
                             f"got {tuple(history.shape)}")
        B, N = history.shape[:2]
        if self.fixed_robots and N != self.n_robots:
            raise ValueError(f"{type(self).__name__} needs N={self.n_robots} robots, got {N}")
        return B, N

    def last_positions(self, history: torch.Tensor) -> torch.Tensor:
        """Unscaled positions (m) ``(B, N, 2)`` of the last pose in a scaled history."""
        return history[:, :, -1, :2] * self.in_span[:2] + self.in_lo[:2]

    def predict_deltas(self, past: torch.Tensor) -> torch.Tensor:
        """Raw deltas ``(B, N, m, 3)`` (m, m, rad) for raw past poses ``(B, N, n, 3)``; differentiable,
        computed in the model's dtype and returned in ``past``'s dtype."""
        x = self.scaler.transform_history(pose_features(past)).to(self.dtype)
        y = self(x).to(past.dtype)
        return self.scaler.inverse_targets(y)


class MLPSurrogate(Surrogate):
    """Per-robot MLP (module docstring)."""

    def __init__(self, n_past, n_future, n_robots, *, scaler, hidden: int = 128):
        super().__init__(n_past, n_future, n_robots, scaler)
        h = _check_count("hidden", hidden)
        self.net = nn.Sequential(nn.Linear(n_past * self.n_features, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(),
                                 nn.Linear(h, n_future * 3))

    def forward(self, history):
        B, N = self.check_history(history)
        return self.net(history.reshape(B, N, -1)).reshape(B, N, self.n_future, 3)


class CNNSurrogate(Surrogate):
    """Per-scene CNN over the robot axis (module docstring)."""

    fixed_robots = True

    def __init__(self, n_past, n_future, n_robots, *, scaler, channels: int = 32, kernel: int = 3,
                 hidden: int = 256):
        super().__init__(n_past, n_future, n_robots, scaler)
        c, h, k = _check_count("channels", channels), _check_count("hidden", hidden), _check_count("kernel", kernel)
        self.conv = nn.Sequential(nn.Conv1d(n_past * self.n_features, c, k, padding="same"), nn.ReLU(),
                                  nn.Conv1d(c, c, k, padding="same"), nn.ReLU())
        self.fc = nn.Sequential(nn.Linear(c * n_robots, h), nn.ReLU(), nn.Linear(h, n_robots * n_future * 3))

    def forward(self, history):
        B, N = self.check_history(history)
        z = self.conv(history.reshape(B, N, -1).transpose(1, 2))     # (B, channels, N)
        return self.fc(z.flatten(1)).reshape(B, N, self.n_future, 3)


class LSTMSurrogate(Surrogate):
    """Per-robot LSTM over the past poses (module docstring)."""

    def __init__(self, n_past, n_future, n_robots, *, scaler, hidden: int = 64, num_layers: int = 1):
        super().__init__(n_past, n_future, n_robots, scaler)
        h = _check_count("hidden", hidden)
        self.lstm = nn.LSTM(self.n_features, h, num_layers=_check_count("num_layers", num_layers), batch_first=True)
        self.head = nn.Linear(h, n_future * 3)

    def forward(self, history):
        B, N = self.check_history(history)
        _, (h_n, _) = self.lstm(history.reshape(B * N, self.n_past, self.n_features))
        return self.head(h_n[-1]).reshape(B, N, self.n_future, 3)


class LSTMMatrixSurrogate(Surrogate):
    """Per-scene LSTM over the n past 20-robot matrices (module docstring, R2 section 3.2's reading)."""

    fixed_robots = True

    def __init__(self, n_past, n_future, n_robots, *, scaler, hidden: int = 256, num_layers: int = 1):
        super().__init__(n_past, n_future, n_robots, scaler)
        h = _check_count("hidden", hidden)
        self.lstm = nn.LSTM(n_robots * self.n_features, h, num_layers=_check_count("num_layers", num_layers),
                            batch_first=True)
        self.head = nn.Linear(h, n_robots * n_future * 3)

    def forward(self, history):
        B, N = self.check_history(history)
        seq = history.transpose(1, 2).reshape(B, self.n_past, N * self.n_features)    # step k: all robots
        _, (h_n, _) = self.lstm(seq)
        return self.head(h_n[-1]).reshape(B, N, self.n_future, 3)


class _GraphSurrogate(Surrogate):
    """Shared part of the GNNs: the per-forward radius graph and its timer."""

    def __init__(self, n_past, n_future, n_robots, scaler, radius: float, max_neighbours: int | None):
        super().__init__(n_past, n_future, n_robots, scaler)
        if not radius > 0:
            raise ValueError(f"radius must be > 0 m, got {radius}")
        self.radius, self.max_neighbours = float(radius), max_neighbours

    def graph(self, history: torch.Tensor) -> torch.Tensor:
        """Adjacency ``(B, N, N)`` (model dtype, 1 for an edge ``j -> i`` at ``[b, i, j]``, no self-loops:
        the layers add them) of a scaled history's last positions, timed into ``graph_seconds``."""
        t0 = time.perf_counter()
        adj = radius_adjacency(self.last_positions(history).detach(), self.radius, self.max_neighbours)
        adj = adj.to(history.dtype)
        self.graph_seconds += time.perf_counter() - t0
        self.graph_calls += 1
        return adj

    def forward(self, history):
        B, N = self.check_history(history)
        adj = self.graph(history)
        z = history.reshape(B, N, -1)
        bad = ~torch.isfinite(z).all(-1)                 # (B, N) robots with non-finite inputs (diverged)
        for conv in self.convs:
            if bad.any():
                # A dense product would spread 0 * NaN to the whole scene; as with an edge list, only a
                # bad robot and those that aggregate it turn NaN: zero it, compute, mark the reached.
                z = z.masked_fill(bad[..., None], 0.0)
                bad = bad | (torch.bmm(adj, bad[..., None].to(adj.dtype))[..., 0] > 0)
                z = torch.relu(conv(z, adj)).masked_fill(bad[..., None], float("nan"))
            else:
                z = torch.relu(conv(z, adj))
        return self.fc(z).reshape(B, N, self.n_future, 3)


class GCNSurrogate(_GraphSurrogate):
    """Two GCN layers + two fully connected layers on the per-step radius graph (module docstring)."""

    def __init__(self, n_past, n_future, n_robots, *, scaler, hidden: int = 64, radius: float = DEFAULT_RADIUS,
                 max_neighbours: int | None = None):
        super().__init__(n_past, n_future, n_robots, scaler, radius, max_neighbours)
        from torch_geometric.nn import DenseGCNConv   # imported here: torch_geometric takes ~3 s to import
        h = _check_count("hidden", hidden)
        self.convs = nn.ModuleList([DenseGCNConv(n_past * self.n_features, h), DenseGCNConv(h, h)])
        self.fc = nn.Sequential(nn.Linear(h, h), nn.ReLU(), nn.Linear(h, n_future * 3))


class GATSurrogate(_GraphSurrogate):
    """Two 2-head GAT layers + two fully connected layers on the per-step radius graph (module docstring)."""

    def __init__(self, n_past, n_future, n_robots, *, scaler, hidden: int = 32, heads: int = 2,
                 radius: float = DEFAULT_RADIUS, max_neighbours: int | None = None):
        super().__init__(n_past, n_future, n_robots, scaler, radius, max_neighbours)
        from torch_geometric.nn import DenseGATConv   # imported here: torch_geometric takes ~3 s to import
        h, k = _check_count("hidden", hidden), _check_count("heads", heads)
        self.convs = nn.ModuleList([DenseGATConv(n_past * self.n_features, h, heads=k),
                                    DenseGATConv(h * k, h, heads=k)])
        self.fc = nn.Sequential(nn.Linear(h * k, h), nn.ReLU(), nn.Linear(h, n_future * 3))


_CLASSES = {"mlp": MLPSurrogate, "cnn": CNNSurrogate, "lstm": LSTMSurrogate, "lstm_matrix": LSTMMatrixSurrogate,
            "gcn": GCNSurrogate, "gat": GATSurrogate}


def _all_classes() -> dict:
    from .extensions import EXTENSION_CLASSES  # here: extensions builds on this module
    return {**_CLASSES, **EXTENSION_CLASSES}


def all_surrogates() -> tuple[str, ...]:
    """Every name :func:`make_surrogate` builds: :data:`SURROGATES`, then the extensions."""
    return tuple(_all_classes())


def surrogate_name(model: Surrogate) -> str:
    """The :func:`make_surrogate` name of a model of exactly one of its classes (TypeError otherwise)."""
    for name, cls in _all_classes().items():
        if type(model) is cls:
            return name
    raise TypeError(f"{type(model).__name__} is not one of the surrogates {', '.join(all_surrogates())}")


def make_surrogate(name: str, n_past: int, n_future: int, n_robots: int, *, scaler: Scaler, seed: int = 0,
                   **kwargs) -> Surrogate:
    """Build surrogate ``name`` (one of :data:`SURROGATES` or the extensions of :mod:`reprolib.lane.extensions`)
    with its weights initialised from ``seed`` (torch's global RNG is left as it was); ``kwargs`` go to the class
    (hidden sizes, GNN ``radius``, the extensions' ``k``)."""
    classes = _all_classes()
    if name not in classes:
        raise ValueError(f"unknown surrogate {name!r}; allowed: {', '.join(classes)}")
    from reprolib.common.torch_training import seeded_torch
    with seeded_torch(seed, None):
        return classes[name](n_past, n_future, n_robots, scaler=scaler, **kwargs)
