"""Figure helpers of R3 (A3C training curves, path-following performance): clean matplotlib with
labelled axes and units."""
from __future__ import annotations

import numpy as np
import pandas as pd

from reprolib.experiments.r3_path_following import moving_average


def training_curves(ax, curves, window: int = 50, title: str = ""):
    """Scaled episode reward against episode: ``curves`` is ``[(label, [scaled_reward per seed], color)]``;
    the moving average (``window`` episodes) per seed, thin, and the mean over seeds, thick."""
    for label, per_seed, color in curves:
        n = min(len(v) for v in per_seed)
        smooth = np.stack([moving_average(np.asarray(v)[:n], window) for v in per_seed])
        episodes = np.arange(1, n + 1)
        if len(per_seed) > 1:
            for row in smooth:
                ax.plot(episodes, row, color=color, lw=0.6, alpha=0.35)
        ax.plot(episodes, smooth.mean(axis=0), color=color, lw=2,
                label=f"{label} ({len(per_seed)} seed{'s' if len(per_seed) > 1 else ''})")
    ax.set_xlabel("episode")
    ax.set_ylabel(f"scaled episode reward ({window}-episode moving average)")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    if title:
        ax.set_title(title)
    return ax


def path_following_performance(axes, log: pd.DataFrame, path, label: str = "", length_unit: str = "m"):
    """R3's performance plots on four axes: the path and the vehicle's track, cross-track error,
    commanded and actual steering (deg), heading error (deg), against time (s)."""
    ax_path, ax_e, ax_steer, ax_alpha = axes
    ax_path.plot(path.points[:, 0], path.points[:, 1], color="0.5", lw=1.5, ls="--", label="path")
    ax_path.plot(log.x_m, log.y_m, lw=1.5, label=label or "vehicle")
    ax_path.plot(log.x_m.iloc[0], log.y_m.iloc[0], "o", color="tab:green", label="start")
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel(f"x ({length_unit})")
    ax_path.set_ylabel(f"y ({length_unit})")
    ax_path.legend(fontsize=8)
    t = log.t_s
    ax_e.plot(t, log.e_m, lw=1.2, label=label or None)
    ax_e.axhline(0, color="0.6", lw=0.8)
    ax_e.set_ylabel(f"cross-track error e ({length_unit})")
    ax_steer.plot(t, np.degrees(log.command_rad), lw=0.8, alpha=0.7, label=f"{label} commanded".strip())
    ax_steer.plot(t, np.degrees(log.actual_rad), lw=1.5, label=f"{label} actual".strip())
    ax_steer.set_ylabel("steering / rudder (deg)")
    ax_steer.legend(fontsize=8)
    ax_alpha.plot(t, np.degrees(log.alpha), lw=1.2)
    ax_alpha.axhline(0, color="0.6", lw=0.8)
    ax_alpha.set_ylabel("heading error alpha (deg)")
    for ax in (ax_e, ax_steer, ax_alpha):
        ax.set_xlabel("time (s)")
        ax.grid(alpha=0.3)
    return axes


def performance_figure(log: pd.DataFrame, path, title: str, label: str = ""):
    """A 2 x 2 figure of :func:`path_following_performance`."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    path_following_performance(axes.ravel(), log, path, label)
    fig.suptitle(title)
    fig.tight_layout()
    return fig
