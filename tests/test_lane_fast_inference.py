"""reprolib.lane.fast_inference: the exact inference-only rewrites equal the plain surrogates (no timings)."""
import numpy as np
import pytest
import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from reprolib.lane.fast_inference import FAST_KINDS, FastSurrogate, _CNNNet, fast_surrogate, forward_macs, surrogate_kind
from reprolib.lane.rollout import closed_loop, time_closed_loop
from reprolib.lane.surrogates import SURROGATES, make_surrogate
from reprolib.lane.windows import Scaler

N_ROBOTS, N_PAST, N_FUTURE = 20, 2, 3          # the trained surrogates' shapes (data/r2/surrogates)
TOL = 1e-5


@pytest.fixture(scope="module")
def scaler():
    # positions over a 3 m x 3 m box: uniform random scaled inputs give sparse radius graphs (0.5 m)
    return Scaler(in_lo=[-1.5, -1.5, -1.0, -1.0], in_hi=[1.5, 1.5, 1.0, 1.0],
                  out_lo=[-0.01, -0.01, -0.05], out_hi=[0.01, 0.01, 0.05])


def model(name, scaler, seed=0, **kwargs):
    m = make_surrogate(name, N_PAST, N_FUTURE, N_ROBOTS, scaler=scaler, seed=seed, **kwargs).eval()
    with torch.no_grad():                       # trained-like: non-zero biases (init leaves some at 0)
        g = torch.Generator().manual_seed(seed + 1)
        for p in m.parameters():
            p.add_(0.05 * torch.randn(p.shape, generator=g))
    return m


def history(B, seed=0):
    return torch.rand(B, N_ROBOTS, N_PAST, 4, generator=torch.Generator().manual_seed(seed))


def max_diff(a, b):
    assert a.shape == b.shape and a.dtype == b.dtype
    return float((a - b).abs().max())


def assert_same_nan_pattern(out, ref):
    """The plain output has NaN, scene 0 (no bad input) none; the fast output has NaN exactly there and equals
    the plain one elsewhere to TOL."""
    assert ref.isnan().any() and not ref[0].isnan().any()
    assert torch.equal(out.isnan(), ref.isnan())
    assert float((out - ref).nan_to_num().abs().max()) <= TOL


@pytest.mark.parametrize("trace", [True, False], ids=["traced", "eager"])
@pytest.mark.parametrize("name", SURROGATES)
def test_fast_equals_plain_single_and_batched(name, trace, scaler):
    plain = model(name, scaler)
    fast = fast_surrogate(plain, trace=trace)
    assert isinstance(fast, FastSurrogate) and fast.kind == name == surrogate_kind(fast)
    for B in (1, 100):                          # one scenario, and the benchmark's batch of 100 scenes
        x = history(B, seed=B)
        if name in ("gcn", "gat"):              # the graphs are neither empty nor complete
            n_edges = plain.graph(x).sum(dim=(1, 2))
            assert n_edges.float().mean() > 2 and int(n_edges.max()) < N_ROBOTS * (N_ROBOTS - 1)
        with torch.no_grad():
            ref = plain(x)
        for _ in range(4):                      # the profiling executor re-optimises a traced graph after a few calls
            out = fast(x)
            assert max_diff(out, ref) <= TOL, (name, B)
        with torch.inference_mode():            # as in rollout.closed_loop
            assert max_diff(fast(x), ref) <= TOL


@pytest.mark.parametrize("name,kwargs", [("cnn", {"kernel": 4, "channels": 8}), ("cnn", {"kernel": 1}),
                                         ("lstm", {"num_layers": 2, "hidden": 16}),
                                         ("lstm_matrix", {"num_layers": 2, "hidden": 16}), ("gcn", {"max_neighbours": 2}),
                                         ("gat", {"max_neighbours": 3, "heads": 3, "hidden": 8})])
def test_fast_equals_plain_other_sizes(name, kwargs, scaler):
    plain = model(name, scaler, seed=3, **kwargs)
    fast = fast_surrogate(plain)
    x = history(5, seed=7)
    with torch.no_grad():
        assert max_diff(fast(x), plain(x)) <= TOL


@pytest.mark.parametrize("name", ["gcn", "gat"])
def test_non_finite_history_gives_the_plain_nan_pattern(name, scaler):
    plain = model(name, scaler)
    fast = fast_surrogate(plain)
    x = history(3, seed=11)
    x[1, 4, 0, 2] = float("nan")
    x[2, 7, 1, 0] = float("inf")
    with torch.no_grad():
        ref = plain(x)
    out = fast(x)
    assert_same_nan_pattern(out, ref)


def test_closed_loop_and_graph_timer(scaler):
    rng = np.random.default_rng(0)
    past = np.cumsum(rng.normal(0, 0.005, (4, N_ROBOTS, N_PAST, 3)), axis=2)
    past[..., :2] += rng.uniform(-1.2, 1.2, (4, N_ROBOTS, 1, 2))
    for name in FAST_KINDS:
        plain = model(name, scaler)
        fast = fast_surrogate(plain)
        ref = closed_loop(plain, past, 5)
        poses, t = time_closed_loop(fast, past, 5)
        np.testing.assert_allclose(poses, ref, rtol=0, atol=1e-5)
        assert (fast.graph_calls == 5 and t["graph_seconds"] > 0) if name in ("gcn", "gat") else t["graph_seconds"] == 0
        assert t["scenes"] == 4 and not fast.training
        np.testing.assert_allclose(fast.predict_deltas(torch.as_tensor(past)).numpy(),
                                   plain.predict_deltas(torch.as_tensor(past)).detach().numpy(), atol=1e-6)


def test_weights_are_copied_and_inference_only(scaler):
    plain = model("mlp", scaler)
    fast = fast_surrogate(plain)
    x = history(2)
    before = fast(x).clone()
    with torch.no_grad():
        plain.net[0].bias.add_(1.0)             # later changes of the source do not leak in: rebuild
    assert torch.equal(fast(x), before)
    assert fast.state_dict().keys() == {"in_lo", "in_span", "out_lo", "out_span"}
    with pytest.raises(RuntimeError, match="inference-only"):
        fast.train()
    with pytest.raises(RuntimeError, match="rebuild"):
        fast.to(torch.float64)
    with pytest.raises(ValueError, match="n_past=2"):
        fast(torch.zeros(1, N_ROBOTS, 3, 4))
    with pytest.raises(TypeError, match="already"):
        fast_surrogate(fast)


def test_refuses_unknown_models(scaler):
    class MyMLP(type(model("mlp", scaler))):
        pass

    for bad in (nn.Linear(8, 9), MyMLP(N_PAST, N_FUTURE, N_ROBOTS, scaler=scaler)):
        with pytest.raises(TypeError) as err:
            fast_surrogate(bad)
        for kind in ("mlp", "cnn", "lstm", "gcn", "gat"):
            assert kind in str(err.value)
        with pytest.raises(TypeError, match="allowed"):
            forward_macs(bad)


# -- multiply-adds ------------------------------------------------------------------------------------------
def test_forward_macs_hand_counts(scaler):
    # one hidden layer of each kind, counted by hand (N = 20 robots, n = 2 poses x 4 features = 8 inputs, m = 3)
    N, n_in, out = 20, 8, 9
    mlp = model("mlp", scaler, hidden=5)                       # 8 -> 5 -> 5 -> 9 per robot
    assert forward_macs(mlp) == N * (n_in * 5 + 5 * 5 + 5 * out) == 2200
    cnn = model("cnn", scaler, channels=4, kernel=3, hidden=6)  # convs 8 -> 4 -> 4 on 20 robots, fc 80 -> 6 -> 180
    assert forward_macs(cnn) == N * 3 * (8 * 4 + 4 * 4) + 80 * 6 + 6 * 180 == 4440
    lstm = model("lstm", scaler, hidden=3)                      # 2 steps x 4 gates x 3 x (4 in + 3 hidden), head 3 -> 9
    assert forward_macs(lstm) == N * (2 * 4 * 3 * (4 + 3) + 3 * out) == 3900
    lstm_m = model("lstm_matrix", scaler, hidden=3)             # per scene: 2 steps x 4 gates x 3 x (80 in + 3), 3 -> 180
    assert forward_macs(lstm_m) == 2 * 4 * 3 * (N * 4 + 3) + 3 * N * out == 2532
    gcn = model("gcn", scaler, hidden=2)                        # x W (8 -> 2), A x W (20 x 20 x 2), twice; fc 2-2-9
    assert forward_macs(gcn) == N * (8 * 2 + N * 2) + N * (2 * 2 + N * 2) + N * (2 * 2 + 2 * 9) == 2440
    gat = model("gat", scaler, hidden=2, heads=2)               # + 2 attention dots per head and node
    assert forward_macs(gat) == (N * (8 * 4 + 2 * 4 + N * 4) + N * (4 * 4 + 2 * 4 + N * 4)
                                 + N * (4 * 2 + 2 * 9)) == 5000
    assert forward_macs(fast_surrogate(gat)) == forward_macs(gat) and forward_macs(gat, n_robots=1) < 5000


@pytest.mark.parametrize("name", ["mlp", "cnn", "gcn", "gat"])
def test_forward_macs_match_torch_flop_counter(name, scaler):
    """torch's FlopCounterMode (2 flops per multiply-add) counts the matmuls and convolutions of the plain model;
    its fused LSTM kernel and PyG's element-wise GAT attention dots are not counted there."""
    m = model(name, scaler)
    with torch.no_grad(), FlopCounterMode(display=False) as counter:
        m(history(1))
    counted = counter.get_total_flops() // 2
    if name == "gat":
        counted += sum(2 * N_ROBOTS * c.heads * c.out_channels for c in m.convs)
    assert forward_macs(m) == counted


def test_prepare_traces_ahead_and_keeps_the_timer(scaler):
    fast = fast_surrogate(model("gat", scaler))
    assert fast.prepare(1, 6) is fast and fast.graph_calls == 0 and fast.graph_seconds == 0.0
    assert {key[0][0] for key in fast._cache} == {1, 6}
    x = history(6)
    with torch.no_grad():
        assert max_diff(fast(x), fast._plain(x)) <= TOL
    assert len(fast._cache) == 2                # no new trace for a prepared shape


def test_the_fastest_candidate_is_kept_per_shape(scaler):
    """_fastest keeps the quickest (graph, net) pair, wherever it is; paths reports the choice per shape."""
    import time as _time

    from reprolib.lane.fast_inference import _fastest

    def slow(x):
        _time.sleep(0.002)
        return x

    def quick(x):
        return x

    x = torch.zeros(1, 3)
    assert _fastest({"a": (None, quick), "b": (None, slow)}, x, rounds=1, budget_s=0.0) == "a"
    assert _fastest({"a": (None, slow), "b": (None, slow), "c": (None, quick)}, x, rounds=1, budget_s=0.0) == "c"
    model = fast_surrogate(make_surrogate("mlp", 2, 1, 4, scaler=scaler, seed=0)).prepare(1, 3)
    assert set(model.paths.values()) <= {"traced", "eager"} and {s[0] for s in model.paths} == {1, 3}
    cnn = fast_surrogate(make_surrogate("cnn", 2, 1, 4, scaler=scaler, seed=0)).prepare(2)
    assert set(cnn.paths.values()) <= {f"{how}{variant}" for how in ("traced", "eager")
                                       for variant in ("", ", shifted conv", ", windows, then shifted conv")}
    eager = fast_surrogate(make_surrogate("lstm", 2, 1, 4, scaler=scaler, seed=0), trace=False).prepare(2)
    assert set(eager.paths.values()) <= {"eager", "numba"}              # no torch.jit with trace=False
    mlp = fast_surrogate(make_surrogate("mlp", 2, 1, 4, scaler=scaler, seed=0), trace=False).prepare(2)
    assert set(mlp.paths.values()) == {"eager"}                          # one candidate: nothing to measure


@pytest.mark.parametrize("name,kwargs", [("cnn", {}), ("cnn", {"kernel": 4, "channels": 8}), ("cnn", {"kernel": 1}),
                                         ("cnn", {"kernel": 5}), ("lstm", {}), ("lstm_matrix", {}),
                                         ("lstm", {"hidden": 7})])
def test_every_candidate_network_equals_the_plain_model(name, kwargs, scaler):
    """Each network _fastest may pick (the CNN's shifted conv, the compiled one-layer LSTM), eager and traced,
    equals the plain model to 1e-5, one scene and many; the variants are offered for these kinds."""
    plain = model(name, scaler, seed=5, **kwargs)
    fast = fast_surrogate(plain)
    assert len(fast._nets) == (3 if name == "cnn" else 2)
    for B in (1, 7):
        x = history(B, seed=B + 20)
        with torch.no_grad():
            ref = plain(x)
            for label, net in fast._nets.items():
                assert max_diff(net(x), ref) <= TOL, label
                if isinstance(net, nn.Module):
                    traced = torch.jit.freeze(torch.jit.trace(net.eval(), (x,), check_trace=False))
                    assert max_diff(traced(x), ref) <= TOL, label


@pytest.mark.parametrize("name", ["lstm", "lstm_matrix"])
def test_compiled_lstm_keeps_the_nan_pattern_and_one_layer(name, scaler):
    """NaN in, NaN out exactly where the plain LSTM gives it (no fast-math); two-layer LSTMs get no compiled twin."""
    plain = model(name, scaler)
    compiled = fast_surrogate(plain)._nets["numba"]
    x = history(3, seed=2)
    x[1, 4, 0, 2] = float("nan")
    with torch.no_grad():
        ref = plain(x)
    out = compiled(x)
    assert_same_nan_pattern(out, ref)
    assert "numba" not in fast_surrogate(model(name, scaler, num_layers=2, hidden=8))._nets


def test_cnn_variant_takes_one_choice_per_conv_layer(scaler):
    plain = model("cnn", scaler, seed=1)
    assert _CNNNet(plain, shifted=(False, True)).shifted == (False, True)
    assert _CNNNet(plain, shifted=True).shifted == (True, True)
    with pytest.raises(ValueError, match="one per conv layer"):
        _CNNNet(plain, shifted=(True,))
