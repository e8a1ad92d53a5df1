"""The whole quick profile through DVC, as `make repro-quick` runs it, in a fresh copy of the project.

The copy holds the tracked and untracked-but-not-ignored files (what a clone plus the working
changes would hold), is committed to a new git repository, and runs ``dvc exp run`` with the
``-S`` flags of params-quick.yaml. So every stage's wiring (params.yaml -> runner -> papermill ->
notebook -> outs) runs on every test run. Then: nothing is left to reproduce, a forced rerun of one
stage per report gives byte-identical result tables and metrics, and editing R3's figure helpers
marks no R1 or R2 stage as changed.
"""
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from reprolib.pipeline.profiles import set_param_flags
from reprolib.pipeline.stages import STAGES, stage

ROOT = Path(__file__).resolve().parents[1]
DETERMINISM_STAGES = ("r1_10_cartpole_lqr", "r2_10_lane_dataset", "r3_60_a3c_stability")

pytestmark = pytest.mark.pipeline


def _env(repo: Path) -> dict:
    """This interpreter's tools, and the copy's own ``src`` ahead of the installed (editable) reprolib."""
    env = dict(os.environ, OMP_NUM_THREADS="1", MPLBACKEND="Agg", PYDEVD_DISABLE_FILE_VALIDATION="1")
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(repo / "src"), env.get("PYTHONPATH", "")]))
    return env


def _run(repo: Path, *args: str) -> subprocess.CompletedProcess:
    result = subprocess.run(args, cwd=repo, env=_env(repo), capture_output=True, text=True)
    assert result.returncode == 0, f"{' '.join(args)} failed:\n{result.stdout[-4000:]}\n{result.stderr[-4000:]}"
    return result


def _project_files() -> list[str]:
    """Tracked and untracked (not ignored) files, less anything under a stage's DVC data output: a stage
    still running in this checkout has not yet had its output ignored, and a copy must not carry it."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                            capture_output=True, text=True, check=True).stdout.split("\0")
    outputs = tuple(f"{d}/" for s in STAGES for d in s.data)
    return [f for f in listed if f and (ROOT / f).is_file() and not (f + "/").startswith(outputs)]


_FAILED: list[str] = []


@pytest.fixture(scope="module")
def repo(tmp_path_factory) -> Path:
    """The copy after the quick profile ran (once: pytest would rerun a failed module fixture per test)."""
    if _FAILED:
        pytest.fail(f"the quick pipeline failed (see the first error): {_FAILED[0]}")
    try:
        return _quick_run(tmp_path_factory.mktemp("quick") / "repo")
    except AssertionError as err:
        _FAILED.append(str(err).splitlines()[0][:200])
        raise


def _quick_run(repo: Path) -> Path:
    for rel in _project_files():
        (repo / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / rel, repo / rel)
    _run(repo, "git", "init", "-q")
    _run(repo, "git", "add", "-A")
    _run(repo, "git", "-c", "user.name=ci", "-c", "user.email=ci@localhost", "commit", "-qm", "snapshot")
    base = yaml.safe_load((repo / "params.yaml").read_text())
    quick = yaml.safe_load((repo / "params-quick.yaml").read_text())
    _run(repo, "dvc", "exp", "run", *set_param_flags(quick, base))
    return repo


def _digests(repo: Path, names) -> dict:
    files = []
    for name in names:
        s = stage(name)
        files += s.table_files(timing=False) + list(s.metrics_files[:2])
        files += [p for d in s.data for p in ([d] if d.endswith(".npz") else sorted(
            str(f.relative_to(repo)) for f in (repo / d).rglob("*.npz")))]
    return {f: hashlib.sha256((repo / f).read_bytes()).hexdigest() for f in files}


def test_quick_profile_writes_every_declared_output_with_provenance(repo):
    dvc = yaml.safe_load((repo / "dvc.yaml").read_text())["stages"]
    for name, entry in dvc.items():
        outs = [next(iter(o)) if isinstance(o, dict) else o for o in entry["outs"] + entry.get("metrics", [])]
        missing = [o for o in outs if not (repo / o).exists()]
        assert not missing, f"stage {name} did not write {missing}"
    for s in STAGES:
        for path in s.table_files() + s.figure_files:
            if path.endswith((".csv", ".png")):
                prov = json.loads((repo / (path + ".prov.json")).read_text())
                assert prov["notebook"] == s.notebook and "seed" in prov, path


def test_quick_parameters_reach_the_notebooks_and_run_the_copys_code(repo):
    prov = json.loads((repo / "reports/metrics/r1_10_cartpole_lqr.json.prov.json").read_text())
    assert prov["parameters"]["n_rollouts"] == yaml.safe_load((repo / "params-quick.yaml").read_text())[
        "r1_10_cartpole_lqr"]["n_rollouts"]
    head = _run(repo, "git", "rev-parse", "HEAD").stdout.strip()
    assert prov["git"]["commit"] == head, "the notebooks imported another checkout's reprolib"


def test_nothing_left_to_reproduce(repo):
    assert json.loads(_run(repo, "dvc", "status", "--json").stdout or "{}") == {}
    assert "Running stage" not in _run(repo, "dvc", "repro").stdout


def test_forced_rerun_of_one_stage_per_report_is_byte_identical(repo):
    before = _digests(repo, DETERMINISM_STAGES)
    for name in DETERMINISM_STAGES:
        _run(repo, "dvc", "repro", "--force", "--single-item", name)
    after = _digests(repo, DETERMINISM_STAGES)
    changed = [f for f in before if before[f] != after[f]]
    assert not changed, f"result artifacts changed on a rerun with the same seed: {changed}"


def test_a_stage_on_the_ray_backend_writes_the_artifacts_of_the_default_backend(repo):
    """Issue 16: r1_60's CMA-ES chunks are executor tasks (two per dataset in the quick profile); rerun on a real
    local Ray (``ray.init`` with the machine's CPUs, not ``local_mode``), every result table, metric and dataset
    is byte-identical to the default ``processes`` run, and the provenance says which backend ran."""
    pytest.importorskip("ray")
    name = "r1_60_reacher_trajectories"
    assert yaml.safe_load((repo / "params-quick.yaml").read_text())[name]["chunk_size"] == 2
    before = _digests(repo, [name])
    env = dict(_env(repo), REPROLIB_EXECUTOR="ray", RAY_USAGE_STATS_ENABLED="0")
    env.pop("RAY_ADDRESS", None)
    result = subprocess.run(["dvc", "repro", "--force", "--single-item", name], cwd=repo, env=env,
                            capture_output=True, text=True)
    assert result.returncode == 0, f"{name} on ray failed:\n{result.stdout[-4000:]}\n{result.stderr[-4000:]}"
    after = _digests(repo, [name])
    changed = [f for f in before if before[f] != after[f]]
    assert not changed, f"the ray backend changed result artifacts: {changed}"
    table = stage(name).table_files(timing=False)[0]
    assert json.loads((repo / (table + ".prov.json")).read_text())["executor"]["backend"] == "ray"


def _changed(repo: Path) -> set[str]:
    return set(json.loads(_run(repo, "dvc", "status", "--json").stdout or "{}"))


def test_editing_r3_figure_helpers_reruns_no_r1_or_r2_stage(repo):
    helper = repo / "src/reprolib/plotting/r3.py"
    original = helper.read_text()
    before = _changed(repo)     # the report: the forced reruns above rewrote timing files
    try:
        helper.write_text(original + "\n\ndef _edited():\n    return None\n")
        changed = _changed(repo) - before
    finally:
        helper.write_text(original)
    assert changed and all(name.startswith("r3_") for name in changed), changed
    # The forced reruns rewrote wall-clock files: the report's inputs, and the run directories that stages
    # downstream of a forced stage read (A3C runs keep episodes_timing.csv beside their results; the
    # result files themselves are byte-identical, checked above). Nothing else may have changed.
    assert set(stage("r3_60_a3c_stability").data) & set(stage("r3_70_a3c_runs").inputs)   # why r3_70 is exempt
    exempt = {"report", "r3_70_a3c_runs"}
    assert not before - exempt, f"a rerun with the same seed changed the inputs of {sorted(before)}"
