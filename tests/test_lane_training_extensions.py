"""Issue 13 items 2, 3, 5: early stopping, the GAT's StepLR schedule, R2's matrix LSTM, the residual and kNN
extensions, the rollout curriculum and the fix grid's bookkeeping (seconds)."""
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from reprolib.experiments import r2_lane_surrogates as experiment
from reprolib.lane import training
from reprolib.lane.baselines import baseline_closed_loop, baseline_open_loop
from reprolib.lane.extensions import (
    RESIDUAL_UNIT,
    knn_relative_positions,
    to_robot_frame,
)
from reprolib.lane.rollout import closed_loop, open_loop
from reprolib.lane.simulator import LaneScenario, simulate
from reprolib.lane.surrogates import make_surrogate
from reprolib.lane.track import wrap_angle
from reprolib.lane.training import rollout_horizons, step_decay_lr, train_surrogate
from reprolib.lane.windows import Scaler, make_windows
from reprolib.pipeline import validate_params

ROOT = Path(__file__).resolve().parents[1]
N = 20


@pytest.fixture(scope="module")
def run():
    return simulate(LaneScenario.from_seed(2), 50)


@pytest.fixture(scope="module")
def windows(run):
    return make_windows(run, 3, 2)


@pytest.fixture(scope="module")
def scaler(windows):
    return Scaler.fit(windows)


# -- early stopping -------------------------------------------------------------------------------------
def scripted(monkeypatch, losses):
    """Replace the validation loss by a script (one value per epoch): the stopping rule sees known numbers."""
    it = iter(losses)
    monkeypatch.setattr(training, "_validation_loss", lambda model, w, batch_size: next(it))


def test_early_stopping_stops_on_a_plateau_and_restores_the_best_weights(monkeypatch, windows, scaler):
    w = windows.subset(slice(0, 12))

    def fresh():
        return make_surrogate("mlp", 3, 2, N, scaler=scaler, seed=4)

    scripted(monkeypatch, [5.0, 3.0, 2.0, 2.5, 2.4, 1.0, 0.5])
    model = fresh()
    rec = train_surrogate(model, w, w, epochs=7, lr=1e-2, batch_size=4, seed=1, patience=2)
    assert (rec.epochs_run, rec.best_epoch, rec.stopped_early, rec.restored_best) == (5, 3, True, True)
    assert rec.val_loss == (5.0, 3.0, 2.0, 2.5, 2.4) and len(rec.train_loss) == 5 and rec.steps == 5 * 3
    assert rec.max_epochs == 7 and rec.patience == 2 and rec.best_val_loss == 2.0
    # the restored weights are those after epoch 3: the same seed trained for exactly 3 epochs
    scripted(monkeypatch, [5.0, 3.0, 2.0])
    three = fresh()
    train_surrogate(three, w, w, epochs=3, lr=1e-2, batch_size=4, seed=1)
    assert all(torch.equal(a, b) for a, b in zip(model.state_dict().values(), three.state_dict().values()))
    # without restoring, the weights of epoch 5 stay (they differ)
    scripted(monkeypatch, [5.0, 3.0, 2.0, 2.5, 2.4])
    last = fresh()
    rec = train_surrogate(last, w, w, epochs=7, lr=1e-2, batch_size=4, seed=1, patience=2, restore_best=False)
    assert rec.epochs_run == 5 and not rec.restored_best
    assert not all(torch.equal(a, b) for a, b in zip(last.state_dict().values(), three.state_dict().values()))


def test_early_stopping_relative_threshold_and_full_budget(monkeypatch, windows, scaler):
    w = windows.subset(slice(0, 8))
    # 0.05 % better is no improvement at min_rel_improvement 0.1 %
    scripted(monkeypatch, [1.0, 0.9995, 0.9990, 0.5])
    rec = train_surrogate(make_surrogate("mlp", 3, 2, N, scaler=scaler), w, w, epochs=4, lr=1e-3, batch_size=4,
                          seed=0, patience=2, min_rel_improvement=0.001)
    assert (rec.epochs_run, rec.best_epoch, rec.stopped_early) == (3, 1, True)
    # a patience not reached runs every epoch; without patience the final weights are kept, the best epoch recorded
    scripted(monkeypatch, [3.0, 2.0, 2.5, 1.0])
    rec = train_surrogate(make_surrogate("mlp", 3, 2, N, scaler=scaler), w, w, epochs=4, lr=1e-3, batch_size=4,
                          seed=0, patience=3)
    assert (rec.epochs_run, rec.best_epoch, rec.stopped_early) == (4, 4, False)
    scripted(monkeypatch, [3.0, 2.0, 2.5])
    rec = train_surrogate(make_surrogate("mlp", 3, 2, N, scaler=scaler), w, w, epochs=3, lr=1e-3, batch_size=4, seed=0)
    assert (rec.epochs_run, rec.best_epoch, rec.restored_best) == (3, 2, False)
    with pytest.raises(ValueError, match="patience \\(early stopping\\) needs val_windows"):
        train_surrogate(make_surrogate("mlp", 3, 2, N, scaler=scaler), w, None, epochs=3, lr=1e-3, batch_size=4,
                        seed=0, patience=2)
    with pytest.raises(ValueError, match="patience must be an integer >= 1 or None, got 0"):
        train_surrogate(make_surrogate("mlp", 3, 2, N, scaler=scaler), w, w, epochs=3, lr=1e-3, batch_size=4,
                        seed=0, patience=0)
    with pytest.raises(ValueError, match=r"min_rel_improvement must be a number in \[0, 1\), got 1.5"):
        train_surrogate(make_surrogate("mlp", 3, 2, N, scaler=scaler), w, w, epochs=3, lr=1e-3, batch_size=4,
                        seed=0, patience=2, min_rel_improvement=1.5)


# -- the GAT's schedule ---------------------------------------------------------------------------------
def test_gat_schedule_is_steplr_at_the_declared_reading(windows, scaler):
    params = validate_params(experiment.LaneSurrogatesParams,
                             yaml.safe_load((ROOT / "params.yaml").read_text())["r2_20_lane_surrogates"])
    kw = experiment.training_kwargs("gat", params)
    assert kw == {"epochs": 200, "lr": 1e-3, "lr_step_epochs": 40, "lr_gamma": 0.1}
    assert "patience" in experiment.training_kwargs("mlp", params) and "lr_step_epochs" not in experiment.training_kwargs(
        "lstm_matrix", params)
    # lr(t) = 1e-3 * 0.1 ** (t // 40): constant for 40 epochs, then a tenth, ...
    for t, lr in ((0, 1e-3), (39, 1e-3), (40, 1e-4), (79, 1e-4), (80, 1e-5), (160, 1e-7), (199, 1e-7)):
        assert step_decay_lr(1e-3, t, 40, 0.1) == pytest.approx(lr, rel=1e-12)
    opt = torch.optim.Adam([torch.nn.Parameter(torch.zeros(1))], lr=1e-3)      # torch's own StepLR agrees
    sched = torch.optim.lr_scheduler.StepLR(opt, 40, 0.1)
    seen = []
    for _ in range(200):
        seen.append(opt.param_groups[0]["lr"])
        opt.step()
        sched.step()
    assert seen == pytest.approx([step_decay_lr(1e-3, t, 40, 0.1) for t in range(200)], rel=1e-9)
    # train_surrogate records the rate of every epoch under the schedule
    rec = train_surrogate(make_surrogate("gat", 3, 2, N, scaler=scaler), windows.subset(slice(0, 4)), None, epochs=5,
                          lr=2e-3, batch_size=4, seed=0, lr_step_epochs=2, lr_gamma=0.5)
    assert rec.lrs == pytest.approx([2e-3, 2e-3, 1e-3, 1e-3, 5e-4]) and rec.lr_schedule == "step(2 epochs, gamma 0.5)"
    with pytest.raises(ValueError, match=r"lr_gamma must be a number in \(0, 1\], got 2"):
        train_surrogate(make_surrogate("mlp", 3, 2, N, scaler=scaler), windows, None, epochs=1, lr=1e-3, batch_size=4,
                        seed=0, lr_step_epochs=2, lr_gamma=2)


# -- R2's LSTM: the 20-robot matrix per step ----------------------------------------------------------------
def test_matrix_lstm_shapes_and_it_sees_the_other_robots(windows, scaler):
    model = make_surrogate("lstm_matrix", 3, 2, N, scaler=scaler, seed=0, hidden=32)
    assert model.lstm.input_size == N * 4 and model.head.out_features == N * 2 * 3 and model.fixed_robots
    x = torch.as_tensor(scaler.transform(windows.subset(slice(0, 3)))[0], dtype=torch.float32)
    y = model(x)
    assert y.shape == (3, N, 2, 3)
    moved = x.clone()
    moved[:, 7, 1, :2] += 0.05                     # robot 7's middle pose only
    with torch.no_grad():
        dy = (model(moved) - model(x)).abs().amax(dim=(2, 3))     # (B, N)
    assert (dy[:, [0, 3, 19]] > 0).all()          # other robots' outputs change
    per_robot = make_surrogate("lstm", 3, 2, N, scaler=scaler, seed=0)
    with torch.no_grad():                          # the per-robot LSTM's do not
        d2 = (per_robot(moved) - per_robot(x)).abs().amax(dim=(2, 3))
    assert (d2[:, 7] > 0).all() and (d2[:, [0, 3, 19]] == 0).all()
    # the time axis is the LSTM's: step k of the sequence is the matrix of all robots' k-th past pose
    seq = x.transpose(1, 2).reshape(3, 3, N * 4)
    np.testing.assert_array_equal(seq[1, 2, 7 * 4:8 * 4].numpy(), x[1, 7, 2].numpy())


# -- the extensions -----------------------------------------------------------------------------------------
def assert_poses_close(a, b, atol):
    """Poses ``(..., 3)`` equal to ``atol`` (m, rad), the heading difference wrapped."""
    np.testing.assert_allclose(a[..., :2], b[..., :2], rtol=0, atol=atol)
    np.testing.assert_allclose(wrap_angle(a[..., 2] - b[..., 2]), 0.0, rtol=0, atol=atol)


@pytest.mark.parametrize("name", ["residual_mlp", "knn_residual_mlp"])
def test_residual_over_constant_velocity_with_a_zero_network_is_constant_velocity(name, run, windows, scaler):
    model = make_surrogate(name, 3, 2, N, scaler=scaler, seed=1)
    w = windows.subset(slice(0, 10))
    cv_open = baseline_open_loop("constant velocity", w)
    # freshly built: the last layer is zero, so the model is constant velocity (float32 inputs: ~1e-6 m)
    assert_poses_close(open_loop(model, w), cv_open, 2e-6)
    hist = w.past[:2]                             # closed loop: float32 rounding of the fed-back poses, 0.1 mm in 15 steps
    assert_poses_close(closed_loop(model, hist, 15), baseline_closed_loop("constant velocity", hist, 15), 1e-4)
    with torch.no_grad():                         # any weights, with a zero network output: still constant velocity
        for p in model.parameters():
            p.add_(0.1 * torch.randn(p.shape, generator=torch.Generator().manual_seed(3)))
        assert not np.allclose(open_loop(model, w), cv_open, atol=1e-5)
        model.net[-1].weight.zero_()
        model.net[-1].bias.zero_()
    assert_poses_close(open_loop(model, w), cv_open, 2e-6)
    # a unit output along the heading adds RESIDUAL_UNIT steps of motion along the last heading, every future step
    with torch.no_grad():
        model.net[-1].bias.copy_(torch.tensor([1.0, 0.0, 0.0] * 2))
    d = model.predict_deltas(torch.as_tensor(w.past)).detach().numpy() - np.diff(cv_open, axis=2, prepend=w.past[:, :, -1:])
    step = RESIDUAL_UNIT * 0.5 * max(scaler.out_span[:2])
    th = w.past[:, :, -1, 2]
    np.testing.assert_allclose(d[:, :, 0, 0], step * np.cos(th), atol=2e-6)
    np.testing.assert_allclose(d[:, :, 1, 1], step * np.sin(th), atol=2e-6)
    with pytest.raises(ValueError, match="needs n_past >= 2"):
        make_surrogate(name, 1, 2, N, scaler=scaler)


def test_knn_relative_positions_match_brute_force():
    g = torch.Generator().manual_seed(0)
    pos = torch.rand(3, 9, 2, generator=g, dtype=torch.float64) * 2
    theta = (torch.rand(3, 9, generator=g, dtype=torch.float64) - 0.5) * 2 * math.pi
    k = 4
    got = knn_relative_positions(pos, theta, k)
    assert got.shape == (3, 9, k, 2)
    p, th = pos.numpy(), theta.numpy()
    for b in range(3):
        for i in range(9):
            d = np.hypot(*(p[b] - p[b, i]).T)
            others = sorted((j for j in range(9) if j != i), key=lambda j: (d[j], j))[:k]
            c, s = np.cos(th[b, i]), np.sin(th[b, i])
            for slot, j in enumerate(others):
                dx, dy = p[b, j] - p[b, i]
                np.testing.assert_allclose(got[b, i, slot].numpy(), [c * dx + s * dy, -s * dx + c * dy], atol=1e-12)
    # x is along the heading: a robot straight ahead at heading pi/2 is at (+d, 0)
    two = torch.tensor([[[0.0, 0.0], [0.0, 0.3]]], dtype=torch.float64)
    np.testing.assert_allclose(knn_relative_positions(two, torch.tensor([[math.pi / 2, 0.0]], dtype=torch.float64), 1)[0, 0, 0].numpy(),
                               [0.3, 0.0], atol=1e-12)
    np.testing.assert_allclose(to_robot_frame(torch.tensor([1.0, 0.0], dtype=torch.float64), torch.tensor(math.pi / 2, dtype=torch.float64)).numpy(), [0, -1],
                               atol=1e-12)
    with pytest.raises(ValueError, match="k must be an integer in 1..8"):
        knn_relative_positions(pos, theta, 9)
    with pytest.raises(ValueError, match=r"k must be an integer in 1..19 \(the other robots of a scene of n_robots=20\)"):
        make_surrogate("knn_residual_mlp", 3, 2, N, scaler=Scaler.identity(), k=20)


def test_knn_extension_sees_its_neighbours_only(windows, scaler):
    model = make_surrogate("knn_residual_mlp", 3, 2, N, scaler=scaler, seed=2, k=2)
    with torch.no_grad():
        model.net[-1].weight.normal_(generator=torch.Generator().manual_seed(1))
    w = windows.subset(slice(0, 1))
    past = torch.as_tensor(w.past)
    d = np.hypot(*(w.past[0, :, -1, :2] - w.past[0, 0, -1, :2]).T)
    near, far = np.argsort(d)[1], np.argsort(d)[-1]
    base = model.predict_deltas(past).detach()

    def moved(j):
        p = past.clone()
        p[0, j, -1, :2] += 0.01                    # 1 cm: neighbour order unchanged
        return (model.predict_deltas(p).detach() - base)[0, 0].abs().max().item()

    assert moved(near) > 0 and moved(far) == 0


# -- the fix grid ---------------------------------------------------------------------------------------------
def test_rollout_curriculum_horizons():
    assert rollout_horizons(20, 8, 4) == [5, 10, 15, 20, 20, 20, 20, 20]
    assert rollout_horizons(40, 3, 0) == [40, 40, 40]
    assert rollout_horizons(3, 4, 8) == [1, 1, 1, 2]
    with pytest.raises(ValueError, match="rollout_ramp_epochs must be an integer >= 0, got -1"):
        rollout_horizons(3, 4, -1)


def test_rollout_curriculum_in_training(windows, scaler):
    w = make_windows(simulate(LaneScenario.from_seed(3), 30), 3, 2 + 4 - 1).subset(slice(0, 6))
    rec = train_surrogate(make_surrogate("mlp", 3, 2, N, scaler=scaler), w, None, epochs=3, lr=1e-3, batch_size=3,
                          seed=0, rollout_steps=4, rollout_ramp_epochs=2, noise_std=0.02, noise_heading_std=0.05)
    assert rec.horizons == (2, 4, 4) and rec.noise_std == 0.02 and rec.noise_heading_std == 0.05


def test_noise_levels_differ_on_position_and_heading(windows):
    w = windows.subset(slice(0, 20))
    past, target = torch.as_tensor(w.past), torch.as_tensor(w.target)
    noisy, _ = training._perturb(past, target, 0.02, torch.Generator().manual_seed(0), noise_heading_std=0.1)
    last = (noisy - past)[:, :, -1]
    assert 0.015 < last[..., :2].std() < 0.025
    assert 0.08 < torch.as_tensor(wrap_angle(last[..., 2].numpy())).std() < 0.12


def grid_params(**kw):
    return validate_params(experiment.LaneSurrogatesParams,
                           {"n_seeds": 3, "gat_n_seeds": 2, "fix_models": ["mlp", "gat"], "fix_noise_m": [0.02, 0.05],
                            "fix_noise_rad": [0.05, 0.1], "fix_horizons": [20, 40], "fix_n_seeds": 2, **kw})


def test_fix_grid_bookkeeping():
    params = grid_params()
    cells = experiment.fix_cells(params)
    assert list(cells) == ["20mm_50mrad_h20", "20mm_50mrad_h40", "50mm_100mrad_h20", "50mm_100mrad_h40"]
    assert cells["50mm_100mrad_h20"] == {"cell": "50mm_100mrad_h20", "noise_m": 0.05, "noise_rad": 0.1, "horizon": 20}
    jobs = experiment.fix_jobs(params)
    assert len(jobs) == len(set(jobs)) == 2 * 4 * 2
    assert jobs[:3] == [("mlp", 0, "20mm_50mrad_h20"), ("mlp", 1, "20mm_50mrad_h20"), ("mlp", 0, "20mm_50mrad_h40")]
    assert {s for _, s, _ in jobs} == {0, 1} and [j[0] for j in jobs].count("gat") == 8
    with pytest.raises(ValueError, match="round to the same cell '20mm_50mrad_h20'"):
        experiment.fix_cells(grid_params(fix_noise_m=[0.02, 0.0201], fix_noise_rad=[0.05, 0.05]))


def test_fix_selection_on_validation_and_the_table(tiny_summaries):
    summary, fix_summary = tiny_summaries
    chosen = experiment.selected_cells(fix_summary)
    # the MLP: the smallest validation lateral offset wins even though its test offset is the larger
    assert chosen == {"mlp": "20mm_50mrad_h40", "gat": "20mm_50mrad_h20"}
    tab = experiment.fix_table(summary, fix_summary)
    assert list(tab["model"]) == ["MLP"] * 3 + ["GNN: GAT"] * 3
    assert list(tab["cell"]) == ["baseline", "20mm_50mrad_h20", "20mm_50mrad_h40"] * 2
    assert list(tab["selected"]) == [0, 0, 1, 0, 1, 0]
    assert tab.loc[2, "closed_lateral_offset_over_base"] == pytest.approx(0.06 / 0.1)
    m = experiment.fix_metrics(fix_summary, summary, ["mlp", "gat"])
    assert m["fix_mlp_selected_cell"] == "20mm_50mrad_h40" and m["fix_non_graph_closed_lateral_offset_m"] == 0.06
    assert m["fix_gat_20mm_50mrad_h40_closed_lateral_offset_m"] == 0.3 and m["fix_grid_cells"] == 4
    assert m["fix_grid_n_improves_lateral_offset"] == 3 and m["fix_improves_closed_lateral_offset"] == 1
    assert m["fix_closed_lateral_offset_m"] == 0.06 and m["fix_horizon_max"] == 40


@pytest.fixture
def tiny_summaries():
    """Hand-made summaries: two models x two cells, validation and test offsets that disagree on the MLP's order."""
    cols = {c: 0.5 for c in experiment.METRIC_COLUMNS}
    base = pd.DataFrame([{**cols, "surrogate": n, "model": experiment.MODEL_KEYS[n], "variant": "baseline",
                          "closed_lateral_offset_m": off, "closed_verdict": "no", "open_verdict_vs_constant_velocity": "no",
                          "n_seeds": 1} for n, off in (("mlp", 0.1), ("gat", 0.2))])
    rows = []
    for n, tag, h, val_off, off in (("mlp", "20mm_50mrad_h20", 20, 0.09, 0.05), ("mlp", "20mm_50mrad_h40", 40, 0.07, 0.06),
                                    ("gat", "20mm_50mrad_h20", 20, 0.10, 0.15), ("gat", "20mm_50mrad_h40", 40, 0.11, 0.3)):
        rows.append({**cols, "surrogate": n, "model": experiment.MODEL_KEYS[n], "variant": "fix", "cell": tag,
                     "noise_m": 0.02, "noise_rad": 0.05, "horizon": h, "val_closed_lateral_offset_m": val_off,
                     "closed_lateral_offset_m": off, "closed_verdict": "no", "open_verdict_vs_constant_velocity": "~",
                     "n_seeds": 1})
    return base, pd.DataFrame(rows)


def test_with_n_past_pads_like_the_baselines(run):
    w2 = make_windows(run, 2, 2)
    w4 = make_windows(run, 4, 2)
    padded = experiment.with_n_past(w2, [run], 4)
    assert padded.past.shape[2] == 4 and np.array_equal(padded.step, w2.step)
    same = np.isin(w2.step, w4.step)                # where the run has 4 past poses, they are the true ones
    np.testing.assert_array_equal(padded.past[same], w4.past)
    np.testing.assert_array_equal(padded.past[0, :, 0], padded.past[0, :, 2])   # step 1's history starts at rest
    assert experiment.with_n_past(w2, [run], 2) is w2
    assert experiment.model_n_past("residual_mlp", 1) == 2 and experiment.model_n_past("mlp", 1) == 1


def test_knn_k_is_checked_against_the_dataset_robots():
    params = validate_params(experiment.LaneSurrogatesParams, {"knn_k": 6})
    assert experiment.model_kwargs("knn_residual_mlp", params, 7) == {"k": 6}
    assert experiment.model_kwargs("mlp", params, 7) == {}
    with pytest.raises(ValueError, match=r"knn_k=6 needs scenes of more robots: allowed knn_k in 1..5 for the dataset's 6"):
        experiment.model_kwargs("knn_residual_mlp", params, 6)
