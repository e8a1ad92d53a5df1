"""Notebooks: committed stripped, parameters cell first, a DVC stage each, and they run under
papermill with their quick defaults (in DVC stage order, into a temporary output root)."""
import ast
import json
from pathlib import Path

import nbformat
import papermill as pm
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "notebooks").glob("*/*.ipynb"))
STAGES = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text())


def stage_of(notebook: str) -> tuple[str, dict]:
    matches = [(name, s) for name, s in STAGES.items() if f"papermill {notebook} " in s["cmd"]]
    assert len(matches) == 1, f"{notebook} needs exactly one DVC stage running it with papermill"
    return matches[0]


def parameter_names(notebook: str) -> set[str]:
    nb = nbformat.read(ROOT / notebook, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert "parameters" in code[0].metadata.get("tags", []), f"{notebook}: first code cell must be tagged parameters"
    return {t.id for node in ast.parse(code[0].source).body for t in getattr(node, "targets", [])}


def test_there_are_notebooks():
    assert "notebooks/r1/10_cartpole_lqr.ipynb" in NOTEBOOKS


@pytest.mark.parametrize("notebook", NOTEBOOKS)
def test_notebook_is_committed_stripped_with_python3_kernel(notebook):
    nb = json.loads((ROOT / notebook).read_text())
    assert nb["metadata"]["kernelspec"]["name"] == "python3"
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [] and cell["execution_count"] is None, f"{notebook}: strip outputs (make strip)"


@pytest.mark.parametrize("notebook", NOTEBOOKS)
def test_stage_passes_params_yaml_values_the_notebook_declares(notebook):
    name, stage = stage_of(notebook)
    declared = parameter_names(notebook)
    assert "output_root" in declared and "-p output_root ." in stage["cmd"]
    assert stage["params"] == [name], "the stage tracks its own params.yaml section"
    for key in PARAMS[name]:
        assert key in declared, f"params.yaml {name}.{key} is not a parameter of {notebook}"
        passed = (f"-p {key} ${{{name}.{key}}}", f'-y "{key}: ${{{name}.{key}}}"')  # -y: YAML, for booleans
        assert any(p in stage["cmd"] for p in passed), f"stage {name} does not pass {key}"
    assert notebook in stage["deps"]
    assert not any("reports/executed" in d for s in STAGES.values() for d in s.get("deps", [])), \
        "no stage may depend on an executed notebook"


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    """Every notebook with its quick defaults, in dvc.yaml order, sharing one output root."""
    out = tmp_path_factory.mktemp("quick")
    (out / "executed").mkdir()
    for notebook in [nb for name in STAGES for nb in NOTEBOOKS if f"papermill {nb} " in STAGES[name]["cmd"]]:
        pm.execute_notebook(str(ROOT / notebook), str(out / "executed" / Path(notebook).name),
                            parameters={"output_root": str(out)}, kernel_name="python3", cwd=str(ROOT),
                            progress_bar=False)
    return out


@pytest.mark.notebook
@pytest.mark.parametrize("notebook", NOTEBOOKS)
def test_notebook_runs_with_quick_parameters_and_writes_its_outs(notebook, quick_run):
    _, stage = stage_of(notebook)
    outs = [next(iter(o)) if isinstance(o, dict) else o for o in stage["outs"] + stage.get("metrics", [])]
    missing = [o for o in outs if not (quick_run / o).exists()]
    assert not missing, f"{notebook} did not write {missing}"
    for o in outs:
        if o.endswith(".csv"):
            assert (quick_run / (o + ".prov.json")).exists(), f"{o} has no provenance"


@pytest.mark.notebook
def test_bad_parameter_stops_the_notebook_before_any_output(tmp_path):
    with pytest.raises(pm.PapermillExecutionError) as err:
        pm.execute_notebook(str(ROOT / "notebooks/r1/10_cartpole_lqr.ipynb"), str(tmp_path / "out.ipynb"),
                            parameters={"output_root": str(tmp_path / "root"), "n_rollouts": -3},
                            kernel_name="python3", cwd=str(ROOT), progress_bar=False)
    assert "n_rollouts" in str(err.value) and "greater than 0" in str(err.value)
    assert not (tmp_path / "root").exists()
