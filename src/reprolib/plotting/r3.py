"""Figure helpers of R3 (A3C training curves, path-following performance, learning progress): clean
matplotlib with labelled axes and units."""
from __future__ import annotations

import numpy as np
import pandas as pd

from reprolib.experiments.r3_path_following import moving_average
from reprolib.plotting.seeds import representative_seed  # noqa: F401  (re-exported: the R3 notebooks call it here)

KM_ABOVE_M = 2000.0        # a track extent (m) above which track panels are drawn in km
MARGIN_SHARE = 0.10        # margin of a zoomed track window: this share of the axis' span ...
MARGIN_MIN_SHARE = 0.02    # ... at least this share of the track's extent ...
MARGIN_MIN = 1.0           # ... and at least this (in the data's unit, m)
MAX_EQUAL_RATIO = 4.0      # equal aspect only for windows between 1:4 and 4:1


def training_curves(ax, curves, window: int = 50, title: str = ""):
    """Scaled episode reward against episode: ``curves`` is ``[(label, [scaled_reward per seed], color)]``
    or ``[(label, [scaled_reward per seed], color, [collapsed per seed])]``. Every line is the ``window``-
    episode moving average: thin per seed (dotted for a seed flagged True, a collapsed run) and thick their
    mean over seeds; the legend says which."""
    for entry in curves:
        if len(entry) == 3:
            (label, per_seed, color), flags = entry, None
        elif len(entry) == 4:
            label, per_seed, color, flags = entry
        else:
            raise ValueError(f"a curve is (label, per_seed, color[, flags]), got {len(entry)} elements")
        flags = [False] * len(per_seed) if flags is None else [bool(f) for f in flags]
        if len(flags) != len(per_seed):
            raise ValueError(f"{label}: {len(flags)} flags for {len(per_seed)} seeds")
        n = min(len(v) for v in per_seed)
        smooth = np.stack([moving_average(np.asarray(v)[:n], window) for v in per_seed])
        episodes = np.arange(1, n + 1)
        n_seeds, collapsed = len(per_seed), any(flags)
        if n_seeds > 1:
            for row, flag in zip(smooth, flags):
                if flag:
                    ax.plot(episodes, row, color=color, lw=0.9, alpha=0.6, ls=":")
                else:
                    ax.plot(episodes, row, color=color, lw=0.6, alpha=0.35)
            notes = "thin: each seed" + ("; dotted: collapsed" if collapsed else "")
            legend = f"{label}: mean of {n_seeds} seeds ({notes})"
        else:
            legend = f"{label} (1 seed{'; dotted: collapsed' if collapsed else ''})"
        ax.plot(episodes, smooth.mean(axis=0), color=color, lw=2, ls=":" if n_seeds == 1 and collapsed else "-",
                label=legend)
    ax.set_xlabel("episode")
    ax.set_ylabel(f"scaled episode reward ({window}-episode moving average)")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    if title:
        ax.set_title(title)
    return ax


def _span(v) -> tuple[float, float]:
    v = np.asarray(v, dtype=float)
    return float(np.nanmin(v)), float(np.nanmax(v))


def _track_scale(xs, ys, length_unit: str) -> tuple[float, str]:
    """Divisor and unit of a track panel: km where the data are in m and the track's extent (largest
    of its x and y spans) exceeds :data:`KM_ABOVE_M`, else the data's own unit."""
    (x0, x1), (y0, y1) = _span(xs), _span(ys)
    if length_unit == "m" and max(x1 - x0, y1 - y0) > KM_ABOVE_M:
        return 1000.0, "km"
    return 1.0, length_unit


def _window(xs, ys) -> tuple[tuple[float, float], tuple[float, float]]:
    """x and y limits around a track (data units): its bounding box plus a margin per axis of
    :data:`MARGIN_SHARE` of that axis' span, at least :data:`MARGIN_MIN_SHARE` of the track's extent and
    :data:`MARGIN_MIN`."""
    (x0, x1), (y0, y1) = _span(xs), _span(ys)
    extent = max(x1 - x0, y1 - y0)
    floor = max(MARGIN_MIN_SHARE * extent, MARGIN_MIN)
    mx, my = max(MARGIN_SHARE * (x1 - x0), floor), max(MARGIN_SHARE * (y1 - y0), floor)
    return (x0 - mx, x1 + mx), (y0 - my, y1 + my)


def _with_path_reference(xs, ys, path_points) -> tuple[np.ndarray, np.ndarray]:
    """The track's points and, for each, the nearest path point: a window around both shows the track
    and the stretch of path it refers to (not the whole path, which may be kilometres long)."""
    xs, ys = np.asarray(xs, dtype=float), np.asarray(ys, dtype=float)
    pts = np.asarray(path_points, dtype=float)
    step = max(1, len(xs) // 500)                       # enough points to trace the track's reference
    track = np.stack([xs[::step], ys[::step]], axis=1)
    nearest = pts[np.argmin(((track[:, None, :] - pts[None, :, :]) ** 2).sum(-1), axis=1)]
    return np.concatenate([xs, nearest[:, 0]]), np.concatenate([ys, nearest[:, 1]])


def path_following_performance(axes, log: pd.DataFrame, path, label: str = "", length_unit: str = "m"):
    """R3's performance plots on four axes: the path and the vehicle's track, cross-track error,
    commanded and actual steering (deg), heading error (deg), against time (s).

    ``length_unit`` is the unit of the data (``log``'s x, y, e and ``path.points``). The track panel is
    zoomed to the vehicle's track and the stretch of path nearest to it (plus a margin), not to the whole
    path (drawn in full, clipped by the limits); with data in m and a track extent above 2000 m it is drawn in km. It keeps equal aspect only
    where the window's aspect ratio lies between 1:4 and 4:1; otherwise its title says "(axes not to scale)"."""
    ax_path, ax_e, ax_steer, ax_alpha = axes
    div, unit = _track_scale(log.x_m, log.y_m, length_unit)
    pts = np.asarray(path.points, dtype=float)
    x, y = log.x_m.to_numpy(dtype=float) / div, log.y_m.to_numpy(dtype=float) / div
    ax_path.plot(pts[:, 0] / div, pts[:, 1] / div, color="0.5", lw=1.5, ls="--", label="path")
    ax_path.plot(x, y, lw=1.5, label=label or "vehicle")
    ax_path.plot(x[0], y[0], "o", color="tab:green", label="start")
    (xlo, xhi), (ylo, yhi) = np.divide(_window(*_with_path_reference(log.x_m, log.y_m, pts)), div)
    ax_path.set_xlim(xlo, xhi)
    ax_path.set_ylim(ylo, yhi)
    ratio = (xhi - xlo) / (yhi - ylo)
    if 1.0 / MAX_EQUAL_RATIO <= ratio <= MAX_EQUAL_RATIO:
        ax_path.set_aspect("equal", adjustable="box")
        ax_path.set_title("track", fontsize=10)
    else:
        ax_path.set_aspect("auto")
        ax_path.set_title("track (axes not to scale)", fontsize=10)
    ax_path.set_xlabel(f"x ({unit})")
    ax_path.set_ylabel(f"y ({unit})")
    ax_path.grid(alpha=0.3)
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


def performance_figure(log: pd.DataFrame, path, title: str, label: str = "", note: str = "",
                       length_unit: str = "m"):
    """A 2 x 2 figure of :func:`path_following_performance`; ``note`` (e.g. the reason of
    :func:`representative_seed`) is a second line of the suptitle."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    path_following_performance(axes.ravel(), log, path, label, length_unit=length_unit)
    fig.suptitle(f"{title}\n{note}" if note else title)
    fig.tight_layout()
    return fig


def learning_progress_figure(logs: dict[int, pd.DataFrame], path, title: str):
    """Tracks of actor snapshots (``logs``: episodes trained -> :func:`performance` log), one colour per
    snapshot from viridis by its episode count (colorbar "episodes trained"). Top: x-y tracks with the
    path dashed grey, zoomed to the tracks and not to scale (y stretched so lateral deviations show);
    bottom: cross-track error e (m) against time (s). Returns the figure."""
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors

    if not logs:
        raise ValueError("learning_progress_figure needs at least one snapshot log")
    episodes = sorted(logs)
    all_x = np.concatenate([logs[k].x_m.to_numpy(dtype=float) for k in episodes])
    all_y = np.concatenate([logs[k].y_m.to_numpy(dtype=float) for k in episodes])
    div, unit = _track_scale(all_x, all_y, "m")
    lo, hi = episodes[0], episodes[-1]
    norm = colors.Normalize(vmin=lo, vmax=hi if hi > lo else lo + 1)
    cmap = plt.get_cmap("viridis")

    fig, (ax_xy, ax_e) = plt.subplots(2, 1, figsize=(10, 7.5), layout="constrained")
    pts = np.asarray(path.points, dtype=float)
    ax_xy.plot(pts[:, 0] / div, pts[:, 1] / div, color="0.5", lw=1.5, ls="--", label="path")
    for k in episodes:
        log, color = logs[k], cmap(norm(k))
        ax_xy.plot(log.x_m.to_numpy(dtype=float) / div, log.y_m.to_numpy(dtype=float) / div, color=color, lw=1.3)
        ax_e.plot(log.t_s, log.e_m, color=color, lw=1.3)
    (xlo, xhi), (ylo, yhi) = np.divide(_window(*_with_path_reference(all_x, all_y, pts)), div)
    ax_xy.set_xlim(xlo, xhi)
    ax_xy.set_ylim(ylo, yhi)
    ax_xy.set_aspect("auto")
    ax_xy.set_xlabel(f"x ({unit})")
    ax_xy.set_ylabel(f"y ({unit}, stretched)")
    ax_xy.set_title("tracks from the fixed start (axes not to scale)", fontsize=10)
    ax_xy.legend(fontsize=8, loc="best")
    ax_e.axhline(0, color="0.6", lw=0.8)
    ax_e.set_xlabel("time (s)")
    ax_e.set_ylabel("cross-track error e (m)")
    for ax in (ax_xy, ax_e):
        ax.grid(alpha=0.3)
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    cbar = fig.colorbar(sm, ax=[ax_xy, ax_e], label="episodes trained")
    if len(episodes) <= 12:
        cbar.set_ticks(episodes)
    fig.suptitle(title)
    return fig
