"""R1 protocol ablation (issue 12, LQR side): each new option changes what it should and nothing else, the eq. 21
readings relate as they must, and every variant carries every metric name the R1 cartpole claims' rules read."""
import dataclasses
import string
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from reprolib.envs.cartpole import linearize
from reprolib.experiments import r1_cartpole_ablation as ablation
from reprolib.experiments import r1_cartpole_trajectories as r1_20
from reprolib.experiments.r1_cartpole_models import HORIZON, summary
from reprolib.models.trajectory import TrajectoryConfig, predict, scaled_zero_theta, train_trajectory, training_samples
from reprolib.pipeline import ParameterError, validate_params
from reprolib.pipeline.claims import load_registry
from reprolib.policies.lqr import lqr_gain, sample_lqr_gains
from reprolib.policies.trajectories import generate_lqr_dataset, save_dataset

K = lqr_gain(*linearize())


def lqr_sets(n_train=6, n_test=5, seed=3):
    return generate_lqr_dataset(n_train, seed), generate_lqr_dataset(n_test, seed + 1)


@pytest.mark.parametrize("low, high", [(0.5, 1.5), (1.0, 1.5), (0.0, 0.75)])
def test_drawn_gain_factors_lie_in_the_range(low, high):
    factors = sample_lqr_gains(K, 2000, np.random.default_rng(0), low, high) / K
    assert factors.min() >= low and factors.max() <= high
    assert factors.max() - factors.min() > 0.95 * (high - low)    # the whole range is used


def test_r1_20_gain_range_changes_only_the_gains():
    defaults = r1_20.CartpoleTrajectoriesParams()
    assert (defaults.lqr_gain_low, defaults.lqr_gain_high) == (0.5, 1.5)       # today's results unchanged
    today = generate_lqr_dataset(40, 7)
    assert all(np.array_equal(today[k], generate_lqr_dataset(40, 7, low=0.5, high=1.5)[k]) for k in ("theta", "states"))
    stable = generate_lqr_dataset(40, 7, low=1.0, high=1.5)
    np.testing.assert_array_equal(stable["initial_states"], today["initial_states"])   # same draws, new range
    u_today, u_stable = ablation.gain_factors(today) - 0.5, (ablation.gain_factors(stable) - 1.0) / 0.5
    np.testing.assert_allclose(u_stable, u_today, atol=1e-12)
    # through r1/20's generate(): its parameters reach the LQR draws
    params = r1_20.CartpoleTrajectoriesParams(n_train=6, n_test=6, lqr_gain_low=1.0, lqr_gain_high=1.5)
    ds, _, _ = r1_20.generate(params, "lqr", "train")
    f = ablation.gain_factors(ds)
    assert f.min() >= 1.0 and f.max() <= 1.5
    with pytest.raises(ParameterError, match="lqr_gain_low <= lqr_gain_high"):
        validate_params(r1_20.CartpoleTrajectoriesParams, {"lqr_gain_low": 2.0, "lqr_gain_high": 1.5})


def test_all_pairs_cap_keeps_that_many_of_the_same_samples_and_the_default_is_unchanged():
    train, _ = lqr_sets(n_train=3)
    rng = lambda: np.random.default_rng(np.random.SeedSequence([0, 1]))
    uncapped = TrajectoryConfig(all_pairs=True, pair_fraction=0.05)
    s_i, dt, theta, s_j = training_samples(train["states"], train["theta"], uncapped, rng())
    assert s_i.shape[0] > 1000
    capped = dataclasses.replace(uncapped, max_samples=1000)
    c_i, c_dt, c_theta, c_j = training_samples(train["states"], train["theta"], capped, rng())
    assert c_i.shape[0] == c_dt.shape[0] == c_theta.shape[0] == c_j.shape[0] == 1000
    rows = {tuple(r) for r in np.column_stack([s_i, dt, theta, s_j])}
    assert all(tuple(r) in rows for r in np.column_stack([c_i, c_dt, c_theta, c_j]))   # a subset, not new pairs
    large = dataclasses.replace(uncapped, max_samples=10 ** 9)                          # a cap above the count: no-op
    assert np.array_equal(training_samples(train["states"], train["theta"], large, rng())[0], s_i)
    s0_t = training_samples(train["states"], train["theta"], TrajectoryConfig(), rng())[0]
    assert s0_t.shape[0] == 3 * HORIZON and (s0_t == np.repeat(train["initial_states"], HORIZON, axis=0)).all()
    with pytest.raises(ValueError, match="max_samples"):
        TrajectoryConfig(max_samples=0)
    # the ablation's recipes: the all-pairs variant and the anchor's differ from today's where they should
    params = ablation.CartpoleAblationParams()
    r = ablation.recipes(params)
    assert dataclasses.replace(r["all_pairs"], all_pairs=False, pair_fraction=0.05, max_samples=None) == r["today"]
    assert (r["anchor"].batch_size, r["anchor"].lr, r["anchor"].max_samples, r["anchor"].hidden) == (32, 4e-4, 40000, (250,) * 3)


@pytest.mark.parametrize("reuse", ["initial_states", "theta"])
def test_overlap_test_sets_reuse_the_training_initial_states_or_gains(reuse):
    train, test = lqr_sets()
    ds = ablation.overlap_test_set(train, test, reuse)
    assert 0 < len(ds["theta"]) <= len(test["theta"])
    other = "theta" if reuse == "initial_states" else "initial_states"
    train_rows = {tuple(r) for r in train[reuse]}
    assert all(tuple(r) in train_rows for r in ds[reuse])                 # reused from the training set
    test_rows = {tuple(r) for r in test[other]}
    assert all(tuple(r) in test_rows for r in ds[other])                  # the rest is today's test set
    np.testing.assert_array_equal(ds["states"][:, 0], ds["initial_states"])
    with pytest.raises(ValueError, match="reuse"):
        ablation.overlap_test_set(train, test, "actions")


def test_scaled_zero_no_policy_input_is_the_scaler_midpoint_and_raw_zero_is_unchanged():
    train, test = lqr_sets(n_train=4, n_test=3)
    model = train_trajectory(train, TrajectoryConfig(hidden=(8,), epochs=1), seed=0)
    mid = scaled_zero_theta(model)
    sc = model.scalers["theta"]
    np.testing.assert_allclose(mid, sc.min + sc.span / 2)
    np.testing.assert_allclose(sc.transform(mid[None]), 0.0, atol=1e-12)
    s0, theta, T = test["initial_states"], test["theta"], 20
    np.testing.assert_array_equal(predict(model, s0, theta, T, zero_theta=True, zero_in="scaled"),
                                  predict(model, s0, np.tile(mid, (3, 1)), T))
    np.testing.assert_array_equal(predict(model, s0, theta, T, zero_theta=True),
                                  predict(model, s0, np.zeros_like(theta), T))
    np.testing.assert_array_equal(predict(model, s0, theta, T, zero_in="scaled"), predict(model, s0, theta, T))
    with pytest.raises(ValueError, match="zero_in"):
        predict(model, s0, theta, T, zero_theta=True, zero_in="midpoint")


def test_eq21_readings_relate_as_expected():
    rng = np.random.default_rng(0)
    runs = [rng.lognormal(size=HORIZON) for _ in range(3)]
    s = sum(runs[0])
    assert ablation.reading_value(runs[0], "sum") == pytest.approx(s)
    assert ablation.reading_value(runs[0], "mean_steps") == pytest.approx(s / 250)
    assert ablation.reading_value(runs[0], "mean_steps_dims") == pytest.approx(s / 250 / 4)
    params = ablation.CartpoleAblationParams()
    ref = summary([{"mse_t": m} for m in runs], params.n_boot, params.seed)
    for reading, div in ablation.READINGS.items():
        got = ablation._summary(runs, reading, params)
        assert (got["value"], got["ci_low"], got["ci_high"]) == pytest.approx((ref["mse"] / div, ref["ci_low"] / div,
                                                                              ref["ci_high"] / div))
    assert ablation._summary(runs, "mean_steps", params)["value"] == pytest.approx(ref["mse_mean"])
    with pytest.raises(ValueError, match="reading"):
        ablation.reading_value(runs[0], "median")


def test_variants_change_one_factor_each():
    params = ablation.CartpoleAblationParams()
    vs = {v.name: v for v in ablation.variants(params)}
    base = vs["today"]
    fields = ("train", "test", "recipe", "zero_in", "reading")
    for v in vs.values():
        changed = {f for f in fields if getattr(v, f) != getattr(base, f)}
        if v.name == "anchor_all":
            assert changed == {"train", "test", "recipe"} and v.train == "gains_stable" and v.recipe == "anchor"
        elif v.name != "today":
            assert changed in ({"train", "test"}, {"train"}, {"test"}, {"recipe"}, {"zero_in"}, {"reading"}), v.name
            assert changed != {"train", "test"} or v.train == v.test      # a new gain scheme: both sets
    assert len(vs) == len(ablation.variants(params))                     # unique names


def fake_results(params, train_sets, test_sets):
    """What run_models returns, without training: per seed, a constant per-step MSE per evaluation."""
    out = {}
    for v in ablation.variants(params):
        for k in range(params.n_seeds):
            runs = out.setdefault(v.model_key, [{"mse_t": {}, "n_samples": 100, "train_s": 1.0, "eval_s": {}}
                                                for _ in range(params.n_seeds)])
            for j, name in enumerate(ablation.eval_names(v)):
                runs[k]["mse_t"][name] = np.full(HORIZON, 1e-3 * (1 + j) * (1 + k))
                runs[k]["eval_s"][name] = 0.1
    return out


def test_every_variant_has_every_name_the_r1_cartpole_rules_read(root):
    names = ablation.rule_names(load_registry(root / "data/claims/registry.csv"))
    r1_30 = ablation.read_json(root / ablation.R1_30_METRICS)
    assert names and names <= set(r1_30), sorted(names - set(r1_30))
    assert set(ablation.MEASURED) <= set(r1_30)
    train, test = lqr_sets()
    params = ablation.CartpoleAblationParams()
    keys = {v.train for v in ablation.variants(params)} | {v.test for v in ablation.variants(params)}
    sets = {k: train for k in keys}, {k: test for k in keys}
    metrics = ablation.all_metrics(params, fake_results(params, *sets), *sets, r1_30)
    for v in ablation.variants(params):
        missing = [n for n in names if f"{v.name}__{n}" not in metrics]
        assert not missing, (v.name, missing)
    assert all(k.isidentifier() for k in metrics)
    # carried over unchanged where the variant cannot change them, rescaled for an eq. 21 reading
    assert metrics["gains_stable__mse_traj_nn_d1_test"] == r1_30["mse_traj_nn_d1_test"]
    assert metrics["eq21_mean_steps__mse_traj_nn_d1_test"] == pytest.approx(r1_30["mse_traj_nn_d1_test"] / 250)
    assert metrics["eq21_mean_steps__min_nn_test_over_train"] == r1_30["min_nn_test_over_train"]
    assert metrics["eq21_mean_steps__mse_traj_lqr_test"] == pytest.approx(metrics["today__mse_traj_lqr_test"] / 250)
    assert metrics["eq21_mean_steps__lqr_test_over_train"] == pytest.approx(metrics["today__lqr_test_over_train"])
    # measured: test 1e-3 (k + 1), train 2e-3 (k + 1), no-policy 3e-3 (k + 1) per step
    assert metrics["today__mse_traj_lqr_test"] == pytest.approx(250 * 1e-3 * 2)
    assert metrics["today__lqr_test_over_train"] == pytest.approx(0.5)
    assert metrics["today__zero_theta_ratio_lqr"] == pytest.approx(3.0)
    sources = ablation.sources_table(params, metrics, r1_30)
    assert set(sources.source) == {"measured here", "carried over from r1/30", "carried over from r1/30, rescaled (/ 250)",
                                   "carried over from r1/30, rescaled (/ 1000)"}
    table = ablation.ablation_table(params, metrics, r1_30)
    assert list(table.variant) == [v.name for v in ablation.variants(params)] and "carried_over" in table
    assert not any("_s" == c[-2:] for c in table.columns)            # wall clock stays in the timing table


def test_protocol_table_fills_every_placeholder(tmp_path):
    protocol = pd.read_csv(ablation.PROJECT_ROOT / ablation.PROTOCOL_CSV, dtype=str, keep_default_na=False)
    choices = set(protocol.choice)
    for v in ablation.variants(ablation.CartpoleAblationParams()):
        assert v.factor in choices | {"(baseline)", "every anchor choice"}, v.factor
    train, test = lqr_sets()
    for split, ds in (("train", train), ("test", test)):
        save_dataset(tmp_path / f"data/r1/trajectories/lqr_{split}.npz", ds)
    today = {"train": train, "test": test}
    known = set(ablation.ours_values(tmp_path, today)) | {"nn_cost"}
    for column in ablation.FILLED:
        for text in protocol[column]:
            fields = {f for _, f, _, _ in string.Formatter().parse(text) if f}
            assert fields <= known, (column, fields - known)
    filled = ablation.protocol_table(tmp_path, today)
    assert not filled[list(ablation.FILLED)].apply(lambda c: c.str.contains("[{}]")).any().any()
    row = filled.set_index("choice").loc["LQR gain scheme"]
    assert "U(0.5, 1.5)" in row.ours and row.decision.startswith("anchor")
    assert {"choice", "r1_text", "r1_section", "anchor_code", "anchor_ref", "ours", "decision"} <= set(filled.columns)


def test_nn_anchor_variant_measures_the_nn_names_and_carries_the_rest(root):
    names = ablation.rule_names(load_registry(root / "data/claims/registry.csv"))
    r1_30 = ablation.read_json(root / ablation.R1_30_METRICS)
    params = ablation.CartpoleAblationParams(n_seeds=3)
    # per depth d and seed k: test (d + 1) 1e-3 (k + 1), train half of it, no-policy twice the test, per step
    results = {d: [{"mse_t": {"test": np.full(250, (d + 1) * 1e-3 * (k + 1)), "train": np.full(250, (d + 1) * 5e-4 * (k + 1)),
                              "zero_raw": np.full(250, (d + 1) * 2e-3 * (k + 1))}} for k in range(3)]
               for d in ablation.NN_ANCHOR_DEPTHS}
    m = ablation.nn_anchor_metrics(results, r1_30, params)
    assert names <= set(m)
    assert m["mse_traj_nn_d5_test"] == pytest.approx(250 * 6e-3 * 2)
    assert m["min_nn_test_over_train"] == pytest.approx(2.0) and m["zero_theta_ratio_nn_d0"] == pytest.approx(2.0)
    assert m["mse_test_depth_spearman"] == pytest.approx(1.0)
    assert m["mse_traj_lqr_test"] == r1_30["mse_traj_lqr_test"] and m["mse_traj_nn_d3_test"] == r1_30["mse_traj_nn_d3_test"]
    assert set(ablation.NN_MEASURED) <= set(m)
    search = ablation.nn_anchor_search(params)
    assert search["policy"] == "nn_anchor" and search["objective"] == "lqr_cost"
    assert search["cma_options"]["maxfevals"] == params.nn_anchor_maxfevals


def test_generate_reports_its_draws_when_too_few_are_stable():
    # zero gains: no policy, the pole falls every time -- nothing is stable
    params = r1_20.CartpoleTrajectoriesParams(n_train=4, n_test=4, lqr_gain_low=0.0, lqr_gain_high=0.0)
    with pytest.raises(r1_20.TooFewStable, match=r"lqr train: 0 of the 4 .* after 6 draws") as short:
        r1_20.generate(params, "lqr", "train", max_rounds=10, max_draws=6)
    assert short.value.draws == r1_20.Draws(6, 0)
    with pytest.raises(r1_20.TooFewStable, match="after 3 rounds"):
        r1_20.generate(params, "lqr", "train", max_rounds=3)
    with pytest.raises(ValueError, match="max_draws"):
        r1_20.generate(params, "lqr", "train", max_draws=0)
    # a cap that is not reached changes nothing
    ok = r1_20.CartpoleTrajectoriesParams(n_train=5, n_test=5)
    capped, _, draws = r1_20.generate(ok, "lqr", "train", max_draws=1000)
    plain, _, _ = r1_20.generate(ok, "lqr", "train")
    np.testing.assert_array_equal(capped["states"], plain["states"])
    assert draws.drawn >= 5


def test_an_unbuildable_nn_anchor_depth_is_recorded_with_its_share_not_raised(tmp_path, monkeypatch, root):
    base = r1_20.CartpoleTrajectoriesParams(n_train=4, n_test=3)
    monkeypatch.setattr(ablation, "load_split", lambda root, name, split: None)
    monkeypatch.setattr(ablation, "r1_20_params", lambda root, today: base)
    calls, saved = [], []

    def fake_generate(params, name, split, stream, max_rounds, search, cache_dir, max_draws):
        calls.append((name, split, Path(cache_dir), max_draws))
        if name == "nn_d5":
            raise r1_20.TooFewStable("short", r1_20.Draws(max_draws, 1))
        return generate_lqr_dataset(params.n_train if split == "train" else params.n_test, 0), 0.0, r1_20.Draws(10, 8)

    monkeypatch.setattr(ablation, "generate", fake_generate)
    params = ablation.CartpoleAblationParams(n_seeds=3)
    sets, record = ablation.build_nn_anchor_datasets(params, tmp_path, save=lambda rel, ds: saved.append(rel))
    assert sorted(sets) == [0, 1] and record["buildable_d5"] == 0 and record["buildable_d1"] == 1
    assert record["n_drawn_d5_train"] == ablation.NN_ANCHOR_MAX_DRAWS * 4
    assert record["share_stable_drawn_d5_train"] == pytest.approx(1 / (ablation.NN_ANCHOR_MAX_DRAWS * 4))
    assert ("nn_d5", "test") not in [c[:2] for c in calls]          # the other split is not drawn
    assert not any("d5" in rel for rel in saved) and len(saved) == 4
    assert all(c[2].parent == tmp_path / "data/.partial/r1_ablation" for c in calls)
    # its metrics are NaN under the variant's names, never r1/30's values; the table shows its draws
    r1_30 = ablation.read_json(root / ablation.R1_30_METRICS)
    results = {d: [{"mse_t": {"test": np.full(250, (d + 1) * 1e-3 * (k + 1)), "train": np.full(250, (d + 1) * 5e-4 * (k + 1)),
                              "zero_raw": np.full(250, 2e-3)}} for k in range(3)] for d in sets}
    m = ablation.nn_anchor_metrics(results, r1_30, params)
    assert np.isnan(m["mse_traj_nn_d5_test"]) and np.isnan(m["mse_traj_nn_d5_test_ci_low"])
    assert np.isnan(m["mse_test_depth_spearman"]) and m["min_nn_test_over_train"] == pytest.approx(2.0)
    table = ablation.nn_anchor_table({f"nn_anchor__{k}": v for k, v in m.items()}, r1_30, sets, record)
    d5 = table[(table.depth == 5) & (table.source == "measured here")].iloc[0]
    assert d5.buildable == 0 and d5.n_train == 0 and d5.n_drawn_train == 16 and np.isnan(d5.mse_test)
    ablation.clear_partial(tmp_path)                                  # absent: no error
