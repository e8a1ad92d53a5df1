"""reprolib.pipeline.executor: same results on every backend, in spec order, CPU accounting, failures."""
import os
import pickle
import sys

import pytest

from reprolib.pipeline import executor
from reprolib.pipeline._executor_demo import (
    DemoSpec,
    crash_if_asked,
    fail_if_asked,
    seeded_arrays,
    sleep_then_index,
    timed_interval,
)
from reprolib.pipeline.executor import (
    TaskError,
    backend_name,
    executor_provenance,
    run_tasks,
    task_dir,
)

SPECS = [{"seed": s, "n": 8 + s} for s in range(5)]


def as_bytes(results):
    return [(r.dtype.str, r.shape, r.tobytes()) for r in results]


def max_overlap(intervals) -> int:
    """The largest number of (start, end) intervals open at one instant."""
    events = sorted([(s, 1) for s, _, _ in intervals] + [(e, -1) for _, e, _ in intervals],
                    key=lambda t: (t[0], t[1]))  # an end before a start at the same instant
    open_, best = 0, 0
    for _, step in events:
        open_ += step
        best = max(best, open_)
    return best


@pytest.fixture(autouse=True)
def _no_env_backend(monkeypatch):
    monkeypatch.delenv(executor.ENV_VAR, raising=False)


@pytest.fixture(scope="module")
def serial_reference():
    return as_bytes(run_tasks(seeded_arrays, SPECS, backend="serial", progress=False))


def test_processes_equal_serial_bytes(serial_reference):
    assert as_bytes(run_tasks(seeded_arrays, SPECS, progress=True, desc="demo")) == serial_reference
    # A frozen-dataclass spec gives the same draw as the equal dict.
    dc = run_tasks(seeded_arrays, [DemoSpec(s["seed"], s["n"]) for s in SPECS], backend="serial", progress=False)
    assert as_bytes(dc) == serial_reference


def test_order_kept_with_unequal_durations():
    specs = [{"i": i, "sleep": d} for i, d in enumerate([0.4, 0.0, 0.25, 0.0, 0.1])]
    assert run_tasks(sleep_then_index, specs, backend="processes", progress=False) == list(range(5))
    assert run_tasks(sleep_then_index, specs, backend="serial", progress=False) == list(range(5))


def test_seconds_are_each_tasks_wall_time_in_spec_order():
    specs = [{"i": i, "sleep": d} for i, d in enumerate([0.3, 0.0, 0.15])]
    for backend in ("serial", "processes"):
        seconds: list = []
        run_tasks(sleep_then_index, specs, backend=backend, progress=False, seconds=seconds)
        assert len(seconds) == 3 and seconds[0] >= 0.3 and seconds[2] >= 0.15 and seconds[1] >= 0  # lower bounds only
    seconds = []
    with pytest.raises(TaskError):
        run_tasks(fail_if_asked, [{"i": 0}, {"i": 1, "fail": True}], backend="serial", progress=False, seconds=seconds)
    assert len(seconds) == 2 and all(s >= 0 for s in seconds)   # failures are timed too


def test_cpus_per_task_limits_overlap(monkeypatch):
    n = executor.available_cpus()
    specs = [{"sleep": 0.15}] * 4
    intervals = run_tasks(timed_interval, specs, cpus_per_task=2 if n >= 2 else 1, progress=False)
    assert max_overlap(intervals) <= max(1, n // 2)
    # With 4 CPUs (as the scheduler sees them) and 3 per task (callable), one task at a time.
    monkeypatch.setattr(executor, "available_cpus", lambda: 4)
    intervals = run_tasks(timed_interval, specs, cpus_per_task=lambda spec: 3, progress=False)
    assert max_overlap(intervals) == 1


def check_failure_report(backend):
    specs = [{"i": 0}, {"i": 1, "fail": True}, {"i": 2}]
    with pytest.raises(TaskError) as info:
        run_tasks(fail_if_asked, specs, backend=backend, progress=False)
    err = info.value
    assert isinstance(err, RuntimeError)
    assert repr(specs[1]) in str(err) and "ValueError: asked to fail (i=1)" in str(err)
    assert err.results == [0, None, 20]
    assert list(err.failures) == [1] and "ValueError" in err.failures[1] and "fail_if_asked" in err.failures[1]
    again = pickle.loads(pickle.dumps(err))
    assert str(again) == str(err) and again.results == err.results and again.failures == err.failures


@pytest.mark.parametrize("backend", ["serial", "processes"])
def test_failure_reported_others_complete(backend):
    check_failure_report(backend)


def test_dead_worker_reported_others_complete():
    specs = [{"i": 0}, {"i": 1, "crash": True}, {"i": 2}]
    with pytest.raises(TaskError) as info:  # 2 CPUs a task: one at a time, so only the crash fails
        run_tasks(crash_if_asked, specs, cpus_per_task=executor.available_cpus(), progress=False)
    assert info.value.results == [0, None, 2] and list(info.value.failures) == [1]
    assert "died" in str(info.value)


def test_backend_choice(monkeypatch):
    assert backend_name() == "processes"
    monkeypatch.setenv(executor.ENV_VAR, "serial")
    assert backend_name() == "serial" and backend_name("ray") == "ray"
    assert executor_provenance() == {"backend": "serial", "cpus": executor.available_cpus(), "ray_address": None}
    monkeypatch.setenv(executor.ENV_VAR, "threads")
    with pytest.raises(ValueError, match=r"'threads'.*REPROLIB_EXECUTOR.*serial, processes, ray"):
        run_tasks(seeded_arrays, SPECS, progress=False)
    monkeypatch.delenv(executor.ENV_VAR)
    with pytest.raises(ValueError, match=r"'dask'.*argument.*serial, processes, ray"):
        run_tasks(seeded_arrays, SPECS, backend="dask", progress=False)


def test_bad_inputs():
    n = executor.available_cpus()
    with pytest.raises(ValueError, match="int >= 1"):
        run_tasks(seeded_arrays, SPECS, cpus_per_task=0, progress=False)
    with pytest.raises(TypeError, match="int >= 1"):
        run_tasks(seeded_arrays, SPECS, cpus_per_task=True, progress=False)
    with pytest.raises(TypeError, match="int >= 1"):
        run_tasks(seeded_arrays, SPECS, cpus_per_task=1.5, progress=False)
    with pytest.raises(ValueError, match="int >= 1"):
        run_tasks(seeded_arrays, SPECS, cpus_per_task=lambda spec: spec["seed"], progress=False)
    with pytest.raises(ValueError, match=rf"cpus_per_task={n + 1}.*the {n} CPUs"):
        run_tasks(seeded_arrays, SPECS, cpus_per_task=n + 1, progress=False)
    with pytest.raises(TypeError, match="sequence"):
        run_tasks(seeded_arrays, (s for s in SPECS), progress=False)
    with pytest.raises(TypeError, match="sequence"):
        run_tasks(seeded_arrays, "abc", progress=False)
    assert run_tasks(seeded_arrays, [], progress=False) == []


def test_ray_missing_names_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    with pytest.raises(ImportError, match=r"pip install -e '\.\[ray\]'"):
        run_tasks(seeded_arrays, SPECS, backend="ray", progress=False)


def test_task_dir(tmp_path):
    a = task_dir(tmp_path, {"seed": 1, "lr": 0.01, "name": "cart pole/x"})
    assert a == task_dir(str(tmp_path), {"name": "cart pole/x", "lr": 0.01, "seed": 1})  # key order
    assert a.parent == tmp_path and a.name.startswith("lr-0.01_name-cart_pole_x_seed-1-")
    assert task_dir(tmp_path, DemoSpec(3, 4)) == task_dir(tmp_path, {"seed": 3, "n": 4})
    names = {task_dir(tmp_path, {"seed": s, "n": n}).name for s in range(20) for n in (1, 2)}
    assert len(names) == 40
    assert task_dir(tmp_path, {"seed": 1}) != task_dir(tmp_path, {"seed": "1"})
    assert not a.exists()


@pytest.fixture(scope="module")
def ray_local():
    ray = pytest.importorskip("ray")
    saved = os.environ.pop("RAY_ADDRESS", None)  # a local Ray, never a cluster this shell points at
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")  # and no usage report sent anywhere
    ray.init(num_cpus=2, object_store_memory=100 * 1024**2, include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()
        if saved is not None:
            os.environ["RAY_ADDRESS"] = saved


def test_ray_backend(ray_local, serial_reference):
    assert as_bytes(run_tasks(seeded_arrays, SPECS, backend="ray", progress=False)) == serial_reference
    specs = [{"i": i, "sleep": d} for i, d in enumerate([0.4, 0.0, 0.2, 0.0])]
    assert run_tasks(sleep_then_index, specs, backend="ray", progress=False) == list(range(4))
    intervals = run_tasks(timed_interval, [{"sleep": 0.15}] * 4, cpus_per_task=2, backend="ray", progress=False)
    assert max_overlap(intervals) == 1  # 2 CPUs in this Ray, 2 a task
    check_failure_report("ray")
    record = executor_provenance("ray")
    assert record["backend"] == "ray" and record["ray_cpus"] == 2 and record["ray_address"]
