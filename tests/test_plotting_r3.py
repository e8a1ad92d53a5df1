"""R3 figure helpers on synthetic data (Agg backend, no training)."""
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from reprolib.plotting import r3 as plotting


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def make_log(x, y, dt=0.1):
    x, y = np.asarray(x, float), np.asarray(y, float)
    n = len(x)
    return pd.DataFrame({"t_s": (np.arange(n) + 1) * dt, "x_m": x, "y_m": y, "e_m": y,
                         "command_rad": np.zeros(n), "actual_rad": np.zeros(n),
                         "alpha": np.zeros(n), "action_0": np.zeros(n)})


def straight_path(x_end, n=201):
    return SimpleNamespace(points=np.column_stack([np.linspace(0.0, x_end, n), np.zeros(n)]))


# ------------------------------------------------------------------------------ representative_seed

def test_representative_seed_odd_count_takes_median():
    seed, reason = plotting.representative_seed({0: 0.50, 1: 0.95, 2: 0.91})
    assert seed == 2
    assert reason.startswith("seed 2:")
    assert "median" in reason and "3 runs" in reason and "0.91" in reason


def test_representative_seed_even_count_takes_lower_middle():
    seed, reason = plotting.representative_seed({0: 0.9, 1: 0.2, 2: 0.7, 3: 0.8})
    assert seed == 2           # sorted 0.2, 0.7, 0.8, 0.9 -> lower-middle 0.7
    assert "4 runs" in reason and "0.70" in reason


def test_representative_seed_ties_go_to_smaller_seed():
    assert plotting.representative_seed({5: 0.8, 3: 0.8, 9: 0.8})[0] == 3
    assert plotting.representative_seed({7: 0.1, 4: 0.5, 2: 0.5, 1: 0.9})[0] == 2


def test_representative_seed_single_and_empty():
    assert plotting.representative_seed({4: 0.3})[0] == 4
    with pytest.raises(ValueError):
        plotting.representative_seed({})


# ---------------------------------------------------------------------------------- track panel

def track_axes(log, path):
    _, axes = plt.subplots(2, 2)
    plotting.path_following_performance(axes.ravel(), log, path)
    return axes.ravel()[0]


def test_ship_scale_track_panel_zooms_in_km():
    x = np.linspace(0.0, 3000.0, 400)
    log = make_log(x, 150.0 * np.sin(x / 500.0))
    ax = track_axes(log, straight_path(20000.0))
    assert ax.get_xlabel() == "x (km)" and ax.get_ylabel() == "y (km)"
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 < 0.0 and x1 > 3.0          # brackets the track (km)
    assert x1 < 5.0                        # but not the path's far end at 20 km
    assert y0 < -0.15 and y1 > 0.15 and y1 < 1.0
    # a 3.6 km x ~0.4 km window is far from 1:1: no forced equal aspect, and the title says so
    assert ax.get_aspect() == "auto"
    assert "not to scale" in ax.get_title()
    # the full path is still drawn (clipped by the limits), in km
    assert np.isclose(ax.get_lines()[0].get_xdata().max(), 20.0)


def test_car_scale_track_panel_stays_in_metres_and_to_scale():
    phi = np.linspace(0.0, np.pi / 2, 200)
    log = make_log(30.0 * np.sin(phi), 30.0 * (1 - np.cos(phi)))
    ax = track_axes(log, straight_path(500.0))
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
    assert x0 < 0.0 and 30.0 < x1 < 60.0
    assert y0 < 0.0 and 30.0 < y1 < 60.0
    assert ax.get_aspect() == 1.0
    assert "not to scale" not in ax.get_title()


def test_car_straight_track_is_stretched_not_flattened():
    x = np.linspace(0.0, 80.0, 300)
    log = make_log(x, 2.0 * np.exp(-x / 10.0))
    ax = track_axes(log, straight_path(500.0))
    assert ax.get_xlabel() == "x (m)"
    y0, y1 = ax.get_ylim()
    assert y0 < 0.0 and y1 > 2.0 and y1 - y0 < 10.0
    assert "not to scale" in ax.get_title()


def test_performance_figure_note_is_second_suptitle_line():
    log = make_log(np.linspace(0, 50, 100), np.zeros(100))
    fig = plotting.performance_figure(log, straight_path(50.0), "Figure 23", note="seed 2: median plateau of 3 runs (0.91)")
    assert fig._suptitle.get_text() == "Figure 23\nseed 2: median plateau of 3 runs (0.91)"
    fig2 = plotting.performance_figure(log, straight_path(50.0), "Figure 23", "agent")
    assert fig2._suptitle.get_text() == "Figure 23"


# ---------------------------------------------------------------------------- learning progress

def test_learning_progress_figure_colorbar_and_one_line_per_snapshot():
    x = np.linspace(0.0, 60.0, 200)
    logs = {ep: make_log(x, 3.0 * np.exp(-x * (ep + 1) / 200.0) * np.cos(x / 5.0)) for ep in (0, 100, 200, 300)}
    fig = plotting.learning_progress_figure(logs, straight_path(100.0), "Figure 22")
    ax_xy, ax_e = fig.axes[0], fig.axes[1]
    assert len(ax_xy.get_lines()) == len(logs) + 1                 # snapshots + path
    assert ax_xy.get_lines()[0].get_linestyle() == "--"
    assert len(ax_xy.get_legend().get_texts()) == 1                # no per-snapshot legend
    colorbars = [ax for ax in fig.axes if ax.get_ylabel() == "episodes trained"]
    assert len(colorbars) == 1
    colors = {tuple(line.get_color()) for line in ax_xy.get_lines()[1:]}
    assert len(colors) == len(logs)                                # one colour per snapshot
    assert ax_xy.get_aspect() == "auto" and "stretched" in ax_xy.get_ylabel()
    y0, y1 = ax_xy.get_ylim()
    assert -6.0 < y0 < -2.0 and 3.0 < y1 < 6.0                      # from the data, not from the x range
    assert ax_e.get_xlabel() == "time (s)" and "(m)" in ax_e.get_ylabel()
    assert len(ax_e.get_lines()) >= len(logs)


# ------------------------------------------------------------------------------ training curves

def test_training_curves_dotted_for_collapsed_seeds():
    rng = np.random.default_rng(0)
    per_seed = [np.clip(np.linspace(0, 1, 300) + 0.05 * rng.standard_normal(300), 0, 1) for _ in range(3)]
    _, ax = plt.subplots()
    plotting.training_curves(ax, [("car", per_seed, "tab:blue", [False, True, False]),
                                  ("ship", per_seed[:2], "tab:red")])
    styles = [line.get_linestyle() for line in ax.get_lines()]
    assert styles.count(":") == 1
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[0] == "car: mean of 3 seeds (thin: each seed; dotted: collapsed)"
    assert labels[1] == "ship: mean of 2 seeds (thin: each seed)"


def test_training_curves_three_tuples_and_single_seed():
    _, ax = plt.subplots()
    plotting.training_curves(ax, [("car", [np.linspace(0, 1, 100)], "tab:blue")])
    assert len(ax.get_lines()) == 1 and ax.get_lines()[0].get_linestyle() == "-"
    assert ax.get_legend().get_texts()[0].get_text() == "car (1 seed)"
    with pytest.raises(ValueError):
        plotting.training_curves(ax, [("car", [np.zeros(10)] * 2, "tab:blue", [True])])
