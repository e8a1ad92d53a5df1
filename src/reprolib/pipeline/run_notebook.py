"""Run one notebook stage: ``python -m reprolib.pipeline.run_notebook notebooks/r1/10_cartpole_lqr.ipynb``.

The notebook runs under papermill with its ``params.yaml`` section (the section is the stage name,
:func:`reprolib.pipeline.artifacts.stage_name`) and ``output_root = "."``; the executed copy goes to
``reports/executed/<report>/`` (not tracked). Values go in as YAML types, lists included, so no
parameter needs a string encoding (``dvc exp run -S section.key=[1,2]`` works).
"""
from __future__ import annotations

import sys
from pathlib import Path

import yaml

from .artifacts import stage_name


def notebook_parameters(notebook: str, params_file: Path | str = "params.yaml") -> dict:
    """The notebook's ``params.yaml`` section plus ``output_root = "."``."""
    name = stage_name(notebook)
    params = yaml.safe_load(Path(params_file).read_text())
    if name not in params:
        raise KeyError(f"{params_file} has no section {name!r} for {notebook}; sections: {', '.join(params)}")
    return {**params[name], "output_root": "."}


def run(notebook: str, params_file: Path | str = "params.yaml") -> Path:
    import papermill as pm

    out = Path("reports/executed") / Path(notebook).parent.name / Path(notebook).name
    out.parent.mkdir(parents=True, exist_ok=True)
    pm.execute_notebook(notebook, str(out), parameters=notebook_parameters(notebook, params_file),
                        kernel_name="python3", progress_bar=False, log_output=False)
    return out


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m reprolib.pipeline.run_notebook notebooks/<report>/<NN>_<topic>.ipynb")
    run(sys.argv[1])
