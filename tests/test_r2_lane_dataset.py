"""R2 lane dataset stage: parameters, seeded scenario files, Tables 2.1/2.2 layout, class balance, GIF."""
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from PIL import Image

from reprolib.experiments import r2_lane_dataset as experiment
from reprolib.pipeline import ParameterError, validate_params

ROOT = Path(__file__).resolve().parents[1]
TINY = dict(seed=4, n_scenarios=3, n_steps=30, n_robots=4, lane_changes=True)


def ns(**overrides):
    base = dict(TINY, output_root="x")
    base.update(overrides)
    return base


@pytest.mark.parametrize("overrides, message", [
    (dict(n_scenarios=-1), "parameter 'n_scenarios' = -1: Input should be greater than 0"),
    (dict(n_steps=1), "parameter 'n_steps' = 1: Input should be greater than or equal to 2"),
    (dict(n_robots=0), "parameter 'n_robots' = 0: Input should be greater than or equal to 1"),
    (dict(n_robots=experiment.MAX_ROBOTS + 1), f"Input should be less than or equal to {experiment.MAX_ROBOTS}"),
    (dict(lane_changes="yes"), "parameter 'lane_changes' = 'yes': Input should be a valid boolean"),
    (dict(n_scenario=2), "unknown parameter 'n_scenario'; allowed parameters: seed, n_scenarios, n_steps, n_robots, "
                         "lane_changes, output_root"),
])
def test_bad_parameters_name_the_problem(overrides, message):
    with pytest.raises(ParameterError) as err:
        validate_params(experiment.LaneDatasetParams, ns(**overrides))
    assert message in str(err.value)


def test_notebook_defaults_are_valid():
    params = validate_params(experiment.LaneDatasetParams, {})
    assert params.output_root == "scratch" and params.n_robots == 20


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny dataset generated twice with one seed and once with another, and its analysis."""
    out = {}
    for name, seed in (("a", 4), ("b", 4), ("c", 5)):
        params = experiment.LaneDatasetParams(**dict(TINY, seed=seed), output_root=str(tmp_path_factory.mktemp(name)))
        out[name] = (params, experiment.generate(params))
    out["result"] = experiment.analyse(*out["a"])
    return out


def members(path: Path) -> dict:
    """The .npy members of an .npz (numpy's zip headers carry the write time, the arrays do not)."""
    with zipfile.ZipFile(path) as z:
        return {name: z.read(name) for name in z.namelist()}


def test_same_seed_gives_identical_files_another_seed_does_not(tiny):
    (pa, sa), (pb, sb), (pc, sc) = tiny["a"], tiny["b"], tiny["c"]
    files = sorted(p.name for p in (Path(pa.output_root) / experiment.DATA_DIR).iterdir())
    assert files == ["scenario_000.npz", "scenario_001.npz", "scenario_002.npz"]
    for f in files:
        a = members(Path(pa.output_root) / experiment.DATA_DIR / f)
        assert a == members(Path(pb.output_root) / experiment.DATA_DIR / f), f
        assert a["x.npy"] != members(Path(pc.output_root) / experiment.DATA_DIR / f)["x.npy"]
    seeded = ["scenario", "file", "seed", "split", "n_steps", "n_robots", "sim_time_s", "n_lane_changes"]
    pd.testing.assert_frame_equal(sa[seeded], sb[seeded])
    assert sa["seed"].nunique() == 3 and not sa["seed"].equals(sc["seed"])
    assert sorted(sa["split"]) == ["test", "train", "val"]
    assert (sa["real_time_factor"] > 0).all() and list(sa["sim_time_s"]) == pytest.approx([30 * 0.032] * 3)


def test_wall_clock_columns_and_metrics_stay_out_of_the_results(tiny):
    (_, sa), (_, sb) = tiny["a"], tiny["b"]
    (ra, ta), (rb, _) = (experiment.split_timing(s, ["scenario"]) for s in (sa, sb))
    pd.testing.assert_frame_equal(ra, rb)
    assert list(ta.columns) == ["scenario", "wall_time_s", "setup_s", "real_time_factor"]
    assert list(ra.columns) == ["scenario", "file", "seed", "split", "n_steps", "n_robots", "sim_time_s", "n_lane_changes"]
    timings, m = experiment.timing_metrics(sa), tiny["result"]["metrics"]
    assert timings["real_time_factor_min"] > 0 and timings["wall_time_s_total"] > sa["wall_time_s"].sum()
    assert not set(timings) & set(m) and not [k for k in m if "wall" in k or "real_time" in k]
    assert set(experiment.HEADLINE) <= set(m) and 3 <= len(experiment.HEADLINE) <= 6


def test_a_smaller_rerun_removes_stale_scenario_files(tmp_path):
    for n in (2, 1):
        experiment.generate(experiment.LaneDatasetParams(**dict(TINY, n_scenarios=n, n_steps=3),
                                                         output_root=str(tmp_path)))
    assert sorted(p.name for p in (tmp_path / experiment.DATA_DIR).iterdir()) == ["scenario_000.npz"]


@pytest.mark.parametrize("name, key", [("r2_table2_1_position_range", "table_2_1"),
                                       ("r2_table2_2_velocity_range", "table_2_2")])
def test_tables_have_the_paper_columns_and_variables(tiny, name, key):
    spec = yaml.safe_load((ROOT / "data/paper_values/tables.yaml").read_text())[name]
    paper = pd.read_csv(ROOT / "data/paper_values" / f"{name}.csv", dtype=str, keep_default_na=False)
    ours = tiny["result"][key]
    assert set(spec["keys"] + spec["metrics"]) <= set(ours.columns)
    assert list(ours["variable"]) == list(paper["variable"])
    assert (ours["range"] == ours["max"] - ours["min"]).all()
    beside = experiment.beside_paper(name, ours)
    assert not (beside[[f"{m} (ours)" for m in spec["metrics"]]] == "not yet run").any().any()


def test_metrics_and_class_balance_follow_from_the_data(tiny):
    r = tiny["result"]
    m, runs = r["metrics"], r["runs"]
    assert m["n_samples_dataset"] == 3 * 30 * 4 and m["n_steps_per_scenario"] == 30
    assert m["x_range"] == pytest.approx(np.ptp(np.concatenate([run["x"].ravel() for run in runs])))
    assert sum(m[f"share_state_{s.lower()}"] for s in r["state_names"]) == pytest.approx(1.0)
    assert m["n_lane_changes"] == int(tiny["a"][1]["n_lane_changes"].sum())
    cb = r["class_balance"]
    present = cb[cb["n_before"] > 0]
    assert present["n_after"].nunique() == 1 and cb["n_after"].sum() == len(r["balanced_index"])
    assert cb["n_before"].sum() == 29 * 4            # the training scenario's samples (steps with a delta)
    assert m["state_majority_over_minority_after"] == 1.0
    lo, hi = r["preprocessing"]["position_lo"], r["preprocessing"]["position_hi"]
    assert lo.shape == hi.shape == (3,) and np.all(lo <= hi)
    assert set(r["balance"]["variable"]) == {"x", "y", "theta", "delta_x", "delta_y", "delta_theta", "speed"}


def test_gif_is_written_atomically_and_snapshot_checks_the_step(tiny, tmp_path):
    first = tiny["result"]["runs"][0]
    path = experiment.write_gif(tmp_path / "figures" / "scenario.gif", first, frames=5, fps=5)
    assert path.read_bytes()[:6] == b"GIF89a"
    with Image.open(path) as im:
        assert im.n_frames == 5                       # steps 0, 6, ..., 24 of 30
    assert [p.name for p in path.parent.iterdir()] == ["scenario.gif"]   # no temporary left behind
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    experiment.snapshot(ax, first, 29)
    with pytest.raises(ValueError, match="step must be in 0..29"):
        experiment.snapshot(ax, first, 30)
    plt.close(fig)
