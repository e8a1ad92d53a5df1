"""R1 reacher stages (notebooks r1/60 and r1/65): class names, seeds, the partial-dataset cache, the
limit and closed-loop helpers. (The notebooks themselves run with quick parameters in test_quick_pipeline.)"""
import dataclasses

import numpy as np
import pytest

from reprolib.envs.reacher import JOINT_LOWER, JOINT_UPPER
from reprolib.experiments import r1_reacher_models as models
from reprolib.experiments import r1_reacher_trajectories as trajectories
from reprolib.pipeline import ParameterError, validate_params


def test_class_names():
    assert trajectories.class_spec("pid") == ("pid", -1)
    assert trajectories.class_spec("nn5_d1") == ("nn5", 1)
    assert [trajectories.class_spec(n)[1] for n in ("nn_d0", "nn_d1", "nn_d3", "nn_d5")] == [0, 1, 3, 5]
    with pytest.raises(ValueError, match="unknown reacher class 'nn_d2'; allowed: pid, nn_d0"):
        trajectories.class_spec("nn_d2")


def test_dataset_seeds_differ_by_class_and_split():
    seeds = {trajectories.class_seed(0, n, s) for n in trajectories.CLASSES for s in trajectories.SPLITS}
    assert len(seeds) == 2 * len(trajectories.CLASSES)
    assert trajectories.class_seed(0, "pid", "train") == trajectories.class_seed(0, "pid", "train")


def test_bad_parameters_are_refused():
    with pytest.raises(ParameterError, match="n_train"):
        validate_params(trajectories.ReacherTrajectoriesParams, {"n_train": -1})
    with pytest.raises(ParameterError, match="depth"):
        validate_params(trajectories.ReacherTrajectoriesParams, {"depth": 2})


def test_finished_datasets_are_reused_from_the_partial_folder(tmp_path):
    params = trajectories.ReacherTrajectoriesParams(n_train=2, n_test=2, output_root=str(tmp_path))
    first, record = trajectories.generate(params, "pid", "train")
    path = trajectories.partial_file(params, "pid", "train")
    assert path.exists() and path.with_suffix(".json").exists()
    again, record_again = trajectories.generate(params, "pid", "train")
    np.testing.assert_array_equal(first["states"], again["states"])
    assert record == record_again
    other = dataclasses.replace(params, seed=1)
    assert trajectories.partial_file(other, "pid", "train") != path


def test_resting_on_limit():
    q = np.zeros((2, 5))
    q[0, 3] = JOINT_UPPER[3]          # elbow at its upper limit (0 rad)
    q[1] = (JOINT_LOWER[:4].tolist() + [0.0])
    q[1, :4] += 0.5
    on = trajectories.resting_on_limit(q)
    assert on[0].tolist() == [False, False, False, True, False] and not on[1].any()


def test_closed_loop_policy_needs_an_nn_class():
    theta = np.zeros((2, 15))
    with pytest.raises(ValueError, match="closed loop needs an NN class"):
        models.nn_closed_loop_policy({"policy": "pid", "depth": -1, "theta": theta})
    nn = {"policy": "nn", "depth": 0, "theta": np.full((2, 116), 0.1)}
    actions = models.nn_closed_loop_policy(nn)(np.ones((2, 21)))
    assert actions.shape == (2, 5) and np.all(actions == actions[:, :1]) and np.abs(actions).max() <= 1
