"""Exact, inference-only rewrites of the trained lane surrogates (issue 13 item 6: speed).

:func:`fast_surrogate` builds, FROM a trained :class:`~reprolib.lane.surrogates.Surrogate` (same weights, no
retraining), a :class:`FastSurrogate`: the same ``forward(history (B, N, n, F)) -> (B, N, m, 3)``, the same
outputs up to float rounding (tested to 1e-5), the same :class:`Surrogate` interface (``n_past``, ``scaler``,
``predict_deltas``, the GNN graph timer), so :func:`reprolib.lane.rollout.closed_loop` and the benchmark take
it as they take the plain model. The training code and :mod:`reprolib.lane.surrogates` are untouched: a
fast surrogate copies the weights at build time (rebuild it after changing the model), runs under
``torch.inference_mode()`` (no gradients) and refuses ``train()`` and ``.to()``.

The rewrites (measured causes: the review in issue 13)
------------------------------------------------------
- ``mlp``: the three ``addmm`` calls on pre-transposed weights, then ``torch.jit.trace`` + ``freeze`` (the
  ``nn.Sequential`` and ``nn.Linear`` call overhead is a visible share of a 20-row matmul).
- ``cnn``: each ``Conv1d`` (stride 1, zero "same" padding) as ONE matmul on the windows of the
  channels-last input: ``pad`` the robot axis, ``unfold`` it into ``(B, N, C_in, k)`` windows and multiply
  by the weight reshaped ``(C_in * k, C_out)``. Channels-last end to end, so the first fully connected
  layer takes the flattened ``(N, C)`` map with its weight columns permuted once at build time
  (``c * N + n`` -> ``n * C + c``). Then trace + freeze. Variant ``shifted conv``: each conv as ONE matmul of the
  unpadded input by the k taps side by side, the k column blocks then added at their robot offsets (no
  window copy; measured 653 -> 557 us a forward at 100 scenes, slower at one). Variant ``windows, then shifted
  conv``: the first conv on its windows (its input has few channels, so the taps' matmul would have a short
  inner dimension), the second shifted.
- ``lstm``: the cell unrolled over the ``n`` (short: R2's n = 2) past steps: per step ``addmm`` of the input
  projection, ``h @ W_hh`` added in place, gates in place; the first step starts from ``h = c = 0``, so its
  recurrent product and ``f * c`` (exact zeros) are skipped; gate columns are reordered ``i, f, o, g`` at
  build time so one ``sigmoid`` covers three gates (in place: at 100 scenes a gate array is ~2 MB, and a
  fresh one per op cost more than oneDNN's fused cell). Then trace + freeze. ``lstm_matrix`` is the same cell
  on the per-scene sequence of flattened 20-robot matrices (``(B, n, N*F)``), its head giving ``N*m*3``.
  Variant ``numba`` (one-layer LSTMs): the cell and the head as one compiled loop nest (:class:`_LSTMCompiled`).
- ``gcn``: the self-looped, symmetrically normalised adjacency ``D^-1/2 (A + I) D^-1/2`` is built ONCE per
  forward (PyG's ``DenseGCNConv`` rebuilds it per layer), each layer is ``baddbmm(bias, A_hat, z @ W)``.
- ``gat``: per layer ONE matmul gives the projected features and both attention logits (the weight is
  concatenated with ``W^T a_src`` and ``W^T a_dst`` per head, so ``sum(x W * a)`` becomes a column of the same
  product), logits and softmax in ``(B, heads, N, N)`` layout with one additive ``0 / -inf`` mask shared by
  both layers (``DenseGATConv`` issues ~50 small ops per layer: clone, index-put, view, movedim, ...).
- GNNs: the radius graph is the plain model's ops (``last_positions``, :func:`radius_adjacency`; self-loops
  from ``loop=True`` when ``max_neighbours`` is None), traced + frozen on its own and timed into
  ``graph_seconds`` / ``graph_calls`` as in the plain model; the network after it is traced + frozen and
  also returns whether the history is all finite. A history with a non-finite value (a diverged rollout)
  is recomputed by the plain model, whose masking keeps NaN local to the reached robots: a dense product
  spreads ``0 * NaN`` to the whole scene, so only the plain path gives the same NaN pattern.

Traced graphs are specialised to one input shape: a small cache keeps one per history shape and dtype (a
closed loop uses one shape for all its steps); tracing costs some ms the first time a shape is seen, so a
timed caller traces ahead with :meth:`FastSurrogate.prepare` (``fast_surrogate(m).prepare(1, 100)``). For each
shape the fastest of the candidates (the rewrite and its variants, each eager and traced) is measured and kept
(:func:`_fastest`; :attr:`FastSurrogate.paths` names it): freezing splits every ``addmm`` into ``mm`` + ``add``,
which costs more than the saved Python overhead on large batches, and the variants win on some shapes only.

Why hand-written (no maintained library does this for CPU inference of these shapes)
-------------------------------------------------------------------------------------
PyTorch's own CPU paths are the slow ones here: ``Conv1d`` goes through a 2-D im2col path, ``nn.LSTM`` through
oneDNN with a per-call setup that dominates a 2-step sequence, and PyG's dense GNN layers are written for
training (per-layer adjacency copies, no fused attention); PyG has no inference-only dense GAT/GCN. ``torch.jit``
trace + ``freeze`` (or ``optimize_for_inference``) of the PLAIN layers keeps those kernels and only trims the
Python overhead (measured on a loaded 2-core machine, one scene: the LSTM layer 105 -> 89 us, against 47 us for
the whole unrolled model). ``torch.compile`` (Inductor) would generate and compile C++ per model and input
shape at run time and adds its own per-call guards; it was not tried. ONNX Runtime / OpenVINO are not
dependencies of this project and would need an exported copy of each model. The rewrites below are a few
lines each, exact (the same arithmetic up to the order of float additions) and tested against the plain
modules (``tests/test_lane_fast_inference.py``). TorchScript is deprecated in recent torch (it warns) but
still works; ``trace=False`` runs the same rewrites eagerly.

:func:`forward_macs` counts the multiply-adds of one forward pass of a model (plain or fast: the
same network) from its layer shapes, for the benchmark's achieved-GFLOP/s figures.
"""
from __future__ import annotations

import math
import time
import warnings

import numba
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from .graphs import radius_adjacency
from .surrogates import (CNNSurrogate, GATSurrogate, GCNSurrogate, LSTMMatrixSurrogate, LSTMSurrogate, MLPSurrogate,
                         SURROGATES, Surrogate)

#: the model kinds :func:`fast_surrogate` and :func:`forward_macs` accept (those of :data:`SURROGATES`)
FAST_KINDS = SURROGATES
_KINDS = {MLPSurrogate: "mlp", CNNSurrogate: "cnn", LSTMSurrogate: "lstm", LSTMMatrixSurrogate: "lstm_matrix",
          GCNSurrogate: "gcn", GATSurrogate: "gat"}
_MAX_TRACED_SHAPES = 8


def surrogate_kind(model) -> str:
    """``"mlp"``, ``"cnn"``, ``"lstm"``, ``"lstm_matrix"``, ``"gcn"`` or ``"gat"`` for a surrogate of exactly that class (a
    :class:`FastSurrogate` gives its source's kind); TypeError naming the allowed kinds otherwise."""
    if isinstance(model, FastSurrogate):
        return model.kind
    kind = _KINDS.get(type(model))
    if kind is None:
        raise TypeError(f"no fast inference for {type(model).__name__}: allowed are the surrogates "
                        f"{', '.join(FAST_KINDS)} ({', '.join(c.__name__ for c in _KINDS)})")
    return kind


def _t(w: torch.Tensor) -> torch.Tensor:
    """A detached, contiguous copy (weights are captured at build time)."""
    return w.detach().clone().contiguous()


# -- the rewritten networks (plain nn.Modules holding tensors, traced + frozen by FastSurrogate) -------
class _MLPNet(nn.Module):
    def __init__(self, model: MLPSurrogate):
        super().__init__()
        lins = [m for m in model.net if isinstance(m, nn.Linear)]
        if len(lins) != 3 or len(model.net) != 5:
            raise ValueError("the MLP surrogate must be Linear-ReLU-Linear-ReLU-Linear")
        for i, lin in enumerate(lins):
            self.register_buffer(f"w{i}", _t(lin.weight.t()))
            self.register_buffer(f"b{i}", _t(lin.bias))
        self.m = model.n_future

    def forward(self, x):                                   # x: (B, N, n, F)
        B, N = x.shape[0], x.shape[1]
        z = torch.addmm(self.b0, x.reshape(B * N, -1), self.w0).relu_()     # in place on fresh outputs
        z = torch.addmm(self.b1, z, self.w1).relu_()
        return torch.addmm(self.b2, z, self.w2).reshape(B, N, self.m, 3)


class _CNNNet(nn.Module):
    """``shifted=False``: each conv as one matmul on the ``unfold`` windows (im2col); ``shifted=True``: as ONE
    matmul of the unpadded input by the k kernel taps side by side, ``(C_in, k * C_out)``, then the k column
    blocks added at their robot offsets (no window copy: at 100 scenes the windows' strided copy was 20 % of
    the forward). The same products, summed in another order. A pair ``(first, second)`` chooses per conv."""

    def __init__(self, model: CNNSurrogate, shifted: bool | tuple[bool, bool] = False):
        super().__init__()
        self.shifted = (bool(shifted),) * 2 if isinstance(shifted, bool) else tuple(bool(s) for s in shifted)
        if len(self.shifted) != 2:
            raise ValueError(f"shifted is one bool or one per conv layer (2), got {shifted!r}")
        convs = [m for m in model.conv if isinstance(m, nn.Conv1d)]
        lins = [m for m in model.fc if isinstance(m, nn.Linear)]
        if len(convs) != 2 or len(lins) != 2:
            raise ValueError("the CNN surrogate must be two Conv1d then two Linear layers")
        self.pads = []
        for i, conv in enumerate(convs):
            if conv.stride != (1,) or conv.dilation != (1,) or conv.groups != 1 or conv.padding_mode != "zeros":
                raise ValueError(f"fast CNN needs stride 1, dilation 1, groups 1, zero padding; got {conv}")
            k = conv.kernel_size[0]
            if conv.padding == "same":
                left = (k - 1) // 2                         # torch's "same": total k - 1, the extra one on the right
                right = k - 1 - left
            elif isinstance(conv.padding, tuple) and len(conv.padding) == 1:
                left = right = conv.padding[0]
            else:
                raise ValueError(f"unsupported Conv1d padding {conv.padding!r}")
            self.pads.append((left, right))
            c_out, c_in, _ = conv.weight.shape
            if self.shifted[i]:                             # (C_out, C_in, k) -> (C_in, k * C_out), tap-major columns
                w = conv.weight.permute(1, 2, 0).reshape(c_in, k * c_out)
            else:                                           # -> (C_in * k, C_out), unfold's (channel, tap) rows
                w = conv.weight.reshape(c_out, c_in * k).t()
            self.register_buffer(f"cw{i}", _t(w))
            bias = conv.bias if conv.bias is not None else torch.zeros(c_out, dtype=conv.weight.dtype)
            self.register_buffer(f"cb{i}", _t(bias))
        self.k = [c.kernel_size[0] for c in convs]
        C, N = convs[1].out_channels, model.n_robots
        h = lins[0].out_features
        # fc0 reads the (C, N) map flattened channel-major; ours is (N, C): permute its columns once
        self.register_buffer("fw0", _t(lins[0].weight.reshape(h, C, N).permute(0, 2, 1).reshape(h, N * C).t()))
        self.register_buffer("fb0", _t(lins[0].bias))
        self.register_buffer("fw1", _t(lins[1].weight.t()))
        self.register_buffer("fb1", _t(lins[1].bias))
        self.m = model.n_future

    def forward(self, x):                                   # x: (B, N, n, F)
        B, N = x.shape[0], x.shape[1]
        z = x.reshape(B, N, -1)                             # channels last: (B, N, C_in)
        for w, b, (left, right), k, shifted in ((self.cw0, self.cb0, self.pads[0], self.k[0], self.shifted[0]),
                                                (self.cw1, self.cb1, self.pads[1], self.k[1], self.shifted[1])):
            if shifted:
                z = self._shifted_conv(z, w, b, k, left)
            else:
                cols = F.pad(z, (0, 0, left, right)).unfold(1, k, 1)     # (B, N, C_in, k) windows
                z = torch.addmm(b, cols.reshape(B * N, -1), w).relu_().reshape(B, N, -1)
        z = torch.addmm(self.fb0, z.reshape(B, -1), self.fw0).relu_()
        return torch.addmm(self.fb1, z, self.fw1).reshape(B, N, self.m, 3)

    @staticmethod
    def _shifted_conv(z, w, b, k: int, left: int):
        """relu(conv(z)) with zero padding: output robot i takes tap j of input robot i + j - left."""
        B, N, c_in = z.shape
        c_out = w.shape[1] // k
        y = torch.mm(z.reshape(B * N, c_in), w).reshape(B, N, k * c_out)
        out = y[..., left * c_out:(left + 1) * c_out] + b      # the centre tap covers every robot
        for j in range(k):
            d = j - left
            if d < 0:
                out[:, -d:] += y[:, :N + d, j * c_out:(j + 1) * c_out]
            elif d > 0:
                out[:, :N - d] += y[:, d:, j * c_out:(j + 1) * c_out]
        return out.relu_()


class _LSTMNet(nn.Module):
    def __init__(self, model: LSTMSurrogate | LSTMMatrixSurrogate):
        super().__init__()
        self.per_scene = isinstance(model, LSTMMatrixSurrogate)     # one sequence of N*F features per scene
        lstm = model.lstm
        if lstm.bidirectional or lstm.proj_size or not lstm.batch_first:
            raise ValueError("fast LSTM needs a unidirectional, batch-first LSTM without projections")
        H = lstm.hidden_size
        order = torch.cat([torch.arange(0, 2 * H), torch.arange(3 * H, 4 * H), torch.arange(2 * H, 3 * H)])
        self.H, self.layers = H, lstm.num_layers
        for layer in range(lstm.num_layers):                # torch's gate order i, f, g, o -> i, f, o, g
            w_ih, w_hh = getattr(lstm, f"weight_ih_l{layer}"), getattr(lstm, f"weight_hh_l{layer}")
            if lstm.bias:
                bias = getattr(lstm, f"bias_ih_l{layer}") + getattr(lstm, f"bias_hh_l{layer}")
            else:
                bias = torch.zeros(4 * H, dtype=w_ih.dtype)
            self.register_buffer(f"wih{layer}", _t(w_ih[order].t()))
            self.register_buffer(f"whh{layer}", _t(w_hh[order].t()))
            self.register_buffer(f"b{layer}", _t(bias[order]))
        self.register_buffer("hw", _t(model.head.weight.t()))
        self.register_buffer("hb", _t(model.head.bias))
        self.m = model.n_future

    def forward(self, x):                                   # x: (B, N, n, F)
        B, N, n = x.shape[0], x.shape[1], x.shape[2]
        H = self.H
        seq = x.transpose(1, 2).reshape(B, n, -1) if self.per_scene else x.reshape(B * N, n, -1)
        h = c = seq                                         # placeholders for the tracer; set at t = 0
        for layer in range(self.layers):
            wih, whh, b = getattr(self, f"wih{layer}"), getattr(self, f"whh{layer}"), getattr(self, f"b{layer}")
            # the input projections of all n steps in one product (the weight is read once, not n times)
            proj = torch.addmm(b, seq.reshape(-1, seq.shape[-1]), wih).reshape(seq.shape[0], n, 4 * H)
            outs = []
            for t in range(n):
                # in place on fresh tensors: at B = 100 scenes a gate array is ~2 MB and a new one per op
                # costs more than the op (fresh pages)
                g = proj[:, t]                              # (BN, 4H), gates i, f, o | g
                if t > 0:
                    g.addmm_(h, whh)
                g[:, :3 * H].sigmoid_()
                g[:, 3 * H:].tanh_()
                if t == 0:                                  # h = c = 0: no recurrent product, no f * c
                    c = g[:, :H] * g[:, 3 * H:]
                else:
                    c = c.mul_(g[:, H:2 * H]).addcmul_(g[:, :H], g[:, 3 * H:])
                h = torch.tanh(c).mul_(g[:, 2 * H:3 * H])
                if layer + 1 < self.layers:
                    outs.append(h)
            if layer + 1 < self.layers:
                seq = torch.stack(outs, 1)
        return torch.addmm(self.hb, h, self.hw).reshape(B, N, self.m, 3)


@numba.njit(cache=True, nogil=True, fastmath={"contract"})
def _lstm_head(x, per_scene, wih, whh, b, hw, hb, out):  # pragma: no cover (compiled)
    """One LSTM layer from ``h = c = 0``, then the linear head on the last ``h``, for every sequence of a history
    ``x (B, N, n, F)``: per scene (``per_scene``: step t reads all robots, ``x[b, :, t, :]`` flattened) or per
    robot (step t reads ``x[b, r, t, :]``); ``out (S, O) = h_n @ hw + hb``, S = B or B * N. Weights as
    :class:`_LSTMNet` holds them (transposed, gates ``i, f, o | g``, the two biases summed). Products accumulate
    over the input index (four rows of a weight per pass over the gate vector); ``sigmoid(x) = 1 / (1 + e^-x)``,
    ``tanh(x) = 2 / (1 + e^-2x) - 1``: exact to float rounding (absolute error ~1e-7), and NaN in, NaN out (no
    fast-math flags but FMA contraction)."""
    B, N, n, F = x.shape
    H = whh.shape[0]
    G, O = 4 * H, hw.shape[1]
    K = N * F if per_scene else F
    g = np.empty((n, G), dtype=wih.dtype)
    h = np.empty(H, dtype=wih.dtype)
    c = np.empty(H, dtype=wih.dtype)
    for s in range(B if per_scene else B * N):
        for t in range(n):
            g[t, :] = b
        for i in range(K):                                  # the input projections of all steps: wih read once
            for t in range(n):
                v = x[s, i // F, t, i % F] if per_scene else x[s // N, s % N, t, i]
                for j in range(G):
                    g[t, j] += v * wih[i, j]
        for t in range(n):
            gt = g[t]
            if t > 0:                                       # h = 0 at t = 0: no recurrent product
                i = 0
                while i + 4 <= H:
                    a0, a1, a2, a3 = h[i], h[i + 1], h[i + 2], h[i + 3]
                    for j in range(G):
                        gt[j] += a0 * whh[i, j] + a1 * whh[i + 1, j] + a2 * whh[i + 2, j] + a3 * whh[i + 3, j]
                    i += 4
                while i < H:
                    for j in range(G):
                        gt[j] += h[i] * whh[i, j]
                    i += 1
            for j in range(3 * H):
                if t > 0 or j < H or j >= 2 * H:            # c = 0 at t = 0: the forget gate is not needed
                    gt[j] = 1.0 / (1.0 + np.exp(-gt[j]))
            for j in range(3 * H, G):
                gt[j] = 2.0 / (1.0 + np.exp(-2.0 * gt[j])) - 1.0
            for j in range(H):
                c[j] = gt[j] * gt[3 * H + j] if t == 0 else gt[H + j] * c[j] + gt[j] * gt[3 * H + j]
                h[j] = gt[2 * H + j] * (2.0 / (1.0 + np.exp(-2.0 * c[j])) - 1.0)
        for j in range(O):
            out[s, j] = hb[j]
        for i in range(H):
            v = h[i]
            for j in range(O):
                out[s, j] += v * hw[i, j]


class _LSTMCompiled:
    """:class:`_LSTMNet`'s one-layer cell and head in ONE compiled call (numba, :func:`_lstm_head`), on its weights.

    On one scene the traced LSTM is ~20 small torch ops whose dispatch costs more than their arithmetic, while
    the matrix LSTM's products read 1.5 MB of weights per step (bandwidth-bound at ~50 GB/s here); one loop
    nest reads each weight once per forward and has no per-op overhead (measured 57 against 75 us a forward).
    A candidate for :func:`_fastest`, which keeps it only on shapes where it is the fastest."""

    def __init__(self, net: _LSTMNet):
        if net.layers != 1:
            raise ValueError(f"the compiled LSTM has one layer, got {net.layers}")
        self.per_scene, self.m = net.per_scene, net.m
        self.w = tuple(t.numpy() for t in (net.wih0, net.whh0, net.b0, net.hw, net.hb))    # views, no copies

    def __call__(self, x):                                  # x: (B, N, n, F)
        B, N = x.shape[0], x.shape[1]
        xs = np.ascontiguousarray(x.numpy(), dtype=self.w[0].dtype)
        out = np.empty((B if self.per_scene else B * N, self.w[3].shape[1]), dtype=self.w[0].dtype)
        _lstm_head(xs, self.per_scene, *self.w, out)
        return torch.from_numpy(out).reshape(B, N, self.m, 3)


class _GraphHead(nn.Module):
    """The two fully connected layers after the graph convolutions."""

    def _fc(self, model):
        lins = [m for m in model.fc if isinstance(m, nn.Linear)]
        if len(lins) != 2 or len(model.convs) != 2:
            raise ValueError("the GNN surrogate must be two graph convolutions then two Linear layers")
        self.register_buffer("fw0", _t(lins[0].weight.t()))
        self.register_buffer("fb0", _t(lins[0].bias))
        self.register_buffer("fw1", _t(lins[1].weight.t()))
        self.register_buffer("fb1", _t(lins[1].bias))
        self.m = model.n_future

    def head(self, z, x, B: int, N: int):
        """The output and whether the input ``x`` is all finite (checked here, in the traced graph: cheaper
        than an eager check; a non-finite input is recomputed by the plain model)."""
        z = torch.addmm(self.fb0, z.reshape(B * N, -1), self.fw0).relu_()
        return torch.addmm(self.fb1, z, self.fw1).reshape(B, N, self.m, 3), torch.isfinite(x).all()


class _GCNNet(_GraphHead):
    def __init__(self, model: GCNSurrogate):
        super().__init__()
        self._fc(model)
        for i, conv in enumerate(model.convs):
            if conv.improved:
                raise ValueError("fast GCN needs DenseGCNConv(improved=False)")
            self.register_buffer(f"w{i}", _t(conv.lin.weight.t()))
            self.register_buffer(f"b{i}", _t(conv.bias) if conv.bias is not None
                                 else torch.zeros(conv.out_channels, dtype=conv.lin.weight.dtype))

    def forward(self, x, adj):                              # x: (B, N, n, F); adj: (B, N, N) with self-loops
        B, N = x.shape[0], x.shape[1]
        dinv = adj.sum(-1).pow(-0.5)                        # degree >= 1 (self-loop): PyG's clamp(min=1) is a no-op
        a = dinv.unsqueeze(-1) * adj * dinv.unsqueeze(-2)  # D^-1/2 (A + I) D^-1/2, once for both layers
        z = x.reshape(B, N, -1)
        z = torch.baddbmm(self.b0, a, torch.matmul(z, self.w0)).relu_()
        z = torch.baddbmm(self.b1, a, torch.matmul(z, self.w1)).relu_()
        return self.head(z, x, B, N)


class _GATNet(_GraphHead):
    def __init__(self, model: GATSurrogate):
        super().__init__()
        self._fc(model)
        self.shapes = []
        for i, conv in enumerate(model.convs):
            H, C = conv.heads, conv.out_channels
            w = conv.lin.weight.detach()                    # (H * C, F_in), rows head-major
            wh = w.reshape(H, C, -1)
            a_src = torch.einsum("hcf,hc->fh", wh, conv.att_src.detach().reshape(H, C))   # W_h^T a_src,h
            a_dst = torch.einsum("hcf,hc->fh", wh, conv.att_dst.detach().reshape(H, C))
            self.register_buffer(f"w{i}", _t(torch.cat([w.t(), a_src, a_dst], 1)))        # (F_in, HC + 2H)
            bias = conv.bias if conv.bias is not None else torch.zeros(H * C if conv.concat else C, dtype=w.dtype)
            self.register_buffer(f"b{i}", _t(bias))
            self.shapes.append((H, C, bool(conv.concat), float(conv.negative_slope)))

    def forward(self, x, adj):                              # x: (B, N, n, F); adj: (B, N, N) with self-loops
        B, N = x.shape[0], x.shape[1]
        mask = torch.where(adj, 0.0, float("-inf")).to(x.dtype).unsqueeze(1)   # (B, 1, N, N), shared
        z = x.reshape(B, N, -1)
        for w, b, (H, C, concat, slope) in ((self.w0, self.b0, self.shapes[0]), (self.w1, self.b1, self.shapes[1])):
            p = torch.matmul(z, w)                                            # (B, N, HC + 2H)
            xw = p[..., :H * C].reshape(B, N, H, C).transpose(1, 2)           # (B, H, N, C)
            a_src = p[..., H * C:H * C + H].transpose(1, 2).unsqueeze(-2)     # (B, H, 1, N_j)
            a_dst = p[..., H * C + H:].transpose(1, 2).unsqueeze(-1)          # (B, H, N_i, 1)
            att = torch.softmax(F.leaky_relu(a_dst + a_src, slope) + mask, -1)
            out = torch.matmul(att, xw).transpose(1, 2)                       # (B, N, H, C)
            out = out.reshape(B, N, H * C) if concat else out.mean(2)
            z = (out + b).relu_()
        return self.head(z, x, B, N)


_NETS = {"mlp": _MLPNet, "cnn": _CNNNet, "lstm": _LSTMNet, "lstm_matrix": _LSTMNet, "gcn": _GCNNet, "gat": _GATNet}


class _Graph(nn.Module):
    """The radius graph of the last positions, WITH self-loops: the plain model's ops (``last_positions``,
    :func:`radius_adjacency`) with ``loop=True`` (finite positions are within the radius of themselves)
    in place of the layers' own self-loops; boolean (GAT) or in the model dtype (GCN)."""

    def __init__(self, model, dtype):
        super().__init__()
        self.register_buffer("span", model.in_span[:2].detach().clone())
        self.register_buffer("lo", model.in_lo[:2].detach().clone())
        self.radius, self.max_neighbours, self.dtype = model.radius, model.max_neighbours, dtype

    def forward(self, history):
        pos = history[:, :, -1, :2] * self.span + self.lo          # Surrogate.last_positions
        if self.max_neighbours is None:
            adj = radius_adjacency(pos, self.radius, None, loop=True)
        else:                                               # nearest-k counts neighbours only: loops after
            adj = radius_adjacency(pos, self.radius, self.max_neighbours)
            adj = adj | torch.eye(adj.shape[1], dtype=torch.bool)
        return adj if self.dtype is None else adj.to(self.dtype)


def _fastest(candidates: dict, x: torch.Tensor, rounds: int = 5, budget_s: float = 0.02) -> str:
    """The label of the fastest ``(graph, net)`` of ``candidates`` (label -> pair) on ``x``: the best single call of
    each, over ``rounds`` alternating rounds of at least ``budget_s`` seconds (and 3 calls) per candidate, after a
    warm-up; ties go to the first.

    Freezing decomposes ``addmm`` into ``mm`` + ``add`` (a fresh output per bias add): on one scene the traced
    graph still wins (no Python per op, about 1.3x), but on 100 scenes the eager rewrite measured up to 1.9x
    faster for the MLP and the LSTM, so the choice is measured per input shape."""
    def run(fns):
        graph, net = fns
        return net(x) if graph is None else net(x, graph(x))

    best = dict.fromkeys(candidates, math.inf)
    with torch.inference_mode():
        for fns in candidates.values():
            run(fns)
        for _ in range(rounds):
            for label, fns in candidates.items():
                start, calls = time.perf_counter(), 0
                while calls < 3 or time.perf_counter() - start < budget_s:
                    t0 = time.perf_counter()
                    run(fns)
                    best[label] = min(best[label], time.perf_counter() - t0)
                    calls += 1
    return min(best, key=best.get)


def _frozen(module: nn.Module, *args):
    """``module`` traced and frozen (TorchScript) on ``args``, warmed up: the profiling executor optimises the
    graph after a few calls."""
    with torch.inference_mode(False), torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")                     # TorchScript's deprecation / tracer notices
        fn = torch.jit.freeze(torch.jit.trace(module, args, check_trace=False))
        for _ in range(3):
            fn(*args)
    return fn


# -- the wrapper -------------------------------------------------------------------------------------------
class FastSurrogate(Surrogate):
    """Inference-only twin of a trained surrogate (module docstring); build it with :func:`fast_surrogate`."""

    def __init__(self, model: Surrogate, trace: bool = True):
        if isinstance(model, FastSurrogate):
            raise TypeError("model is already a FastSurrogate")
        kind = surrogate_kind(model)
        super().__init__(model.n_past, model.n_future, model.n_robots, model.scaler, dtype=model.dtype)
        with torch.no_grad():
            for name in ("in_lo", "in_span", "out_lo", "out_span"):  # the source's exact bounds
                getattr(self, name).copy_(getattr(model, name))
            net = _NETS[kind](model).eval()
            # label -> network: the rewrite (module docstring), and the variants measured against it per shape
            nets = {"eager": net}
            if kind == "cnn":
                nets["eager, shifted conv"] = _CNNNet(model, shifted=True).eval()
                nets["eager, windows, then shifted conv"] = _CNNNet(model, shifted=(False, True)).eval()
            elif kind in ("lstm", "lstm_matrix") and net.layers == 1:
                nets["numba"] = _LSTMCompiled(net)
            graph = _Graph(model, model.dtype if kind == "gcn" else None).eval() if kind in ("gcn", "gat") else None
        self.kind = kind
        self.fixed_robots = model.fixed_robots
        self.graph_based = graph is not None
        self.trace = bool(trace)
        if self.graph_based:
            self.radius, self.max_neighbours = model.radius, model.max_neighbours
        # plain attributes, not submodules: nothing of this is in state_dict() or follows .to()
        object.__setattr__(self, "_nets", nets)
        object.__setattr__(self, "_graph", graph)
        object.__setattr__(self, "_plain", model)           # for non-finite GNN inputs (module docstring)
        object.__setattr__(self, "_cache", {})              # (shape, dtype) -> (label, (graph, net))
        super().train(False)

    def __repr__(self):
        return f"FastSurrogate({self.kind}, trace={self.trace}, n_past={self.n_past}, n_future={self.n_future})"

    def train(self, mode: bool = True):
        if mode:
            raise RuntimeError("a FastSurrogate is inference-only: train the plain model and rebuild it")
        return super().train(False)

    def _apply(self, fn, *args, **kwargs):
        raise RuntimeError("a FastSurrogate keeps its source's dtype and device: rebuild it with "
                           "fast_surrogate(model.to(...))")

    def _compiled(self, history: torch.Tensor):
        """``(graph, net)`` for this input shape (cached): the fastest of the candidates on it (:func:`_fastest`,
        the label in :attr:`paths`): each network of ``_nets`` eager and, with ``trace=True``, its torch module
        traced + frozen (label ``"traced..."``); numba and eager only with ``trace=False``."""
        key = (history.shape, history.dtype)
        hit = self._cache.get(key)
        if hit is not None:
            return hit[1]
        candidates = {}
        x = torch.rand(history.shape, dtype=history.dtype)
        for label, net in self._nets.items():
            if self.trace and isinstance(net, nn.Module):
                if self.graph_based:                        # nearest-k (sort + scatter) does not trace: eager
                    graph = _frozen(self._graph, x) if self.max_neighbours is None else self._graph
                    candidates[label.replace("eager", "traced")] = (graph, _frozen(net, x, graph(x)))
                else:
                    candidates[label.replace("eager", "traced")] = (None, _frozen(net, x))
            candidates[label] = (self._graph, net)
        label = next(iter(candidates)) if len(candidates) == 1 else _fastest(candidates, x)
        if len(self._cache) >= _MAX_TRACED_SHAPES:
            self._cache.pop(next(iter(self._cache)))
        self._cache[key] = (label, candidates[label])
        return candidates[label]

    @property
    def paths(self) -> dict[tuple, str]:
        """``{history shape: label}`` of the shapes seen so far: the network each one runs (``"traced"``,
        ``"eager"``, ``"traced, shifted conv"``, ``"numba"``, ...; :meth:`_compiled`)."""
        return {tuple(shape): label for (shape, _), (label, _) in self._cache.items()}

    def prepare(self, *batch_sizes: int, n_robots: int | None = None) -> FastSurrogate:
        """Trace (and warm up) the network for histories of these scene counts now, so that no timed call
        pays for it (a few ms per shape); ``n_robots`` defaults to the model's. Returns ``self``."""
        N = self.n_robots if n_robots is None else int(n_robots)
        calls = self.graph_seconds, self.graph_calls
        for B in batch_sizes:
            x = torch.full((int(B), N, self.n_past, self.n_features), 0.5, dtype=self.dtype)
            x[..., :2] = torch.rand(x.shape[:-1] + (2,), generator=torch.Generator().manual_seed(0), dtype=self.dtype)
            with torch.inference_mode():
                for _ in range(3):
                    self(x)
        self.graph_seconds, self.graph_calls = calls
        return self

    def graph(self, history: torch.Tensor) -> torch.Tensor:
        """Adjacency ``(B, N, N)`` WITH self-loops (boolean for GAT, model dtype for GCN) of a scaled history's
        last positions: the plain model's graph plus the layers' self-loops; timed into ``graph_seconds``."""
        graph, _ = self._compiled(history)
        t0 = time.perf_counter()
        adj = graph(history)
        self.graph_seconds += time.perf_counter() - t0
        self.graph_calls += 1
        return adj

    def forward(self, history):
        self.check_history(history)
        if torch.is_inference_mode_enabled():
            return self._forward(history)
        with torch.inference_mode():
            return self._forward(history)

    def _forward(self, history):
        graph, net = self._compiled(history)
        if graph is None:
            return net(history)
        t0 = time.perf_counter()
        adj = graph(history)
        timer = self.__dict__                               # the timer, without nn.Module.__setattr__'s checks
        timer["graph_seconds"] += time.perf_counter() - t0
        timer["graph_calls"] += 1
        out, finite = net(history, adj)
        if not finite:                                      # diverged: the plain model's NaN-local masking
            plain = self._plain
            before = plain.graph_seconds
            out = plain(history)
            self.graph_seconds += plain.graph_seconds - before
        return out

    def predict_deltas(self, past: torch.Tensor) -> torch.Tensor:
        """As :meth:`Surrogate.predict_deltas`, without gradients (inference only)."""
        with torch.inference_mode():
            return super().predict_deltas(past)


def fast_surrogate(model: Surrogate, trace: bool = True) -> FastSurrogate:
    """The exact inference-only rewrite of a trained surrogate (module docstring): same weights (copied
    now), same ``forward`` signature and outputs. ``trace=False`` keeps the rewritten network eager (no
    ``torch.jit``). TypeError naming the allowed kinds for anything but the surrogates of :data:`FAST_KINDS`."""
    return FastSurrogate(model, trace=trace)


# -- multiply-adds ---------------------------------------------------------------------------------------
def forward_macs(model, n_robots: int | None = None) -> int:
    """Multiply-adds of one forward pass over ONE scene of ``n_robots`` robots (default the model's), counted
    from the layer shapes: every matmul / convolution term (a zero-padded conv position counts: the layer
    computes it) and the GAT attention dot products; element-wise work (biases, activations, softmax,
    normalisation, the LSTM gates' products) is not counted. The plain and the fast model count the same
    (the network of the plain model: an LSTM's first recurrent product on ``h = 0`` counts)."""
    kind = surrogate_kind(model)
    src = model._plain if isinstance(model, FastSurrogate) else model
    N = src.n_robots if n_robots is None else int(n_robots)
    n_in = src.n_past * src.n_features
    if kind == "mlp":
        return N * sum(m.in_features * m.out_features for m in src.net if isinstance(m, nn.Linear))
    if kind == "cnn":
        convs = sum(N * c.kernel_size[0] * c.in_channels * c.out_channels for c in src.conv if isinstance(c, nn.Conv1d))
        return convs + sum(m.in_features * m.out_features for m in src.fc if isinstance(m, nn.Linear))
    if kind == "lstm_matrix":                                          # one sequence of N*F features per scene
        lstm, total, f_in = src.lstm, 0, N * src.n_features
        for _ in range(lstm.num_layers):
            total += src.n_past * 4 * lstm.hidden_size * (f_in + lstm.hidden_size)
            f_in = lstm.hidden_size
        return total + src.head.in_features * src.head.out_features
    fc = N * sum(m.in_features * m.out_features for m in src.fc if isinstance(m, nn.Linear)) if kind != "lstm" else 0
    if kind == "lstm":
        lstm, total, f_in = src.lstm, 0, src.n_features
        for _ in range(lstm.num_layers):
            total += N * src.n_past * 4 * lstm.hidden_size * (f_in + lstm.hidden_size)
            f_in = lstm.hidden_size
        return total + N * src.head.in_features * src.head.out_features
    total, f_in = fc, n_in
    for conv in src.convs:
        if kind == "gcn":
            out = conv.out_channels
            total += N * f_in * out + N * N * out                      # lin, then (A_hat) @ (x W)
        else:
            out = conv.heads * conv.out_channels
            total += N * f_in * out + 2 * N * out + N * N * out        # lin, two attention dots, alpha @ x W
            out = out if conv.concat else conv.out_channels
        f_in = out
    return total
