"""R1 figure helpers on synthetic curves (Agg backend, no training)."""
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import pytest

from reprolib.plotting import r1 as plotting


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def curve(level, T=250):
    return np.full(T, float(level))


def test_mse_curves_names_the_band_in_the_legend_and_labels_the_axes():
    _, ax = plt.subplots()
    entries = [("LQR test", curve(1.0), (curve(0.5), curve(2.0)), "tab:red", "-")]
    plotting.mse_curves(ax, entries, [("zeros baseline", curve(3.0), "tab:red")], "t",
                        band_label="band: min-max over the seeds", legend={"title": "line: mean over 3 model seeds"})
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert texts == ["LQR test", "zeros baseline", "band: min-max over the seeds"]
    assert ax.get_legend().get_title().get_text() == "line: mean over 3 model seeds"
    assert ax.get_yscale() == "log" and "eq. 21" in ax.get_ylabel() and "0.02 s" in ax.get_xlabel()
    assert len(ax.collections) == 1  # one band
    _, ax2 = plt.subplots()
    plotting.mse_curves(ax2, [("one seed", curve(1.0), None, "k", "-")], band_label="band: min-max over the seeds")
    assert [t.get_text() for t in ax2.get_legend().get_texts()] == ["one seed"]  # no band, no band entry


def test_small_multiples_one_panel_per_model_on_a_shared_log_axis():
    _, axes = plt.subplots(1, 3, sharey=True)
    panels = [(name, [("normal theta input", curve(k + 1), (curve(k + 0.5), curve(k + 2)), "C0", "-"),
                      ("theta zeroed", curve(k + 2), (curve(k + 1.5), curve(k + 3)), "C0", "--")],
               [("all-zeros prediction", curve(10), "0.35")]) for k, name in enumerate(("LQR", "NN d0", "NN d5"))]
    plotting.mse_small_multiples(axes, panels, band_label="band: min-max over the seeds", legend={"title": "line: mean"})
    assert [ax.get_title() for ax in axes] == ["LQR", "NN d0", "NN d5"]
    assert all(ax.get_yscale() == "log" for ax in axes)
    assert axes[0].get_shared_y_axes().joined(axes[0], axes[2])
    assert axes[0].get_ylabel() and not axes[1].get_ylabel() and not axes[2].get_ylabel()
    for ax in axes:
        assert [l.get_linestyle() for l in ax.get_lines()] == ["-", "--", "-"]
        assert len(ax.collections) == 2 and ax.get_legend().get_title().get_text() == "line: mean"
    with pytest.raises(ValueError, match="3 panels for 2 axes"):
        plotting.mse_small_multiples(axes[:2], panels)
