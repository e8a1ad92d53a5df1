"""Neighbour graphs of batched robot positions: dense adjacency masks and PyG ``edge_index`` tensors.

Hand-written because ``torch_geometric.nn.radius_graph`` / ``knn_graph`` need ``pyg-lib`` or
``torch-cluster``, which are not installed (only pure-PyTorch PyG layers work here); the graphs are
small (N = 20 robots per scene), so a dense ``torch.cdist`` per scene is cheap and vectorised over scenes.
:func:`radius_adjacency` gives the ``(B, N, N)`` mask the surrogates' dense GNN layers take;
:func:`radius_graph` and :func:`knn_graph` give the sparse ``edge_index`` of PyG's message-passing layers.

Conventions
-----------
- ``pos (B, N, 2)``: B scenes of N nodes each (metres). Node ``i`` of scene ``b`` is flat node ``b * N + i``,
  matching ``x.reshape(B * N, F)`` of features ``(B, N, F)``. Scenes are never connected to each other.
- ``edge_index (2, E)`` int64, PyG's ``source_to_target`` flow: row 0 the source (neighbour) ``j``, row 1
  the target ``i`` that aggregates it. Edges are sorted by target, then source (deterministic).
- Distances are Euclidean, computed exactly (``cdist`` without the matmul shortcut, so an edge does not
  depend on the batch size). Non-finite positions (a diverged rollout) have no neighbours.
"""
from __future__ import annotations

import torch


def _distances(pos: torch.Tensor) -> torch.Tensor:
    if not isinstance(pos, torch.Tensor) or pos.ndim != 3 or pos.shape[-1] != 2:
        raise ValueError(f"pos must be a (B, N, 2) tensor, got {getattr(pos, 'shape', type(pos))}")
    if not pos.is_floating_point():
        pos = pos.double()
    return torch.cdist(pos, pos, compute_mode="donot_use_mm_for_euclid_dist")


def _edges(adj: torch.Tensor) -> torch.Tensor:
    """``(B, N, N)`` boolean adjacency ``adj[b, i, j]`` (j -> i) to a sorted flat ``edge_index``."""
    b, i, j = adj.nonzero(as_tuple=True)          # lexicographic: scene, target, source
    N = adj.shape[1]
    return torch.stack([b * N + j, b * N + i])


def _nearest_mask(dist: torch.Tensor, allowed: torch.Tensor, k: int) -> torch.Tensor:
    """Among ``allowed`` sources of every target, the ``k`` nearest (ties: lower index first)."""
    d = torch.where(allowed, dist, torch.full_like(dist, float("inf")))
    order = torch.sort(d, dim=-1, stable=True).indices[..., :k]
    mask = torch.zeros_like(allowed).scatter_(-1, order, True)
    return mask & allowed


def radius_adjacency(pos: torch.Tensor, radius: float, max_neighbours: int | None = None,
                     loop: bool = False) -> torch.Tensor:
    """Boolean ``adj (B, N, N)``, ``adj[b, i, j]`` true for an edge ``j -> i`` (``|pos_i - pos_j| <= radius``
    m, same scene); ``max_neighbours`` and ``loop`` as :func:`radius_graph`."""
    if not radius >= 0:
        raise ValueError(f"radius must be >= 0, got {radius}")
    if max_neighbours is not None and not (isinstance(max_neighbours, int) and max_neighbours >= 1):
        raise ValueError(f"max_neighbours must be an integer >= 1 or None, got {max_neighbours!r}")
    dist = _distances(pos)
    adj = dist <= radius
    if not loop:
        adj &= ~torch.eye(pos.shape[1], dtype=torch.bool, device=pos.device)
    if max_neighbours is not None and max_neighbours < pos.shape[1]:
        adj = _nearest_mask(dist, adj, max_neighbours)
    return adj


def radius_graph(pos: torch.Tensor, radius: float, max_neighbours: int | None = None,
                 loop: bool = False) -> torch.Tensor:
    """Edges ``j -> i`` between nodes of the same scene with ``|pos_i - pos_j| <= radius`` (m).

    ``max_neighbours``: keep only the nearest that many sources per target (ties: lower index);
    ``loop``: include self-edges ``i -> i``. Returns ``edge_index (2, E)`` (module docstring).
    """
    return _edges(radius_adjacency(pos, radius, max_neighbours, loop))


def knn_graph(pos: torch.Tensor, k: int, loop: bool = False) -> torch.Tensor:
    """Edges ``j -> i`` from the ``k`` nearest nodes ``j`` of every node ``i`` in its scene (ties: lower
    index); ``loop`` counts the node itself as a candidate. ``k`` must not exceed the candidates
    (``N - 1``, or ``N`` with ``loop``). Nodes with non-finite positions get no edges."""
    N = pos.shape[1] if isinstance(pos, torch.Tensor) and pos.ndim == 3 else None
    dist = _distances(pos)
    limit = N if loop else N - 1
    if not (isinstance(k, int) and 1 <= k <= limit):
        raise ValueError(f"k must be an integer in 1..{limit} for N={N} nodes (loop={loop}), got {k!r}")
    allowed = torch.isfinite(dist)
    if not loop:
        allowed &= ~torch.eye(N, dtype=torch.bool, device=pos.device)
    return _edges(_nearest_mask(dist, allowed, k))
