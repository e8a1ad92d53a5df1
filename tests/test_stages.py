"""The stage table, dvc.yaml generated from it, complete dependencies and report isolation."""
import ast
import copy
from pathlib import Path

import pytest
import yaml

from reprolib.pipeline import deps, stages
from reprolib.pipeline.run_notebook import notebook_parameters

ROOT = Path(__file__).resolve().parents[1]
DVC = yaml.safe_load((ROOT / "dvc.yaml").read_text())

#: Modules that belong to one report; a stage of another report must not depend on them.
OWNED = {
    "r1": ("src/reprolib/policies/", "src/reprolib/models/", "src/reprolib/analysis/", "src/reprolib/envs/cartpole.py",
           "src/reprolib/envs/reacher.py", "src/reprolib/envs/arm_dynamics.py",
           "src/reprolib/plotting/r1.py", "src/reprolib/experiments/r1_"),
    "r2": ("src/reprolib/lane/", "src/reprolib/experiments/r2_"),
    "r3": ("src/reprolib/rl/", "src/reprolib/paths.py", "src/reprolib/envs/path_following.py",
           "src/reprolib/envs/car.py", "src/reprolib/envs/mariner.py", "src/reprolib/plotting/r3.py",
           "src/reprolib/experiments/r3_"),
}


def test_dvc_yaml_is_the_generated_stage_table():
    assert (ROOT / "dvc.yaml").read_text() == stages.dvc_yaml_text(), \
        "dvc.yaml is stale: run `python -m reprolib.pipeline.stages`"


def test_every_stage_lists_its_whole_import_closure():
    assert stages.missing_deps(DVC["stages"]) == {}


def test_a_stage_missing_one_module_is_named_with_the_module():
    synthetic = copy.deepcopy(DVC["stages"])
    synthetic["r1_40_cartpole_more_data"]["deps"].remove("src/reprolib/analysis/prediction_metrics.py")
    assert stages.missing_deps(synthetic) == {"r1_40_cartpole_more_data": ["src/reprolib/analysis/prediction_metrics.py"]}


def test_closure_follows_relative_imports_entry_points_parents_and_assets(tmp_path):
    pkg = tmp_path / "src/reprolib"
    for rel, text in {
        "__init__.py": "",
        "a/__init__.py": "",
        "a/b.py": "from . import c\nfrom ..d import e\n",
        "a/c.py": "def f():\n    import reprolib.g\n",
        "d/__init__.py": "",
        "d/e.py": "ENTRY = 'reprolib.h:Env'\nURDF = 'robot.urdf'\n",
        "g.py": "",
        "h.py": "",
        "unused.py": "",
        "d/assets/robot.urdf": "<robot/>",
        "d/assets/other.urdf": "<robot/>",
    }.items():
        (pkg / rel).parent.mkdir(parents=True, exist_ok=True)
        (pkg / rel).write_text(text)
    (tmp_path / "script.py").write_text("from reprolib.a.b import c\n")
    got = deps.source_closure("script.py", root=tmp_path)
    assert got == [f"src/reprolib/{p}" for p in ("__init__.py", "a/__init__.py", "a/b.py", "a/c.py", "d/__init__.py",
                                                  "d/assets/robot.urdf", "d/e.py", "g.py", "h.py")]


@pytest.mark.parametrize("init", sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "src/reprolib").rglob("__init__.py")))
def test_package_init_files_are_import_light(init):
    tree = ast.parse((ROOT / init).read_text())
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)} | \
               {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    allowed = {"artifacts", "params"} if init == "src/reprolib/pipeline/__init__.py" else set()
    assert imported <= allowed, f"{init} imports {sorted(imported - allowed)}: import from the submodules instead"


@pytest.mark.parametrize("stage", [s for s in stages.STAGES if s.notebook], ids=lambda s: s.name)
def test_no_stage_depends_on_another_reports_modules(stage):
    report = stage.name[:2]
    foreign = [d for d in stages.stage_deps(stage) for other, prefixes in OWNED.items()
               if other != report and d.startswith(prefixes)]
    assert not foreign, f"{stage.name} depends on other reports' modules: {foreign}"


def test_report_stage_reads_every_report_artifact_and_nothing_executed():
    report_deps = set(DVC["stages"]["report"]["deps"])
    for s in stages.STAGES:
        missing = [p for p in s.report_outputs if not p.endswith(".md") and p not in report_deps]
        assert not missing, f"report stage does not depend on {s.name}'s {missing}"
    assert not any("reports/executed" in d for st in DVC["stages"].values() for d in st.get("deps", []))


def test_stage_inputs_are_other_stages_outputs_or_committed_files():
    produced = {p for s in stages.STAGES for p in list(s.data) + s.report_outputs}
    for s in stages.STAGES:
        for path in s.inputs:
            assert path in produced or (ROOT / path).exists(), f"{s.name} reads {path}, which nothing produces"


def test_every_params_section_belongs_to_a_stage_and_the_runner_passes_it():
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    assert set(params) == {s.name for s in stages.STAGES}
    got = notebook_parameters("notebooks/r2/20_lane_surrogates.ipynb", ROOT / "params.yaml")
    assert got["output_root"] == "." and got["cv_n_past"] == params["r2_20_lane_surrogates"]["cv_n_past"]
    assert isinstance(got["cv_n_past"], list)
    with pytest.raises(KeyError, match="no section 'r9_10_nope'"):
        notebook_parameters("notebooks/r9/10_nope.ipynb", ROOT / "params.yaml")


def test_unknown_stage_lists_the_stage_names():
    with pytest.raises(KeyError, match="unknown stage 'r1_99'; stages: r1_10_cartpole_lqr, "):
        stages.stage("r1_99")
