"""Learned dynamics models of R1: the one-step model and the trajectory-based model, with scalers."""
from .normalize import MinMaxScaler, Standardizer, make_scaler, scaler_from_dict
from .one_step import (
    MLP, OneStepConfig, OneStepModel, TrainingDiverged, check_dataset, rollout_closed_loop, rollout_open_loop,
    train_one_step,
)
from .trajectory import (
    TrajectoryConfig, TrajectoryModel, predict, predict_ensemble, train_ensemble, train_trajectory,
)

__all__ = [
    "MLP", "MinMaxScaler", "OneStepConfig", "OneStepModel", "Standardizer", "TrainingDiverged",
    "TrajectoryConfig", "TrajectoryModel", "check_dataset", "make_scaler", "predict", "predict_ensemble",
    "rollout_closed_loop", "rollout_open_loop", "scaler_from_dict", "train_ensemble", "train_one_step",
    "train_trajectory",
]
