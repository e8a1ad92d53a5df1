"""A stage's independent runs on every executor backend give the same artifacts: r1/50's model fits
(:func:`reprolib.experiments.r1_cartpole_ablation.fit_all`, tiny LQR datasets and a 1-epoch recipe) under
``REPROLIB_EXECUTOR`` = serial, processes and ray (a real ``ray.init(num_cpus=2)``, skipped without Ray)."""
import os

import numpy as np
import pytest

from reprolib.analysis.prediction_metrics import fit_minmax
from reprolib.experiments import r1_cartpole_ablation as ablation
from reprolib.models.trajectory import TrajectoryConfig
from reprolib.pipeline import executor
from reprolib.policies.trajectories import generate_lqr_dataset

CONFIG = TrajectoryConfig(hidden=(16,), epochs=1, batch_size=64)


def jobs():
    train, test = generate_lqr_dataset(4, 3), generate_lqr_dataset(3, 4)
    scaler = fit_minmax(train["states"])
    evals = {"test": (test, None), "zero_raw:test": (test, "raw")}
    return {("lqr", seed): (train, CONFIG, seed, evals, scaler) for seed in (0, 1, 2)}


def as_bytes(results: dict) -> dict:
    return {job: {name: np.asarray(v).tobytes() for name, v in r["mse_t"].items()} | {"n": r["n_samples"]}
            for job, r in results.items()}


@pytest.fixture(scope="module")
def serial_fits():
    os.environ[executor.ENV_VAR] = "serial"
    try:
        return as_bytes(ablation.fit_all(jobs(), "fits", progress=False))
    finally:
        del os.environ[executor.ENV_VAR]


def test_processes_backend_fits_equal_serial(serial_fits, monkeypatch):
    monkeypatch.setenv(executor.ENV_VAR, "processes")
    assert as_bytes(ablation.fit_all(jobs(), "fits", progress=False)) == serial_fits


def test_ray_backend_fits_equal_serial(serial_fits, monkeypatch):
    ray = pytest.importorskip("ray")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    monkeypatch.setenv("RAY_USAGE_STATS_ENABLED", "0")
    monkeypatch.setenv(executor.ENV_VAR, "ray")
    ray.init(num_cpus=2, object_store_memory=100 * 1024**2, include_dashboard=False, log_to_driver=False)
    try:
        assert as_bytes(ablation.fit_all(jobs(), "fits", progress=False)) == serial_fits
    finally:
        ray.shutdown()


def test_an_unknown_backend_stops_the_stage_naming_the_allowed_ones(monkeypatch):
    monkeypatch.setenv(executor.ENV_VAR, "threads")
    with pytest.raises(ValueError, match="serial, processes, ray"):
        ablation.fit_all(jobs(), "fits", progress=False)


@pytest.mark.parametrize("backend", ["serial", "processes", "ray"])
def test_cma_es_chunks_are_executor_tasks_with_the_same_datasets_on_every_backend(monkeypatch, tmp_path, backend):
    """r1/20, r1/40, r1/50 and r1/60 search in chunks through ``run_chunks``: n_workers > 1 hands them to the
    executor, whose backend changes nothing in the dataset (the in-process n_workers = 1 path is the reference)."""
    from reprolib.policies.trajectories import generate_nn_dataset

    tiny = dict(horizon=30, popsize=6, max_iter=3, progress=False)
    reference = generate_nn_dataset(1, 4, seed=11, n_workers=1, chunk_size=2, **tiny)
    monkeypatch.setenv(executor.ENV_VAR, backend)
    if backend == "ray":
        ray = pytest.importorskip("ray")
        monkeypatch.delenv("RAY_ADDRESS", raising=False)
        monkeypatch.setenv("RAY_USAGE_STATS_ENABLED", "0")
        ray.init(num_cpus=2, object_store_memory=100 * 1024**2, include_dashboard=False, log_to_driver=False)
    try:
        ds = generate_nn_dataset(1, 4, seed=11, n_workers=2, chunk_size=2, cache_dir=tmp_path, **tiny)
    finally:
        if backend == "ray":
            ray.shutdown()
    for key in ("theta", "initial_states", "states", "actions", "cost"):
        assert np.asarray(ds[key]).tobytes() == np.asarray(reference[key]).tobytes(), key
    assert len(list(tmp_path.glob("*.npz"))) == 2          # each task saved its own chunk


def test_a_failing_cma_es_chunk_names_itself_after_the_others_saved_theirs(monkeypatch, tmp_path):
    from reprolib.policies import trajectories

    monkeypatch.setenv(executor.ENV_VAR, "serial")
    search = trajectories.search_policies

    def fail_on_seed_block(depth, seeds, **kwargs):
        if seeds[0] == trajectories.run_seeds(11, 4)[2]:
            raise FloatingPointError("simulated divergence")
        return search(depth, seeds, **kwargs)

    monkeypatch.setattr(trajectories, "search_policies", fail_on_seed_block)
    with pytest.raises(executor.TaskError, match="FloatingPointError") as failed:
        trajectories.generate_nn_dataset(1, 4, seed=11, n_workers=2, chunk_size=2, cache_dir=tmp_path,
                                         horizon=30, popsize=6, max_iter=3, progress=False)
    assert list(failed.value.failures) == [1] and len(list(tmp_path.glob("*.npz"))) == 1


def _study_bytes(curves: dict) -> dict:
    return {key: [np.asarray(run["mse_t"]).tobytes() for run in runs] for key, runs in curves.items()}


def test_r1_model_studies_are_executor_tasks_with_the_same_curves_on_serial_and_processes(monkeypatch):
    """r1/30's and r1/65's model seeds (trajectory, one-step, ensemble members) run as executor tasks."""
    from reprolib.experiments import r1_cartpole_models as models
    from reprolib.models.trajectory import TrajectoryConfig as Config
    from reprolib.policies.trajectories import dataset_policy

    data = {"lqr": {"train": generate_lqr_dataset(4, 1), "test": generate_lqr_dataset(3, 2)}}
    scalers = {"lqr": fit_minmax(data["lqr"]["train"]["states"])}
    config = Config(epochs=1, hidden=(16,))
    params = models.CartpoleModelsParams(ensemble_size=2)
    calls, real = [], models.run_tasks
    monkeypatch.setattr(models, "run_tasks", lambda fn, specs, **kw: calls.append(kw["desc"]) or real(fn, specs, **kw))
    out = {}
    for backend in ("serial", "processes"):
        monkeypatch.setenv(executor.ENV_VAR, backend)
        curves = models.train_and_evaluate(data, scalers, ("lqr",), [0, 1], config)
        curves.update(models.one_step_study(data, scalers, "lqr", [0, 1], 1, dataset_policy))
        ensemble = models.ensemble_study(data["lqr"], scalers["lqr"], config, params)
        out[backend] = (_study_bytes(curves), ensemble["member_mse"].tobytes(), ensemble["ensemble_mse"])
    assert out["serial"] == out["processes"]
    assert calls == ["trajectory models", "one-step models", "ensemble members"] * 2
    keys = list(_study_bytes(curves))
    assert keys == [("trajectory", "lqr", "train"), ("trajectory", "lqr", "test"), ("trajectory_zero_theta", "lqr", "test"),
                    ("one_step_open_loop", "lqr", "train"), ("one_step_closed_loop", "lqr", "train"),
                    ("one_step_open_loop", "lqr", "test"), ("one_step_closed_loop", "lqr", "test")]
    assert all(len(runs) == 2 for runs in out["serial"][0].values())


def test_r3_a3c_runs_are_executor_tasks_deterministic_with_one_worker(monkeypatch, tmp_path):
    """r3/20, r3/30, r3/50 (train_runs) and r3/60 (train_variants) hand each A3C run to the executor with
    cpus_per_task = its A3C workers; one worker: the same episodes on serial and processes; two workers
    (A3C's own processes inside an executor task) run too."""
    from reprolib.experiments import r3_a3c_stability as stability
    from reprolib.experiments import r3_path_following as rpf

    spec = rpf.SPECS["ship_straight"]
    out = {}
    for backend in ("serial", "processes"):
        monkeypatch.setenv(executor.ENV_VAR, backend)
        records = rpf.train_runs([(spec, 0, 2), (spec, 1, 2)], 1, tmp_path / backend, snapshot_every=1, progress=False)
        assert list(records) == [("ship_straight", 0), ("ship_straight", 1)]
        results = {k: rpf.split_timing(r, rpf.EPISODE_TIMING, rpf.RECORD_KEYS)[0] for k, r in records.items()}
        out[backend] = {k: r.to_csv(index=False) for k, r in results.items()}
        assert (rpf.run_dir(tmp_path / backend, "ship_straight", 1) / "episodes.csv").exists()
    assert out["serial"] == out["processes"]
    params = stability.StabilityParams(variants=["table1"], n_seeds=1, episodes=2, n_workers=2)
    runs = stability.train_variants(params, progress=False)
    assert set(runs.variant) == {"table1"} and len(runs) == 2
