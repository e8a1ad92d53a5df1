"""R1 section 7.1 (future work): the NN-policy depth study with more trajectories -- does the
train/test gap shrink? (notebook ``r1/40_cartpole_more_data``).

New datasets (their own seed stream, so they share no trajectory with ``r1/20``'s) of
``n_train + n_test`` trajectories per depth are generated exactly as in ``r1/20`` and the
trajectory-based models are trained and evaluated exactly as in ``r1/30``; the gap (test MSE over
training MSE) is compared with the 100-trajectory Table 2 that ``r1/30`` wrote.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from pydantic import Field, NonNegativeInt, PositiveInt
from typing import Annotated

from ..analysis.prediction_metrics import fit_minmax
from ..models.trajectory import TrajectoryConfig
from ..pipeline.artifacts import TABLES
from ..pipeline.params import notebook_params
from .r1_cartpole_models import ci_caption, n_params_of, summary, train_and_evaluate  # noqa: F401 (ci_caption: the notebook's caption)
from .r1_cartpole_trajectories import class_depth, generate_datasets

DATA_DIR = "data/r1/trajectories_more"
NN_CLASSES = ("nn_d0", "nn_d1", "nn_d3", "nn_d5")
STREAM = 1  # seed stream of these datasets (r1/20 uses 0)


@notebook_params
class CartpoleMoreDataParams:
    seed: NonNegativeInt = 0
    n_train: PositiveInt = 10           # per depth; section 7.1 suggests 1000
    n_test: PositiveInt = 10
    popsize: Annotated[int, Field(ge=2)] = 32
    max_iter: PositiveInt = 40
    n_workers: PositiveInt = 2
    n_seeds: PositiveInt = 1
    trajectory_epochs: PositiveInt = 3
    n_boot: PositiveInt = 2000
    output_root: str = "scratch"        # also where r1/30's Table 2 is read from


def generate_all(params: CartpoleMoreDataParams, save) -> tuple[dict, pd.DataFrame, pd.DataFrame]:
    """Datasets of every NN depth, their table and its timing table; ``save(relative_path, dataset)``
    stores each one. Resumable after an interruption (chunk cache in ``data/.partial/trajectories_more``, see
    :func:`~reprolib.experiments.r1_cartpole_trajectories.generate_datasets`)."""
    return generate_datasets(params, save, NN_CLASSES, DATA_DIR, STREAM)


def depth_table(data: dict, params: CartpoleMoreDataParams, reference: pd.DataFrame) -> pd.DataFrame:
    """Table 2's layout for the larger datasets, with r1/30's Table 2 values (mse_table2) beside them."""
    scalers = {name: fit_minmax(data[name]["train"]["states"]) for name in NN_CLASSES}
    seeds = [params.seed + k for k in range(params.n_seeds)]
    curves = train_and_evaluate(data, scalers, NN_CLASSES, seeds, TrajectoryConfig(epochs=params.trajectory_epochs))
    ref = reference.set_index(["depth", "eval_set"])["mse"]
    rows = []
    for split in ("test", "train"):
        for name in NN_CLASSES:
            d = class_depth(name)
            rows.append({"depth": d, "n_params": n_params_of(name), "eval_set": split, "n_train": params.n_train,
                         **summary(curves[("trajectory", name, split)], params.n_boot, params.seed),
                         "mse_table2": float(ref.loc[(d, split)])})
    return pd.DataFrame(rows)


def gap_metrics(table: pd.DataFrame) -> dict:
    """Test-over-train MSE ratio per depth, with the larger and the 100-trajectory training sets."""
    t = table.set_index(["depth", "eval_set"])
    out = {}
    for d in (0, 1, 3, 5):
        out[f"gap_more_d{d}"] = float(t.loc[(d, "test"), "mse"] / t.loc[(d, "train"), "mse"])
        out[f"gap_100_d{d}"] = float(t.loc[(d, "test"), "mse_table2"] / t.loc[(d, "train"), "mse_table2"])
    out["gap_more_geomean"] = float(np.exp(np.mean([np.log(out[f"gap_more_d{d}"]) for d in (0, 1, 3, 5)])))
    out["gap_100_geomean"] = float(np.exp(np.mean([np.log(out[f"gap_100_d{d}"]) for d in (0, 1, 3, 5)])))
    out["n_train_more"] = float(table["n_train"].iloc[0])
    return out


def reference_table(root: Path | str) -> pd.DataFrame:
    """Table 2 (100 training trajectories) as written by r1/30."""
    return pd.read_csv(Path(root) / TABLES / "r1_table2_depth_cartpole.csv")
