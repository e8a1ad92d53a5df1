"""Notebook parameter validation: unknown names, wrong types, negative counts, unknown choices."""
import math

import pytest

from reprolib.experiments.r1_cartpole_lqr import CartpoleLQRParams
from reprolib.pipeline import ParameterError, validate_params
from reprolib.pipeline.params import notebook_namespace


def ns(**overrides):
    base = dict(seed=0, n_rollouts=3, horizon=10, init_scale=0.1, integrator="rk4", output_root="x")
    base.update(overrides)
    return base


def test_valid_parameters_build_the_config():
    params = validate_params(CartpoleLQRParams, ns(init_scale=1))  # an int is fine for a float
    assert params.n_rollouts == 3 and params.init_scale == 1.0


@pytest.mark.parametrize("overrides, message", [
    (dict(n_rolouts=5), "unknown parameter 'n_rolouts'; allowed parameters: seed, n_rollouts, horizon"),
    (dict(n_rollouts=-3), "parameter 'n_rollouts' = -3: Input should be greater than 0"),
    (dict(seed=-1), "parameter 'seed' = -1: Input should be greater than or equal to 0"),
    (dict(horizon="250"), "parameter 'horizon' = '250': Input should be a valid integer"),
    (dict(horizon=2.5), "parameter 'horizon' = 2.5: Input should be a valid integer"),
    (dict(integrator="verlet"), "parameter 'integrator' = 'verlet': Input should be 'rk4' or 'euler'"),
    (dict(init_scale=-0.1), "parameter 'init_scale' = -0.1: Input should be greater than or equal to 0"),
])
def test_bad_parameters_name_the_problem(overrides, message):
    with pytest.raises(ParameterError) as err:
        validate_params(CartpoleLQRParams, ns(**overrides))
    assert message in str(err.value)


def test_all_problems_are_reported_at_once():
    with pytest.raises(ParameterError) as err:
        validate_params(CartpoleLQRParams, ns(bogus=1, n_rollouts=0))
    assert "'bogus'" in str(err.value) and "'n_rollouts'" in str(err.value)


def test_config_is_frozen():
    params = validate_params(CartpoleLQRParams, ns())
    with pytest.raises(Exception):
        params.seed = 5


def test_notebook_namespace_ignores_modules_functions_and_ipython_names():
    namespace = {"math": math, "sqrt": math.sqrt, "Cls": CartpoleLQRParams, "In": [], "_": 1, "seed": 4}
    assert notebook_namespace(namespace) == {"seed": 4}
