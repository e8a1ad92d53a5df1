"""Figure helpers of R1 (cartpole poles and zeros, state trajectories, MSE curves): clean matplotlib with
labelled axes and units."""
from __future__ import annotations

import numpy as np
import pandas as pd

ZERO_MARKERS = {"u->x": ("o", "tab:blue"), "u->theta": ("s", "tab:green")}


def pole_zero_map(ax, table: pd.DataFrame, system: str, title: str, zoom: float = 0.1):
    """Poles (x) and per-channel zeros (o, s) of one system from a pole/zero table, with the unit
    circle, and an inset magnifying ``1 +- zoom`` where a sampled system's poles crowd."""
    _pole_zero_points(ax, table, system)
    ax.set_aspect("equal")
    ax.set_xlabel("real axis")
    ax.set_ylabel("imaginary axis")
    ax.set_title(title)
    ax.legend(loc="lower left", fontsize=8)
    inset = ax.inset_axes([0.55, 0.55, 0.42, 0.42])
    _pole_zero_points(inset, table, system)
    inset.set_xlim(1 - zoom, 1 + zoom)
    inset.set_ylim(-zoom, zoom)
    inset.set_aspect("equal")
    inset.tick_params(labelsize=7)
    inset.set_title("zoom on z = 1", fontsize=8)
    return ax


def _pole_zero_points(ax, table: pd.DataFrame, system: str):
    phi = np.linspace(0, 2 * np.pi, 400)
    ax.plot(np.cos(phi), np.sin(phi), color="0.6", lw=1, ls="--", label="unit circle")
    rows = table[table.system == system]
    poles = rows[rows.type == "pole"]
    ax.scatter(poles.real, poles.imag, marker="x", s=80, color="tab:red", zorder=3, label="poles")
    for channel, (marker, color) in ZERO_MARKERS.items():
        zeros = rows[(rows.type == "zero") & (rows.channel == channel)]
        ax.scatter(zeros.real, zeros.imag, marker=marker, s=70, facecolors="none", edgecolors=color,
                   zorder=3, label=f"zeros {channel}")
    ax.axhline(0, color="0.85", lw=0.8, zorder=0)
    ax.axvline(0, color="0.85", lw=0.8, zorder=0)


def cartpole_states(axes, t_s, states, forces=None):
    """Two panels: position and angle (top), velocities (bottom); optional force on a twin axis."""
    top, bottom = axes
    top.plot(t_s, states[:, 0], label="cart position x (m)")
    top.plot(t_s, states[:, 2], label="pole angle theta (rad)")
    bottom.plot(t_s, states[:, 1], label="cart velocity (m/s)")
    bottom.plot(t_s, states[:, 3], label="pole angular velocity (rad/s)")
    if forces is not None:
        twin = bottom.twinx()
        twin.plot(t_s[:-1], forces, color="0.5", lw=0.8, ls=":", label="force u (N)")
        twin.set_ylabel("force u (N)")
        twin.legend(loc="lower right", fontsize=8)
    for ax in axes:
        ax.axhline(0, color="0.8", lw=0.8)
        ax.legend(loc="upper right", fontsize=8)
        ax.grid(alpha=0.3)
    top.set_ylabel("position (m), angle (rad)")
    bottom.set_ylabel("velocity (m/s, rad/s)")
    bottom.set_xlabel("time (s)")
    return axes


CLASS_COLORS = {"lqr": "tab:red", "nn_d0": "tab:blue", "nn_d1": "tab:orange", "nn_d3": "tab:green",
                "nn_d5": "tab:purple", "one_step": "tab:gray", "pid": "tab:red", "pid_cos_q": "tab:pink",
                "nn5_d1": "tab:brown"}


def class_color(name: str) -> str:
    """A fixed colour per policy class / model, so every R1 figure uses the same legend colours."""
    return CLASS_COLORS.get(name, "black")


def time_axis(n_states: int, tau: float) -> np.ndarray:
    """Times (s) of states s_0..s_{n-1} sampled every ``tau`` s."""
    return np.arange(n_states) * tau


MSE_YLABEL = "MSE_t, min-max normalised states (eq. 21, no unit)"
STEP_XLABEL = "time step t (steps of tau = 0.02 s; t = 250 is 5 s)"
REACHER_STEP_XLABEL = "time step t (control steps of 0.04 s; t = 250 is 10 s)"


def mse_curves(ax, entries, baselines=(), title: str = "", log: bool = True, band_label: str | None = None,
               ylabel: bool = True, legend: dict | None = None, xlabel: str = STEP_XLABEL):
    """Per-step MSE curves with their bands and all-zeros baselines (R1 Figures 8-11).

    ``entries``: ``(label, mse_t, (low, high) or None, color, linestyle)``; ``baselines``:
    ``(label, baseline_t, color)``, drawn as thin plain lines. Steps are t = 1..T. ``band_label`` names
    what the shading spans (a grey legend patch); ``legend``: keyword arguments of ``ax.legend``.
    """
    from matplotlib.patches import Patch

    for label, mse_t, band, color, style in entries:
        t = np.arange(1, len(mse_t) + 1)
        ax.plot(t, mse_t, color=color, ls=style, marker="o", markevery=max(1, len(t) // 10), ms=3, label=label)
        if band is not None:
            ax.fill_between(t, band[0], band[1], color=color, alpha=0.18, lw=0)
    for label, base_t, color in baselines:
        ax.plot(np.arange(1, len(base_t) + 1), base_t, color=color, lw=0.9, alpha=0.8, label=label)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    if ylabel:
        ax.set_ylabel(MSE_YLABEL)
    ax.set_title(title)
    ax.grid(alpha=0.3, which="major")
    handles, labels = ax.get_legend_handles_labels()
    if band_label and any(e[2] is not None for e in entries):
        handles.append(Patch(color="0.5", alpha=0.3, lw=0))
        labels.append(band_label)
    ax.legend(handles, labels, **{"fontsize": 7, "ncol": 2, **(legend or {})})
    return ax


def mse_small_multiples(axes, panels, band_label: str | None = None, legend: dict | None = None,
                        xlabel: str = STEP_XLABEL):
    """One :func:`mse_curves` panel per model on a shared log y axis (R1 Figure 11): ``panels`` is a list
    of ``(title, entries, baselines)``; the y label sits on the first panel only, each panel has its own
    one-column legend (``legend``: more ``ax.legend`` keywords). ``axes`` come from ``plt.subplots(..., sharey=True)``."""
    axes = np.ravel(axes)
    if len(axes) != len(panels):
        raise ValueError(f"{len(panels)} panels for {len(axes)} axes")
    for k, (ax, (title, entries, baselines)) in enumerate(zip(axes, panels)):
        mse_curves(ax, entries, baselines, title, band_label=band_label, ylabel=k == 0, legend={"ncol": 1, **(legend or {})},
                   xlabel=xlabel)
    return axes


REACHER_DT = 0.04   # s per reacher control step


def reacher_distance_curves(ax, datasets: dict, split: str = "train"):
    """Median distance fingertip-goal (m) over the trajectories of each class against time, with the
    band between the 17th and 83rd percentiles over trajectories (the 66 % band of R1's figures)."""
    for name, splits in datasets.items():
        distance = np.linalg.norm(splits[split]["states"][:, :, -3:], axis=-1)
        t = time_axis(distance.shape[1], REACHER_DT)
        lo, mid, hi = np.percentile(distance, [17, 50, 83], axis=0)
        color = class_color(name)
        ax.plot(t, mid, color=color, label=name)
        ax.fill_between(t, lo, hi, color=color, alpha=0.15, lw=0)
    ax.set(xlabel="time (s)", ylabel="distance fingertip - goal (m)")
    ax.legend(fontsize=8)
    return ax


def reacher_joint_speeds(ax, datasets: dict, split: str = "train"):
    """Median |q_dot| (rad/s, log scale) per joint at the end of the stored horizon, one group of bars
    per class: shows which joints have come to rest."""
    names = list(datasets)
    width = 0.8 / len(names)
    for k, name in enumerate(names):
        speed = np.median(np.abs(datasets[name][split]["states"][:, -1, 13:18]), axis=0)
        ax.bar(np.arange(5) + k * width, np.maximum(speed, 1e-12), width, color=class_color(name), label=name)
    ax.set_yscale("log")
    ax.set_xticks(np.arange(5) + 0.4 - width / 2,
                  ["shoulder pan", "shoulder lift", "upper-arm roll", "elbow flex", "forearm roll"], fontsize=8)
    ax.set(ylabel="median |q_dot| at t = 10 s (rad/s)")
    ax.legend(fontsize=8)
    return ax
