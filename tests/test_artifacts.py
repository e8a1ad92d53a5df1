"""Atomic artifact writing, provenance sidecars, non-finite numbers in JSON."""
import json

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from reprolib.pipeline import Run, atomic_path, write_json
from reprolib.pipeline.artifacts import stage_name


def test_atomic_path_leaves_nothing_when_the_writer_fails(tmp_path):
    target = tmp_path / "sub" / "table.csv"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert not target.exists() and list(target.parent.iterdir()) == []


def test_atomic_path_keeps_the_old_file_until_the_new_one_is_complete(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("new but incomplete")
            raise RuntimeError
    assert target.read_text() == "old"


def test_run_writes_named_artifacts_with_provenance(tmp_path):
    run = Run("notebooks/r1/10_cartpole_lqr.ipynb", {"seed": 7}, seed=7, root=tmp_path)
    run.table(pd.DataFrame({"a": [1.0, 2.5]}), "r1_test_table", caption="cap")
    fig, ax = plt.subplots()
    ax.plot([0, 1])
    run.figure(fig, "r1_fig99_test", caption="a figure")
    run.metrics({"x": 1.5, "diverged": float("inf")}, headline=["x"])
    run.timings({"train_s": 0.25})
    run.arrays("r1/test", states=np.zeros((2, 3)))
    assert (tmp_path / "reports/tables/r1_test_table.csv").read_text() == "a\n1\n2.5\n"
    assert (tmp_path / "reports/tables/r1_test_table.md").exists()
    assert (tmp_path / "reports/figures/r1_fig99_test.png").read_bytes()[:4] == b"\x89PNG"
    metrics = json.loads((tmp_path / "reports/metrics/r1_10_cartpole_lqr.json").read_text())
    assert metrics == {"x": 1.5, "diverged": "inf"}
    assert json.loads((tmp_path / "reports/metrics/r1_10_cartpole_lqr_headline.json").read_text()) == {"x": 1.5}
    timing = json.loads((tmp_path / "reports/metrics/r1_10_cartpole_lqr_timing.json").read_text())
    assert timing["train_s"] == 0.25 and timing["stage_wall_s"] >= 0
    assert timing["cpu_count"] >= 1 and timing["load_avg_1min"] >= 0 and timing["load_avg_15min"] >= 0
    with pytest.raises(ValueError, match="written by Run.timings itself"):
        run.timings({"load_avg_1min": 0.0})
    assert np.load(tmp_path / "data/r1/test.npz")["states"].shape == (2, 3)
    prov = json.loads((tmp_path / "reports/tables/r1_test_table.csv.prov.json").read_text())
    assert prov["notebook"] == "notebooks/r1/10_cartpole_lqr.ipynb" and prov["seed"] == 7
    assert prov["parameters"] == {"seed": 7} and prov["caption"] == "cap"
    assert {"commit", "dirty"} <= set(prov["git"]) and prov["libraries"]["numpy"] == np.__version__
    assert prov["wall_time_s"] >= 0
    assert len(run.written) == 6


@pytest.mark.parametrize("backend", ["serial", "processes", "ray"])
def test_provenance_records_the_executor_backend_of_the_environment(tmp_path, monkeypatch, backend):
    monkeypatch.setenv("REPROLIB_EXECUTOR", backend)
    monkeypatch.setenv("RAY_ADDRESS", "10.0.0.1:6379")
    run = Run("notebooks/r1/10_cartpole_lqr.ipynb", {"seed": 7}, seed=7, root=tmp_path)
    run.table(pd.DataFrame({"a": [1.0]}), "r1_test_table")
    executor = json.loads((tmp_path / "reports/tables/r1_test_table.csv.prov.json").read_text())["executor"]
    assert executor["backend"] == backend and executor["cpus"] >= 1
    assert executor["ray_address"] == ("10.0.0.1:6379" if backend == "ray" else None)


def test_an_unknown_executor_backend_stops_a_run_before_any_work(tmp_path, monkeypatch):
    monkeypatch.setenv("REPROLIB_EXECUTOR", "dask")
    with pytest.raises(ValueError, match=r"unknown executor backend 'dask'.*allowed: serial, processes, ray"):
        Run("notebooks/r1/10_cartpole_lqr.ipynb", {"seed": 7}, seed=7, root=tmp_path)
    assert not (tmp_path / "reports").exists()


def test_a_published_table_shows_the_paper_and_the_ratio_in_its_markdown(tmp_path):
    run = Run("notebooks/r1/30_cartpole_models.ipynb", {}, seed=0, root=tmp_path)
    ours = pd.DataFrame({"depth": [0, 7], "n_params": [31, 211], "eval_set": ["test", "test"], "mse": [1.678, 2.0],
                         "n_seeds": [3, 3]})
    run.table(ours, "r1_table2_depth_cartpole", caption="Table 2.", conventions="eq. 21, summed over 250 steps")
    md = (tmp_path / "reports/tables/r1_table2_depth_cartpole.md").read_text()
    assert md.startswith("Table 2.\n\nConventions: eq. 21, summed over 250 steps\n\nPaper columns")
    header, _, first = md.splitlines()[6:9]
    assert [c.strip() for c in header.strip("|").split("|")] == [
        "depth", "n_params", "eval_set", "mse (paper)", "mse (ours)", "mse ratio (ours/paper)", "n_seeds"]
    assert [c.strip() for c in first.strip("|").split("|")] == ["0", "31", "test", "0.839", "1.678", "2", "3"]
    assert "| 7 " in md and "not yet run" in md   # our extra row, and the paper rows we lack
    # the CSV stays ours only
    assert (tmp_path / "reports/tables/r1_table2_depth_cartpole.csv").read_text().splitlines()[0] == \
        "depth,n_params,eval_set,mse,n_seeds"
    with pytest.raises(ValueError, match="lacks the paper's columns"):
        run.table(ours.drop(columns="mse"), "r1_table2_depth_cartpole")


def test_metrics_need_headline_keys_that_exist(tmp_path):
    run = Run("notebooks/r1/10_cartpole_lqr.ipynb", {}, seed=0, root=tmp_path)
    with pytest.raises(ValueError, match=r"headline keys \['y'\] must be keys of the metrics; they are: x"):
        run.metrics({"x": 1.0}, headline=["y"])
    with pytest.raises(ValueError, match="none given"):
        run.metrics({"x": 1.0}, headline=[])
    with pytest.raises(ValueError, match=r"\[.stage_wall_s.\] are written by Run.timings itself"):
        run.timings({"stage_wall_s": 3.0})
    assert not (tmp_path / "reports").exists()


def test_json_writer_keeps_non_finite_values_as_strings(tmp_path):
    path = write_json(tmp_path / "m.json", {"a": float("nan"), "b": [float("-inf"), 1.0], "c": np.float32(2)})
    assert json.loads(path.read_text()) == {"a": "nan", "b": ["-inf", 1.0], "c": 2.0}


def test_stage_name():
    assert stage_name("notebooks/r3/20_a3c_car.ipynb") == "r3_20_a3c_car"


def test_write_npz_is_byte_stable_and_loadable(tmp_path, monkeypatch):
    """The same arrays give the same bytes even when written at another time (np.savez stamps the time)."""
    import time as time_module

    from reprolib.pipeline.artifacts import write_npz

    arrays = {"a": np.arange(6.0).reshape(2, 3), "names": np.array(["x", "y"]), "k": np.int64(3)}
    first = write_npz(tmp_path / "a.npz", arrays).read_bytes()
    monkeypatch.setattr(time_module, "time", lambda: 2e9)        # 2033: a later clock
    monkeypatch.setattr(time_module, "localtime", lambda *a: time_module.gmtime(2e9))
    assert write_npz(tmp_path / "b.npz", arrays).read_bytes() == first
    with np.load(tmp_path / "b.npz", allow_pickle=False) as z:
        assert list(z.keys()) == ["a", "names", "k"]
        np.testing.assert_array_equal(z["a"], arrays["a"])
        assert z["names"].tolist() == ["x", "y"] and z["k"] == 3
    assert not list(tmp_path.glob(".*.tmp"))


def test_figures_of_other_than_paper_parameters_say_so_in_their_title(tmp_path):
    import yaml

    from reprolib.pipeline.artifacts import profile_label
    from reprolib.pipeline.provenance import PROJECT_ROOT

    paper = yaml.safe_load((PROJECT_ROOT / "params.yaml").read_text())["r1_10_cartpole_lqr"]
    quick = {**paper, **yaml.safe_load((PROJECT_ROOT / "params-quick.yaml").read_text())["r1_10_cartpole_lqr"]}
    assert profile_label("r1_10_cartpole_lqr", paper) == ""
    assert profile_label("r1_10_cartpole_lqr", quick) == "quick profile"
    assert profile_label("r1_10_cartpole_lqr", {**paper, "n_rollouts": 3}) == "not the paper profile"
    run = Run("notebooks/r1/10_cartpole_lqr.ipynb", quick, seed=0, root=tmp_path)
    fig, ax = plt.subplots()
    fig.suptitle("Figure 4a")
    run.figure(fig, "r1_fig99_quick", caption="c")
    assert fig.get_suptitle() == "Figure 4a  [quick profile]"
