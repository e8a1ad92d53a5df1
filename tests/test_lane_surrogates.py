"""reprolib.lane surrogates (R2 chapter 3): windows, scaler, graphs, the six models, training, rollouts."""
import numpy as np
import pytest
import torch

from reprolib.lane.simulator import LaneScenario, simulate
from reprolib.lane.track import Track, wrap_angle
from reprolib.lane.graphs import knn_graph, radius_adjacency, radius_graph
from reprolib.lane.rollout import (OracleSurrogate, ade, closed_loop, fde, heading_error, lane_accuracy, open_loop,
                                   predicted_lanes, reference, time_closed_loop)
from reprolib.lane.surrogates import SURROGATES, make_surrogate
from reprolib.lane.training import _perturb, train_surrogate
from reprolib.lane.windows import Scaler, make_windows, run_poses, shift_history
from reprolib.common.torch_training import TrainingDiverged

N_ROBOTS = 20


@pytest.fixture(scope="module")
def runs():
    """Two short real runs (seeds 0 and 1, 60 steps = 1.9 s each)."""
    return [simulate(LaneScenario.from_seed(seed), 60) for seed in (0, 1)]


@pytest.fixture(scope="module")
def scaler(runs):
    return Scaler.fit(make_windows(runs[:1], 3, 2))


def synthetic_run(T=12, N=3):
    """Robots on circles through theta = +-pi (so angle deltas must be wrapped)."""
    phase = np.pi - 0.05 * (np.arange(T)[:, None] - T // 2) * (1 + np.arange(N)[None, :])
    return {"x": np.cos(phase), "y": np.sin(phase) + 0.1 * np.arange(N),
            "theta": wrap_angle(phase), "lane": np.zeros((T, N), np.int8)}


# -- windows and scaler ---------------------------------------------------------------------------------
def test_windows_shapes_and_wrapped_deltas(runs):
    run = synthetic_run()
    poses = run_poses(run)
    n, m = 3, 2
    w = make_windows(run, n, m)
    T = len(poses)
    assert w.past.shape == (T - n - m + 1, 3, n, 3) and w.target.shape == (T - n - m + 1, 3, m, 3)
    assert w.history.shape == (T - n - m + 1, 3, n, 4)
    for s, t in enumerate(w.step):
        np.testing.assert_array_equal(w.past[s], poses[t - n + 1:t + 1].transpose(1, 0, 2))
        np.testing.assert_array_equal(w.future[s], poses[t + 1:t + m + 1].transpose(1, 0, 2))
        for k in range(1, m + 1):
            expect = poses[t + k] - poses[t + k - 1]
            expect[:, 2] = wrap_angle(expect[:, 2])
            np.testing.assert_allclose(w.target[s, :, k - 1], expect, atol=1e-15)
    # the headings cross -pi/pi: raw differences near 2 pi, wrapped ones small
    assert np.ptp(poses[..., 2]) > 6 and np.abs(w.target[..., 2]).max() < 0.2
    np.testing.assert_allclose(w.history[..., 2], np.cos(w.past[..., 2]))
    # pooled across runs, in run then step order, with a stride
    w2 = make_windows(runs, 1, 1, stride=2)
    assert w2.past.shape == (2 * 30, N_ROBOTS, 1, 3)
    assert list(w2.run[:2]) == [0, 0] and w2.run[-1] == 1 and list(w2.step[:3]) == [0, 2, 4]
    sub = w2.subset(w2.run == 1)
    assert len(sub) == 30 and np.all(sub.run == 1)


def test_scaler_round_trip_fitted_on_train_only(runs):
    train, val = make_windows(runs[0], 2, 2), make_windows(runs[1], 2, 2)
    sc = Scaler.fit(train)
    h, t = train.history.reshape(-1, 4), train.target.reshape(-1, 3)
    np.testing.assert_array_equal(sc.in_lo, h.min(0))
    np.testing.assert_array_equal(sc.out_hi, t.max(0))
    assert sc != Scaler.fit(val)
    X, Y = sc.transform(train)
    assert X.min() == 0.0 and X.max() == 1.0 and Y.min() == 0.0 and Y.max() == 1.0
    Xv, Yv = sc.transform(val)                       # other data may leave [0, 1]
    np.testing.assert_allclose(sc.inverse_history(Xv), val.history, atol=1e-12)
    np.testing.assert_allclose(sc.inverse_targets(Yv), val.target, atol=1e-15)
    yt = sc.transform_targets(torch.as_tensor(val.target, dtype=torch.float32))
    assert yt.dtype == torch.float32
    np.testing.assert_allclose(yt.numpy(), Yv, atol=1e-5)
    # a constant feature maps to 0 and back
    const = Scaler(in_lo=(1, 0, 0, 0), in_hi=(1, 1, 1, 1), out_lo=(0, 0, 0), out_hi=(1, 1, 1))
    assert const.transform_history(np.ones(4))[0] == 0.0 and const.inverse_history(np.zeros(4))[0] == 1.0
    with pytest.raises(ValueError, match="in_hi must be >= in_lo"):
        Scaler(in_lo=(1, 0, 0, 0), in_hi=(0, 1, 1, 1), out_lo=(0, 0, 0), out_hi=(1, 1, 1))


def test_shift_history_wraps():
    past = torch.tensor([[[[0.0, 0.0, 3.1], [1.0, 2.0, 3.1]]]], dtype=torch.float64)
    new = shift_history(past, torch.tensor([[[0.5, -0.5, 0.1]]], dtype=torch.float64))
    np.testing.assert_allclose(new[0, 0, 0].numpy(), [1.0, 2.0, 3.1])
    np.testing.assert_allclose(new[0, 0, 1].numpy(), [1.5, 1.5, 3.2 - 2 * np.pi])


# -- graphs ---------------------------------------------------------------------------------------------
def brute_edges(pos, keep):
    """Sorted (source, target) flat pairs from keep(b, i, j, dists of target i)."""
    B, N, _ = pos.shape
    edges = []
    for b in range(B):
        for i in range(N):
            d = np.hypot(*(pos[b] - pos[b, i]).T)
            for j in range(N):
                if keep(i, j, d):
                    edges.append((b * N + j, b * N + i))
    return sorted(edges, key=lambda e: (e[1], e[0]))


def as_pairs(edge_index):
    assert edge_index.dtype == torch.int64 and edge_index.shape[0] == 2
    return [tuple(e) for e in edge_index.T.tolist()]


def test_graph_builders_match_brute_force():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 2, (4, 15, 2))
    pos[1, 3] = pos[1, 7]                                            # a duplicate point (distance ties)
    tpos = torch.as_tensor(pos)
    r = 0.6
    assert as_pairs(radius_graph(tpos, r)) == brute_edges(pos, lambda i, j, d: i != j and d[j] <= r)
    assert as_pairs(radius_graph(tpos, r, loop=True)) == brute_edges(pos, lambda i, j, d: d[j] <= r)

    def nearest(k, loop):
        def keep(i, j, d):
            cand = [c for c in range(len(d)) if loop or c != i]
            return j in sorted(cand, key=lambda c: (d[c], c))[:k]
        return keep

    def radius_nearest(i, j, d, k=3):
        return i != j and d[j] <= r and nearest(k, False)(i, j, np.where(d <= r, d, np.inf))

    assert as_pairs(radius_graph(tpos, r, max_neighbours=3)) == brute_edges(pos, radius_nearest)
    adj = radius_adjacency(tpos, r)                                  # the dense mask the GNNs take
    assert adj.shape == (4, 15, 15) and adj.dtype == torch.bool
    assert sorted((b * 15 + j, b * 15 + i) for b, i, j in adj.nonzero().tolist()) == \
        sorted(brute_edges(pos, lambda i, j, d: i != j and d[j] <= r))
    for k, loop in ((1, False), (4, False), (14, False), (2, True)):
        assert as_pairs(knn_graph(tpos, k, loop=loop)) == brute_edges(pos, nearest(k, loop))
    # float32 positions, a single scene, and a NaN robot with no edges
    p32 = tpos[:1].float().clone()
    p32[0, 0] = float("nan")
    e = radius_graph(p32, 10.0)
    assert e.shape[1] == 14 * 13 and not (e == 0).any()
    assert not (knn_graph(p32, 3) == 0).any()


# -- models ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", SURROGATES)
def test_model_output_shapes(name, runs):
    for n in (1, 3):
        for m in (1, 2):
            w = make_windows(runs[0], n, m)
            sc = Scaler.fit(w)
            model = make_surrogate(name, n, m, N_ROBOTS, scaler=sc)
            x = torch.as_tensor(sc.transform(w.subset(slice(0, 4)))[0], dtype=torch.float32)
            y = model(x)
            assert y.shape == (4, N_ROBOTS, m, 3) and y.dtype == torch.float32
            assert model.predict_deltas(torch.as_tensor(w.past[:2])).dtype == torch.float64
    assert (model.graph_calls > 0) == (name in ("gcn", "gat"))
    if name in ("cnn", "lstm_matrix"):             # per-scene models read all 20 robots at once
        assert model.fixed_robots
        with pytest.raises(ValueError, match="needs N=20 robots"):
            model(x[:, :5])
    else:                                         # per-robot and graph models take any robot count
        assert model(x[:, :5]).shape == (4, 5, 2, 3)
    with pytest.raises(ValueError, match="n_past=3"):
        model(x[:, :, :1])


@pytest.mark.parametrize("name", ["gcn", "gat"])
def test_dense_gnn_equals_message_passing_layers(name, runs, scaler):
    """The surrogates' dense GNN layers compute what PyG's sparse GCNConv / GATConv (self-loops added)
    compute on the edge list of the same radius graph, with the same weights."""
    from torch_geometric.nn import GATConv, GCNConv
    model = make_surrogate(name, 3, 2, N_ROBOTS, scaler=scaler, seed=3, radius=0.4)
    x = torch.as_tensor(scaler.transform(make_windows(runs[1], 3, 2).subset(slice(0, 6)))[0], dtype=torch.float32)
    x[2, 4, -1, :2] = float("nan")                           # a diverged robot: no neighbours, NaN itself
    busiest = int(radius_adjacency(model.last_positions(x)[3:4], model.radius).sum(-1).argmax())
    x[3, busiest, 0, 2] = float("nan")    # NaN heading, finite position: NaN spreads to its neighbours
    edge_index = radius_graph(model.last_positions(x), model.radius)
    B, N = x.shape[:2]
    z = x.reshape(B * N, -1)
    for dense in model.convs:
        if name == "gcn":
            sparse = GCNConv(dense.in_channels, dense.out_channels)
        else:
            sparse = GATConv(dense.in_channels, dense.out_channels, heads=dense.heads)
        sparse.load_state_dict({k: v.reshape(sparse.state_dict()[k].shape) for k, v in dense.state_dict().items()})
        z = torch.relu(sparse(z, edge_index))
    expected = model.fc(z).reshape(B, N, 2, 3)
    got = model(x)
    finite = torch.isfinite(expected)
    assert torch.equal(finite, torch.isfinite(got)) and finite[0].all() and not finite[2, 4].any()
    assert finite[2].sum() == (N - 1) * 6 and 1 < (~finite[3].all(-1).all(-1)).sum() < N
    torch.testing.assert_close(got[finite], expected[finite], rtol=1e-5, atol=1e-6)
    assert edge_index.shape[1] > 2 * B              # the graphs have edges beyond the self-loops


@pytest.mark.parametrize("name", SURROGATES)
def test_tiny_overfit(name, runs, scaler):
    w = make_windows(runs[0], 3, 2).subset(np.arange(10, 60, 10))     # 5 scenes x 20 robots
    model = make_surrogate(name, 3, 2, N_ROBOTS, scaler=scaler, seed=0)
    rec = train_surrogate(model, w, w, epochs=150, lr=3e-3, batch_size=5, seed=0)
    assert rec.steps == 150 and len(rec.train_loss) == len(rec.val_loss) == 150
    assert rec.val_loss[-1] < rec.val_loss[0] / 20, (rec.val_loss[0], rec.val_loss[-1])


def test_same_seed_same_weights(runs, scaler):
    w = make_windows(runs[0], 3, 3).subset(slice(0, 40, 4))

    def trained(name, seed, **kw):
        model = make_surrogate(name, 3, 2, N_ROBOTS, scaler=scaler, seed=0)
        train_surrogate(model, w, None, epochs=3, lr=1e-3, batch_size=4, seed=seed, **kw)
        return model.state_dict()

    for name, kw in (("gat", {}), ("mlp", {"noise_std": 0.01, "rollout_steps": 2})):
        a, b, c = trained(name, 1, **kw), trained(name, 1, **kw), trained(name, 2, **kw)
        assert all(torch.equal(a[k], b[k]) for k in a)
        assert not all(torch.equal(a[k], c[k]) for k in a)
    m1 = make_surrogate("lstm", 3, 2, N_ROBOTS, scaler=scaler, seed=5)
    m2 = make_surrogate("lstm", 3, 2, N_ROBOTS, scaler=scaler, seed=5)
    assert all(torch.equal(p, q) for p, q in zip(m1.parameters(), m2.parameters()))


def test_divergence_raises(runs, scaler):
    w = make_windows(runs[0], 3, 2).subset(slice(0, 20))
    model = make_surrogate("mlp", 3, 2, N_ROBOTS, scaler=scaler)
    with pytest.raises(TrainingDiverged, match="at epoch [0-9]+, step"):
        train_surrogate(model, w, None, epochs=20, lr=1e30, batch_size=2, seed=0)


def test_noise_injection_targets_lead_back_to_the_data(runs):
    w = make_windows(runs[0], 4, 2).subset(slice(0, 6))
    past, target = torch.as_tensor(w.past), torch.as_tensor(w.target)
    noisy, corrected = _perturb(past, target, 0.02, torch.Generator().manual_seed(0))
    assert 0.005 < (noisy - past)[..., :2].abs().mean() < 0.05
    # noisy last pose + corrected first delta = true next pose; later deltas untouched
    nxt = noisy[:, :, -1] + corrected[:, :, 0]
    np.testing.assert_allclose(nxt[..., :2].numpy(), w.future[:, :, 0, :2], atol=1e-12)
    np.testing.assert_allclose(wrap_angle(nxt[..., 2].numpy() - w.future[:, :, 0, 2]), 0, atol=1e-12)
    assert torch.equal(corrected[:, :, 1], target[:, :, 1])


def test_rollout_training_runs_and_checks_the_horizon(runs, scaler):
    w = make_windows(runs[0], 3, 4).subset(slice(0, 50, 5))
    model = make_surrogate("gcn", 3, 2, N_ROBOTS, scaler=scaler)
    rec = train_surrogate(model, w, w, epochs=20, lr=3e-3, batch_size=5, seed=0, rollout_steps=3, noise_std=0.005)
    assert rec.rollout_steps == 3 and rec.val_loss[-1] < rec.val_loss[0]
    with pytest.raises(ValueError, match="n_future=4, need >= 5"):
        train_surrogate(model, w, None, epochs=1, lr=1e-3, batch_size=5, seed=0, rollout_steps=4)


# -- rollouts and metrics -------------------------------------------------------------------------------
def test_oracle_reproduces_the_run(runs, scaler):
    run = runs[1]
    n, m = 3, 2
    oracle = OracleSurrogate(run, n, m, scaler=scaler)
    ref = reference(run, [2, 10, 31], n, 25)
    poses = closed_loop(oracle, ref["history"], 25)
    assert poses.shape == (3, 26, N_ROBOTS, 3)
    np.testing.assert_allclose(poses[..., :2], ref["poses"][..., :2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(wrap_angle(poses[..., 2] - ref["poses"][..., 2]), 0, atol=1e-9)
    assert lane_accuracy(poses, ref["lane"], Track()) == 1.0
    w = make_windows(run, n, m)
    pred = open_loop(oracle, w, batch_size=16)
    np.testing.assert_allclose(pred[..., :2], w.future[..., :2], rtol=0, atol=1e-9)
    assert ade(pred, w.future) < 1e-9 and fde(pred, w.future, time_axis=2) < 1e-9
    _, timing = time_closed_loop(oracle, ref["history"], 5)
    assert timing["graph_seconds"] == 0.0 and timing["seconds"] > 0 and timing["steps"] == 5


def test_closed_loop_timing_counts_graphs(runs, scaler):
    model = make_surrogate("gat", 3, 2, N_ROBOTS, scaler=scaler)
    ref = reference(runs, [5, 7], 3, 10)
    poses, timing = time_closed_loop(model, ref["history"], 10)
    assert poses.shape == (2, 11, N_ROBOTS, 3) and np.array_equal(poses[:, 0], ref["poses"][:, 0])
    assert model.graph_calls == 10 and 0 < timing["graph_seconds"] < timing["seconds"]
    assert timing["model_seconds"] == pytest.approx(timing["seconds"] - timing["graph_seconds"])


def test_metrics_hand_computed():
    true = np.zeros((1, 2, 2, 3))                     # (B, T, N, 3)
    pred = true.copy()
    pred[0, 0, 0, :2] = [3.0, 4.0]                    # 5 m off at t=0
    pred[0, 1, 1, :2] = [0.0, 1.0]                    # 1 m off at t=1
    pred[0, 1, 0, 2], true[0, 1, 0, 2] = 3.0, -3.0    # heading error wraps: 2 pi - 6
    assert ade(pred, true) == pytest.approx(6.0 / 4)
    assert fde(pred, true) == pytest.approx(0.5)      # t=1: errors 0 and 1
    assert fde(pred[:, :1], true[:, :1]) == pytest.approx(2.5)   # t=0: errors 5 and 0
    swap = (0, 2, 1, 3)                               # the (S, N, m, 3) layout of windows
    assert fde(pred.transpose(swap), true.transpose(swap), time_axis=2) == pytest.approx(0.5)
    assert heading_error(pred, true) == pytest.approx((2 * np.pi - 6.0) / 4)
    tr = Track()
    s = np.array([0.3, 2.0, 4.0, 6.0])
    lanes = np.array([0, 1, 2, 1])
    x, y, th = tr.lane_pose(s, lanes)
    poses = np.stack([x, y, th], -1)
    assert list(predicted_lanes(poses, tr)) == [0, 1, 2, 1]
    poses[3, :2] = np.nan
    assert lane_accuracy(poses, [0, 1, 1, 1], tr) == pytest.approx(0.5)   # lane 2 != 1, NaN is wrong


# -- argument checks ------------------------------------------------------------------------------------
def test_bad_arguments(runs, scaler):
    w = make_windows(runs[0], 3, 2).subset(slice(0, 4))
    with pytest.raises(ValueError, match="allowed: mlp, cnn, lstm, lstm_matrix, gcn, gat, residual_mlp, knn_residual_mlp"):
        make_surrogate("rnn", 3, 2, N_ROBOTS, scaler=scaler)
    with pytest.raises(ValueError, match="n_past must be an integer >= 1"):
        make_surrogate("mlp", 0, 2, N_ROBOTS, scaler=scaler)
    with pytest.raises(ValueError, match="radius must be > 0"):
        make_surrogate("gcn", 3, 2, N_ROBOTS, scaler=scaler, radius=-1.0)
    model = make_surrogate("mlp", 3, 2, N_ROBOTS, scaler=scaler)
    good = dict(epochs=1, lr=1e-3, batch_size=2, seed=0)
    for bad, msg in (({"epochs": 0}, "epochs must be an integer >= 1"), ({"batch_size": -1}, "batch_size"),
                     ({"lr": 0.0}, "lr must be"), ({"noise_std": -0.1}, "noise_std must be"),
                     ({"rollout_steps": 0}, "rollout_steps must be")):
        with pytest.raises(ValueError, match=msg):
            train_surrogate(model, w, None, **{**good, **bad})
    with pytest.raises(ValueError, match="n_past=2, the model needs 3"):
        train_surrogate(model, make_windows(runs[0], 2, 2), None, **good)
    with pytest.raises(ValueError, match="n_steps must be an integer >= 0"):
        closed_loop(model, w.past, -1)
    with pytest.raises(ValueError, match="initial_history must be raw poses"):
        closed_loop(model, w.history, 2)
    with pytest.raises(ValueError, match="k must be an integer in 1..19"):
        knn_graph(torch.zeros(1, 20, 2), 20)
    with pytest.raises(ValueError, match="n_past must be an integer >= 1"):
        make_windows(runs[0], 0, 1)
    with pytest.raises(ValueError, match="fewer than n_past"):
        make_windows(runs[0], 50, 20)
    with pytest.raises(ValueError, match="robots"):
        make_windows([runs[0], synthetic_run()], 1, 1)
    with pytest.raises(ValueError, match="match no step"):
        OracleSurrogate(runs[0], 3, 2, scaler=scaler)(torch.zeros(1, N_ROBOTS, 3, 4, dtype=torch.float64))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_compiled_feedback_step_is_the_numpy_update_bit_for_bit(dtype):
    """rollout._feed_back (one closed-loop step, compiled) equals the NumPy update it replaced, exactly, for both
    model dtypes and with headings wrapping past +-pi."""
    from reprolib.lane.rollout import _feed_back
    from reprolib.lane.windows import pose_features

    rng = np.random.default_rng(5)
    B, N, n = 3, 20, 4
    y = rng.uniform(-1, 2, (B, N, 3)).astype(dtype)
    pose = np.concatenate([rng.uniform(-2, 2, (B, N, 2)), rng.uniform(np.pi - 0.05, np.pi, (B, N, 1))], axis=2)
    hist = rng.uniform(0, 1, (B, N, n, 4)).astype(dtype)
    in_lo, in_span = np.array([-2.0, -1.0, -1.0, -1.0]), np.array([4.0, 2.0, 2.0, 2.0])
    out_lo, out_span = np.array([-0.01, -0.01, -0.02]), np.array([0.02, 0.02, 0.04])
    want_pose = pose + (y * out_span + out_lo)
    assert (want_pose[..., 2] >= np.pi).any()                       # some headings wrap
    want_pose[..., 2] = np.remainder(want_pose[..., 2] + np.pi, 2.0 * np.pi) - np.pi
    want_hist = hist.copy()
    want_hist[:, :, :-1] = hist[:, :, 1:]
    want_hist[:, :, -1] = (pose_features(want_pose) - in_lo) / in_span
    out = np.empty((B, N, 3))
    _feed_back(y, pose, out, hist, in_lo, in_span, out_lo, out_span)
    for got, want in ((pose, want_pose), (out, want_pose), (hist, want_hist)):
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("name", ["mlp", "gat"])
def test_lean_closed_loop_equals_the_plain_feedback_loop(name, runs, scaler):
    """closed_loop's in-place NumPy loop is the plain torch loop (predict_deltas + shift_history) exactly."""
    model = make_surrogate(name, 3, 2, 20, scaler=scaler, seed=1)
    past = torch.as_tensor(make_windows(runs, 3, 2).past[:2])
    expected = [past[:, :, -1]]
    with torch.no_grad():
        for _ in range(15):
            past = shift_history(past, model.predict_deltas(past)[:, :, 0])
            expected.append(past[:, :, -1])
    got = closed_loop(model, make_windows(runs, 3, 2).past[:2], 15)
    np.testing.assert_allclose(got, torch.stack(expected, 1).numpy(), rtol=0, atol=1e-12)
