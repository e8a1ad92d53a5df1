"""The seed a one-seed figure shows (:func:`reprolib.plotting.seeds.representative_seed`), shared by R2 and R3."""
import math

import pytest

from reprolib.plotting import r3
from reprolib.plotting.seeds import representative_seed


def test_metric_and_unit_name_the_statistic_in_the_reason():
    seed, reason = representative_seed({0: 0.52, 1: 0.31, 2: 0.47}, "closed-loop ADE", " m", ".3g")
    assert seed == 2
    assert reason == "seed 2: median closed-loop ADE of 3 runs (0.47 m)"


def test_a_diverged_run_is_a_candidate_and_sorts_last():
    # inf (a closed loop that left every bound) is a real result, so it counts; it is the largest value
    seed, reason = representative_seed({0: math.inf, 1: 0.2, 2: 0.4}, "closed-loop ADE")
    assert seed == 2 and "3 runs" in reason
    assert representative_seed({0: math.inf, 1: math.inf, 2: 0.4})[0] == 0


def test_nan_runs_are_not_candidates_and_are_counted_in_the_reason():
    seed, reason = representative_seed({0: float("nan"), 1: 0.7, 2: 0.9, 3: 0.8}, "closed-loop ADE")
    assert seed == 3
    assert reason.endswith("(0.80, 1 without a closed-loop ADE)")


def test_all_nan_names_the_metric():
    with pytest.raises(ValueError, match="closed-loop ADE"):
        representative_seed({0: float("nan")}, "closed-loop ADE")


def test_r3_keeps_its_plateau_reason():
    # the R3 notebooks call it as reprolib.plotting.r3.representative_seed with the default metric
    assert r3.representative_seed is representative_seed
    assert representative_seed({0: 0.50, 1: 0.95, 2: 0.91}) == (2, "seed 2: median plateau of 3 runs (0.91)")
