"""Notebooks: committed stripped, parameters cell first, one DVC stage each passing its params.yaml
section. (Every notebook runs with quick parameters through DVC in tests/test_quick_pipeline.py.)"""
import ast
import json
from pathlib import Path

import nbformat
import papermill as pm
import pytest
import yaml

from reprolib.pipeline.stages import stage_of_notebook, stages_of_notebook

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "notebooks").glob("*/*.ipynb"))
PARAMS = yaml.safe_load((ROOT / "params.yaml").read_text())
QUICK = yaml.safe_load((ROOT / "params-quick.yaml").read_text())


def parameter_names(notebook: str) -> set[str]:
    nb = nbformat.read(ROOT / notebook, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert "parameters" in code[0].metadata.get("tags", []), f"{notebook}: first code cell must be tagged parameters"
    return {t.id for node in ast.parse(code[0].source).body for t in getattr(node, "targets", [])}


@pytest.mark.parametrize("notebook", NOTEBOOKS)
def test_papermill_reads_every_parameter_of_the_parameters_cell(notebook):
    """A comment papermill cannot parse (e.g. "# ... lr = 0.1 t / 40: 40") drops that parameter from its
    inspection, and a stage passing it then warns "unknown parameter"."""
    assert set(pm.inspect_notebook(str(ROOT / notebook))) == parameter_names(notebook)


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
def test_each_notebook_has_its_stage_and_declares_the_params_of_all_its_stages(notebook):
    declared = parameter_names(notebook)
    assert "output_root" in declared
    for stage in stages_of_notebook(notebook):      # its own stage first, then declared variants
        assert stage.name in PARAMS, f"params.yaml has no section {stage.name}"
        for profile in (PARAMS, QUICK):
            unknown = [k for k in profile.get(stage.name, {}) if k not in declared]
            assert not unknown, f"params {stage.name}.{unknown} are not parameters of {notebook}"


@pytest.mark.notebook
def test_bad_parameter_stops_the_notebook_before_any_output(tmp_path):
    with pytest.raises(pm.PapermillExecutionError) as err:
        pm.execute_notebook(str(ROOT / "notebooks/r1/10_cartpole_lqr.ipynb"), str(tmp_path / "out.ipynb"),
                            parameters={"output_root": str(tmp_path / "root"), "n_rollouts": -3},
                            kernel_name="python3", cwd=str(ROOT), progress_bar=False)
    assert "n_rollouts" in str(err.value) and "greater than 0" in str(err.value)
    assert not (tmp_path / "root").exists()


@pytest.mark.parametrize("notebook", NOTEBOOKS)
def test_first_cell_names_the_notebooks_that_must_run_before(notebook):
    from reprolib.pipeline.stages import prerequisites

    nb = json.loads((ROOT / notebook).read_text())
    first = "".join(nb["cells"][0]["source"])
    assert nb["cells"][0]["cell_type"] == "markdown" and "**Run first**" in first
    for needed in prerequisites(stage_of_notebook(notebook)):
        assert needed in first, f"{notebook}'s first cell must say that {needed} runs before it"


@pytest.mark.parametrize("notebook", NOTEBOOKS)
def test_every_module_attribute_a_notebook_reads_exists(notebook):
    """``from reprolib... import X as name`` then ``name.attr``: each attr exists (a fast check of what only the
    quick pipeline would otherwise find, e.g. an import a linter dropped from the module)."""
    import importlib

    nb = nbformat.read(ROOT / notebook, as_version=4)
    source = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
    tree = ast.parse(source)
    modules = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("reprolib"):
            for alias in node.names:
                full = f"{node.module}.{alias.name}"
                try:
                    modules[alias.asname or alias.name] = importlib.import_module(full)
                except ModuleNotFoundError:
                    continue        # a function or class, not a module
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.startswith("reprolib"):
                    modules[alias.asname or alias.name] = importlib.import_module(alias.name)
    missing = [f"{n.value.id}.{n.attr}" for n in ast.walk(tree)
               if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id in modules
               and not hasattr(modules[n.value.id], n.attr)]
    assert not missing, f"{notebook} reads attributes its modules lack: {sorted(set(missing))}"
