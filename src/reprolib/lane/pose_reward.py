"""The six rewards of report R2 section 4.3 for a pose generator that replays a recorded run.

A pose generator (:mod:`reprolib.lane.pose_env`) predicts a robot's poses ``x_pred`` step by step; each
term compares them with the recorded ground truth ``x_sim`` of the same robot and step. Every function
here is pure and vectorised: arrays of any leading shape in, arrays of that shape out (float64).

Units
-----
Positions in m, headings in rad (CCW from +x), *normalised* headings ``(theta + pi) / (2 pi)`` in
``[0, 1)`` (Table 2.1's theta range 2 pi, :data:`THETA_SPAN`). ``||.||`` is the Euclidean norm of the
position ``(x, y)`` only (**choice**: R2 writes ``||x_pred - x_sim||`` for a pose ``[x, y, theta]`` but
compares it with half a lane width, a length; the heading has terms 3 and 6 of its own).

The terms (R2 eqs. 4.1-4.6; :data:`TERMS` is their order)
--------------------------------------------------------
1. ``lane``: ``+1`` if ``||x_pred - x_sim|| < w / 2`` else ``-1`` (``w`` the lane width, 0.2 m).
2. ``deviation``: ``exp(-lambda_deviation ||x_pred - x_sim||)``.
3. ``heading``: ``1`` if ``cos(theta_pred - tangent) > cos(heading_threshold_deg)`` else ``0``, with
   ``tangent`` the track's direction of travel at the predicted position (R2's text: "the cosine of the
   angle between the predicted heading and the curve's tangent"; its eq. 4.3 writes
   ``cos(x_pred, x_sim)``, we follow the text).
4. ``smoothness``: ``exp(-lambda_smoothness mean_i ||dx_pred,i - dx_sim,i||)`` over the last
   :data:`WINDOW` = 5 steps ``i``, ``dx_i`` the per-step displacement ``(x_i - x_{i-1}, y_i - y_{i-1})``
   (m). R2's eq. 4.4 sums ``i = 0..5`` (six terms) over 5; we read five steps, as its text says.
5. ``length``: ``1 - exp(-lambda_length episode_length / total_length)`` (episode_length = steps done
   so far in the episode, total_length = the episode's truncation length).
6. ``theta``: ``exp(-mean_i min(|e_i|, 1 - |e_i|))`` over the last 5 steps, ``e_i`` the difference of the
   *normalised* headings (so ``min`` picks the shorter way round the circle; R2's eq. 4.6 writes
   ``|e_i - 1|``, which is that for ``e_i >= 0`` only). No lambda (R2 gives none): the term lies in
   ``[exp(-0.5), 1] = [0.607, 1]``.

The step reward is the mean of the six (R2: "the average of these individual rewards"), in
``[-1/6, 1]``; an episode's score is the sum of its step rewards (R2 sections 5.1/5.3 report x / 288).

Parameters (:class:`RewardParams`; R2 gives no values: ours, each set by a physical scale)
-----------------------------------------------------------------------------------------
- ``lambda_deviation = 10 /m``: term 2 is ``1/e`` at a deviation of half a lane width (0.1 m), the
  distance at which term 1 flips to -1 (and 0.61 at a quarter lane width, 0.90 at 1 cm).
- ``lambda_smoothness = 1 / 0.0127 = 78.74 /m``: term 4 is ``1/e`` when the per-step displacement is off by
  0.0127 m on average, the distance a robot covers in one 32 ms step at its top speed
  (:data:`~reprolib.lane.behaviour.TOP_SPEED`, 0.397 m/s = Table 2.2's largest ``|delta_x|``): a velocity
  error of the full top speed.
- ``lambda_length = 3``: term 5 reaches ``1 - 1/e`` after a third of the episode (96 of 288 steps,
  3.1 s, about one lane change of 2-4.5 s) and 0.95 at its end.
- ``heading_threshold_deg = 45``: the recorded robots never head more than 20.6 deg away from the track
  tangent (measured over all 16 scenarios x 20 robots x 3712 steps of ``data/r2/lane_runs``, lane changes
  included), so the replayed ground truth always earns term 3 with a margin of 2x; at 45 deg and top
  speed a robot crosses half a lane width sideways in 0.36 s (11 steps).

The expert's score
------------------
Replaying the recorded poses exactly gives terms 1, 2, 3, 4, 6 = 1 at every step (term 3 as long as the
recorded heading stays within the threshold of the tangent, true of all our data) and term 5
``1 - q^n`` at step ``n = 1..L`` with ``q = exp(-lambda_length / L)``, so the score is
``L - (1/6) sum_n q^n = L - q (1 - q^L) / (6 (1 - q))`` (:func:`expert_replay_score`): 272.8 for the
defaults and L = 288, not R2's 288/288, which no finite ``lambda_length`` gives.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd

from .behaviour import CONTROL_DT, TOP_SPEED

TERMS = ("lane", "deviation", "heading", "smoothness", "length", "theta")
WINDOW = 5                       # steps of terms 4 and 6 (R2 section 4.3)
THETA_SPAN = 2.0 * math.pi       # rad, Table 2.1's theta range: the unit of normalised headings
LANE_WIDTH = 0.2                 # m, the default Track's lane width (Track().lane_width)


@dataclasses.dataclass(frozen=True)
class RewardParams:
    """The free parameters of section 4.3's rewards; defaults and their reasons in the module docstring."""

    lambda_deviation: float = 2.0 / LANE_WIDTH             # 1/m: term 2 = 1/e at half a lane width
    lambda_smoothness: float = 1.0 / (TOP_SPEED * CONTROL_DT)   # 1/m: term 4 = 1/e at one top-speed step
    lambda_length: float = 3.0                             # term 5 = 1 - 1/e after a third of the episode
    heading_threshold_deg: float = 45.0                    # term 3: 1 within this angle of the tangent

    def __post_init__(self):
        for name in ("lambda_deviation", "lambda_smoothness", "lambda_length"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(v) and v > 0):
                raise ValueError(f"RewardParams.{name} must be a finite number > 0, got {v!r}")
        v = self.heading_threshold_deg
        if not (isinstance(v, (int, float, np.floating, np.integer)) and 0 < v < 180):
            raise ValueError(f"RewardParams.heading_threshold_deg must be in (0, 180) deg, got {v!r}")

    @property
    def cos_threshold(self) -> float:
        """``cos(heading_threshold_deg)``, the threshold of term 3."""
        return math.cos(math.radians(self.heading_threshold_deg))


def _xy(a, name):
    a = np.asarray(a, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != 2:
        raise ValueError(f"{name} must be positions (..., 2) in m, got shape {a.shape}")
    return a


def position_error(pred_xy, sim_xy):
    """``||x_pred - x_sim||`` (m) of positions ``(..., 2)``."""
    d = _xy(pred_xy, "pred_xy") - _xy(sim_xy, "sim_xy")
    return np.hypot(d[..., 0], d[..., 1])


def lane_reward(pred_xy, sim_xy, lane_width: float = LANE_WIDTH):
    """Term 1 (eq. 4.1): ``+1`` where ``||x_pred - x_sim|| < lane_width / 2``, else ``-1``."""
    return np.where(position_error(pred_xy, sim_xy) < 0.5 * lane_width, 1.0, -1.0)


def deviation_reward(pred_xy, sim_xy, lam: float = RewardParams.lambda_deviation):
    """Term 2 (eq. 4.2): ``exp(-lam ||x_pred - x_sim||)``, ``lam`` in 1/m."""
    return np.exp(-lam * position_error(pred_xy, sim_xy))


def heading_reward(theta, tangent, threshold_deg: float = RewardParams.heading_threshold_deg):
    """Term 3 (eq. 4.3): ``1`` where ``cos(theta - tangent) > cos(threshold_deg)``, else ``0`` (rad in)."""
    c = np.cos(np.asarray(theta, dtype=np.float64) - np.asarray(tangent, dtype=np.float64))
    return np.where(c > math.cos(math.radians(threshold_deg)), 1.0, 0.0)


def smoothness_reward(d_pred, d_sim, lam: float = RewardParams.lambda_smoothness):
    """Term 4 (eq. 4.4): ``exp(-lam mean_i ||d_pred_i - d_sim_i||)`` for per-step displacements
    ``(..., W, 2)`` (m; the mean runs over the ``W`` steps, :data:`WINDOW` in the env)."""
    d_pred, d_sim = _xy(d_pred, "d_pred"), _xy(d_sim, "d_sim")
    if d_pred.ndim < 2:
        raise ValueError(f"d_pred must be displacements (..., W, 2), got shape {d_pred.shape}")
    return np.exp(-lam * position_error(d_pred, d_sim).mean(axis=-1))


def length_reward(episode_length, total_length, lam: float = RewardParams.lambda_length):
    """Term 5 (eq. 4.5): ``1 - exp(-lam episode_length / total_length)``."""
    ratio = np.asarray(episode_length, dtype=np.float64) / np.asarray(total_length, dtype=np.float64)
    return -np.expm1(-lam * ratio)


def theta_error(theta_pred_norm, theta_sim_norm):
    """``min(|e|, 1 - |e|)`` of ``e = theta_pred_norm - theta_sim_norm`` (normalised headings; ``|e|`` is
    first reduced mod 1, so any real inputs work): the shorter way round, in ``[0, 0.5]``."""
    e = np.abs(np.asarray(theta_pred_norm, dtype=np.float64) - np.asarray(theta_sim_norm, dtype=np.float64)) % 1.0
    return np.minimum(e, 1.0 - e)


def theta_reward(theta_pred_norm, theta_sim_norm):
    """Term 6 (eq. 4.6): ``exp(-mean_i theta_error_i)`` over the last axis (the ``W`` steps) of normalised
    headings ``(..., W)``."""
    return np.exp(-theta_error(theta_pred_norm, theta_sim_norm).mean(axis=-1))


def step_terms(pred, sim, tangent, episode_length, total_length, lane_width: float = LANE_WIDTH,
               params: RewardParams = RewardParams()):
    """All six terms ``(..., 6)`` (order :data:`TERMS`) of one step.

    ``pred``, ``sim``: poses ``(..., W + 1, 3)`` (m, m, rad) of the steps ``t - W .. t`` (``t`` the step
    just taken, last); ``tangent (...)``: the track direction (rad) at the predicted position of step ``t``;
    ``episode_length (...)``: steps done in the episode, ``t`` included.
    """
    pred, sim = np.asarray(pred, dtype=np.float64), np.asarray(sim, dtype=np.float64)
    if pred.ndim < 2 or pred.shape[-1] != 3 or pred.shape[-2] < 2 or sim.shape != pred.shape:
        raise ValueError(f"pred and sim must be poses (..., W + 1, 3) of one shape, got {pred.shape}, {sim.shape}")
    p, s = pred[..., -1, :2], sim[..., -1, :2]
    err = position_error(p, s)
    r1 = np.where(err < 0.5 * lane_width, 1.0, -1.0)
    r2 = np.exp(-params.lambda_deviation * err)
    r3 = heading_reward(pred[..., -1, 2], tangent, params.heading_threshold_deg)
    r4 = smoothness_reward(np.diff(pred[..., :2], axis=-2), np.diff(sim[..., :2], axis=-2), params.lambda_smoothness)
    r5 = length_reward(episode_length, total_length, params.lambda_length)
    r6 = theta_reward(pred[..., 1:, 2] / THETA_SPAN, sim[..., 1:, 2] / THETA_SPAN)
    return np.stack(np.broadcast_arrays(r1, r2, r3, r4, r5, r6), axis=-1)


def step_reward(terms):
    """The step reward: the mean of the six terms ``(..., 6) -> (...)``."""
    return np.asarray(terms, dtype=np.float64).mean(axis=-1)


def expert_replay_score(params: RewardParams = RewardParams(), episode_length: int = 288) -> float:
    """Score (sum of step rewards) of replaying the recorded poses exactly for ``episode_length`` steps
    with ``total_length = episode_length``: ``L - q (1 - q^L) / (6 (1 - q))``, ``q = exp(-lambda_length / L)``
    (module docstring). Assumes the recorded heading stays within ``heading_threshold_deg`` of the track
    tangent (true of every recorded step of ``data/r2/lane_runs``)."""
    if not (isinstance(episode_length, (int, np.integer)) and not isinstance(episode_length, bool)
            and episode_length >= 1):
        raise ValueError(f"episode_length must be an integer >= 1, got {episode_length!r}")
    L = int(episode_length)
    a = params.lambda_length / L
    geometric = math.exp(-a) * math.expm1(-params.lambda_length) / math.expm1(-a)   # sum_{n=1}^{L} q^n
    return float(L - geometric / 6.0)


def reward_curves(deviation_m=None, params: RewardParams = RewardParams(), lane_width: float = LANE_WIDTH,
                  step_error_m=None, heading_rad=None, episode_steps=None, total_length: int = 288) -> pd.DataFrame:
    """Every term as a function of the deviation it measures, for Figures 4.2-4.8, one row per point.

    Columns ``term`` (:data:`TERMS`), ``variable``, ``unit``, ``x``, ``value``:

    - ``lane``, ``deviation`` over ``deviation_m`` (position error ``||x_pred - x_sim||``, m; default
      0..0.3 m = 1.5 lane widths);
    - ``smoothness`` over ``step_error_m`` (the per-step displacement error, m, held over the 5 steps;
      default 0..0.05 m, four top-speed steps);
    - ``heading`` and ``theta`` over ``heading_rad`` (the heading off the tangent, resp. off the recorded
      heading, held over the 5 steps; default 0..pi);
    - ``length`` over ``episode_steps`` (default 0..total_length).
    """
    grid = {
        "deviation_m": np.linspace(0.0, 0.3, 301) if deviation_m is None else deviation_m,
        "step_error_m": np.linspace(0.0, 0.05, 251) if step_error_m is None else step_error_m,
        "heading_rad": np.linspace(0.0, math.pi, 181) if heading_rad is None else heading_rad,
        "episode_steps": np.arange(total_length + 1) if episode_steps is None else episode_steps,
    }
    for name, v in grid.items():
        v = np.asarray(v, dtype=np.float64)
        if v.ndim != 1 or not np.all(np.isfinite(v)):
            raise ValueError(f"{name} must be a 1-D array of finite values, got {v!r}")
        grid[name] = v
    d, e, h, n = grid["deviation_m"], grid["step_error_m"], grid["heading_rad"], grid["episode_steps"]
    zero = np.zeros_like(d)
    w = np.zeros((len(e), WINDOW, 2))
    curves = [
        ("lane", "deviation_m", "m", d, lane_reward(np.stack([d, zero], -1), np.zeros((len(d), 2)), lane_width)),
        ("deviation", "deviation_m", "m", d, deviation_reward(np.stack([d, zero], -1), np.zeros((len(d), 2)),
                                                              params.lambda_deviation)),
        ("heading", "heading_rad", "rad", h, heading_reward(h, 0.0, params.heading_threshold_deg)),
        ("smoothness", "step_error_m", "m", e, smoothness_reward(w + np.stack([e, np.zeros_like(e)], -1)[:, None],
                                                                 w, params.lambda_smoothness)),
        ("length", "episode_steps", "steps", n, length_reward(n, total_length, params.lambda_length)),
        ("theta", "heading_rad", "rad", h, theta_reward(np.repeat(h[:, None] / THETA_SPAN, WINDOW, axis=1),
                                                         np.zeros((len(h), WINDOW)))),
    ]
    return pd.concat([pd.DataFrame({"term": t, "variable": var, "unit": u, "x": x, "value": np.asarray(v, float)})
                      for t, var, u, x, v in curves], ignore_index=True)
