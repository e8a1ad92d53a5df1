"""Run one notebook stage: ``python -m reprolib.pipeline.run_notebook notebooks/r1/10_cartpole_lqr.ipynb [stage]``.

The notebook runs under papermill with its ``params.yaml`` section and ``output_root = "."``; the
section is the stage name, by default the notebook's (:func:`reprolib.pipeline.artifacts.stage_name`).
A second stage of the same notebook (a declared variant, ``r3_20_car_from_scratch_lr1e4``) names
itself: its name is the notebook's plus a suffix, and its section sets the parameter that selects the
variant. The executed copy goes to ``reports/executed/<report>/<stage>.ipynb`` (not tracked). Values go in as YAML types, lists included, so no
parameter needs a string encoding (``dvc exp run -S section.key=[1,2]`` works).
"""
from __future__ import annotations

import sys
from pathlib import Path

import yaml

from .artifacts import stage_name


def notebook_parameters(notebook: str, params_file: Path | str = "params.yaml", stage: str | None = None) -> dict:
    """The ``params.yaml`` section of ``stage`` (default: the notebook's own) plus ``output_root = "."``."""
    name = stage_name(notebook) if stage is None else stage
    if not name.startswith(stage_name(notebook)):
        raise ValueError(f"stage {name!r} does not belong to {notebook}: its name must start with {stage_name(notebook)!r}")
    params = yaml.safe_load(Path(params_file).read_text())
    if name not in params:
        raise KeyError(f"{params_file} has no section {name!r} for {notebook}; sections: {', '.join(params)}")
    return {**params[name], "output_root": "."}


def run(notebook: str, params_file: Path | str = "params.yaml", stage: str | None = None) -> Path:
    import papermill as pm

    parameters = notebook_parameters(notebook, params_file, stage)
    out = Path("reports/executed") / Path(notebook).parent.name / f"{stage or Path(notebook).stem}.ipynb"
    out.parent.mkdir(parents=True, exist_ok=True)
    pm.execute_notebook(notebook, str(out), parameters=parameters,
                        kernel_name="python3", progress_bar=False, log_output=False)
    return out


if __name__ == "__main__":
    if len(sys.argv) not in (2, 3):
        sys.exit("usage: python -m reprolib.pipeline.run_notebook notebooks/<report>/<NN>_<topic>.ipynb [stage]")
    run(sys.argv[1], stage=sys.argv[2] if len(sys.argv) == 3 else None)
