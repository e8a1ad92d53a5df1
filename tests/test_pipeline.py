"""Pipeline wiring: profiles, benchmarks' record format, .ci/run calling the README's command."""
import json

import pytest
import yaml

from reprolib.pipeline.benchmark import best_time, write_benchmark
from reprolib.pipeline.profiles import flatten, set_param_flags


def test_quick_profile_only_overrides_known_parameters(root):
    base = yaml.safe_load((root / "params.yaml").read_text())
    quick = yaml.safe_load((root / "params-quick.yaml").read_text())
    flags = set_param_flags(quick, base)
    assert flags[0] == "-S" and len(flags) == 2 * len(flatten(quick))
    with pytest.raises(KeyError, match="unknown parameter 'r1_10_cartpole_lqr.n_rolouts'"):
        set_param_flags({"r1_10_cartpole_lqr": {"n_rolouts": 1}}, base)


def test_benchmark_record_has_the_required_fields(tmp_path):
    path = write_benchmark("demo", "steps/s", 300.0, 2.0, goal=100.0, root=tmp_path)
    record = json.loads(path.read_text())
    assert {"name", "metric", "value", "baseline", "ratio", "goal", "machine", "date"} <= set(record)
    assert record["ratio"] == 150.0 and record["goal_met"] is True
    with pytest.raises(ValueError, match="repeats must be >= 1"):
        best_time(lambda: None, 0)


def test_ci_runs_the_readme_test_command(root):
    readme, ci = (root / "README.md").read_text(), (root / ".ci/run").read_text()
    assert "make test" in readme and "make repro" in readme
    assert "make test" in ci
