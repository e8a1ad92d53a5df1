"""Per-robot driving behaviour of the lane world: a finite state machine over IDM and MOBIL, and the
low-level controller that turns it into wheel speeds. Pure NumPy, no physics (see
:mod:`reprolib.lane.simulator` for that).

R2 says only that every robot "is confined to a designated lane and retains the capability to maneuver
between these lanes based on its distinctive behavior" with its own FSM. The rules below are ours, after
the IDM / MOBIL vehicles of highway-env (learned from, no code copied), scaled to 0.12 m robots.

States (:class:`State`, stored as int8; names in :data:`STATE_NAMES`)
---------------------------------------------------------------------
- ``CRUISE`` (0): no leader close enough to matter: IDM on a free road, towards the desired speed.
- ``FOLLOW`` (1): a leader in the lane constrains the speed: IDM's interaction term
  ``(s*/gap)^2`` reached ``follow_enter`` (0.1); back to CRUISE once it falls below ``follow_exit`` (0.05).
- ``CHANGE_LEFT`` (2) / ``CHANGE_RIGHT`` (3): a discretionary change to lane ``+1`` / ``-1`` accepted by
  MOBIL (or forced by :meth:`LaneBehaviour.force_lane_change`).
- ``RETURN`` (4): a change back towards the robot's home lane (its start lane) accepted by MOBIL.

A change is complete when ``|d - d_target| < lane_tolerance`` (0.02 m) and the heading error is below
``heading_tolerance`` (0.08 rad); the robot then belongs to the target lane and is CRUISE or FOLLOW
again. While it changes it occupies both lanes: it brakes for the leaders of both, and the robots of
both treat it as their leader. Lane changes are never aborted.

Longitudinal rule (IDM, :func:`idm_acceleration`)
-------------------------------------------------
``a = a_max (1 - (v / v0)^delta - (s* / gap)^2)``, ``s* = s0 + max(0, v T + v (v - v_lead) / (2 sqrt(a_max b)))``,
``delta = 4``; ``gap`` is bumper to bumper (m), measured along the lane line (:meth:`Track.lane_arclength`)
minus the robot length; no leader means an infinite gap. A robot's own speed ``v`` is its speed command
(what it knows it does); the leader's speed is the leader's measured speed. The speed command integrates
``a`` (explicit Euler over the control step), with ``a`` clipped to ``[-max_decel, a_max]`` and the speed
to ``[0, top_speed]``.

Lane change (MOBIL, :meth:`LaneBehaviour._mobil`)
-------------------------------------------------
At most every ``decision_interval`` (per robot, ~1 s, first decision at ``decision_phase``) a robot in
CRUISE/FOLLOW evaluates the lanes left and right. A lane is *safe* if both bumper gaps to the new leader
and follower are positive, the robot itself would not brake harder than ``safe_decel`` and it would not
impose harder braking than ``safe_decel`` on its new follower. The *incentive* is
``(a~_self - a_self) + politeness * ((a~_newfollower - a_newfollower) + (a~_oldfollower - a_oldfollower))
+ bias``, where ``bias = +home_bias`` for a move towards the home lane and ``-home_bias`` for one away
from it (MOBIL's keep-right rule, with "right" replaced by "home"). The best safe lane whose incentive
exceeds ``threshold`` is taken. Robots deciding in the same step decide in index order, each seeing the
earlier ones' new target lanes.

Low-level controller (:func:`lane_centring`, :func:`wheel_speeds`)
------------------------------------------------------------------
Yaw-rate command ``omega = v kappa(s, d) + k_heading (psi_d - psi_e)`` (clipped to ``max_yaw_rate``) with
``psi_e`` the heading error to the track and the desired approach angle
``psi_d = -clip(atan(k_lateral (d - d_target)), +-max_approach)``: a PD law on the lateral offset and the
heading error with curvature feed-forward. Wheel speeds of the differential drive
``(v -+ omega b / 2) / r`` (rad/s), both scaled down together if one exceeds the motor limit.

Units: m, s, rad; speeds m/s, accelerations m/s^2.
"""
from __future__ import annotations

import dataclasses
import enum

import numpy as np

from .track import Track

CONTROL_DT = 0.032                 # s, R2's sampling step (Table 2.2 deltas are per 32 ms)
TOP_SPEED = 0.0127 / CONTROL_DT    # m/s = 0.397: R2 Table 2.2's largest |delta_x| per step


class State(enum.IntEnum):
    """FSM states (see the module docstring)."""

    CRUISE = 0
    FOLLOW = 1
    CHANGE_LEFT = 2
    CHANGE_RIGHT = 3
    RETURN = 4


STATE_NAMES = tuple(s.name for s in State)
CHANGING = (State.CHANGE_LEFT, State.CHANGE_RIGHT, State.RETURN)

# U(lo, hi) ranges of the per-robot parameters drawn by BehaviourParams.sample (ours, see field docs)
PARAM_RANGES = {
    "desired_speed": (0.20, TOP_SPEED),
    "time_headway": (0.8, 1.6),
    "min_gap": (0.08, 0.15),
    "max_accel": (0.3, 0.6),
    "comfort_decel": (0.4, 0.8),
    "politeness": (0.0, 0.5),
    "threshold": (0.02, 0.05),
    "home_bias": (0.03, 0.08),
    "safe_decel": (0.6, 1.0),
    "decision_interval": (0.8, 1.2),
}
FLOAT_FIELDS = tuple(PARAM_RANGES) + ("decision_phase",)


@dataclasses.dataclass(frozen=True, eq=False)
class BehaviourParams:
    """Per-robot behaviour parameters, each an array of shape ``(n_robots,)``.

    desired_speed (m/s, IDM ``v0``), time_headway (s, ``T``), min_gap (m, bumper-to-bumper ``s0``),
    max_accel (m/s^2, ``a_max``), comfort_decel (m/s^2, ``b``), politeness (MOBIL ``p``, >= 0),
    threshold (m/s^2, MOBIL ``delta_a_th``, >= 0), home_bias (m/s^2, >= 0), safe_decel (m/s^2, MOBIL
    ``b_safe``), decision_interval (s, > 0), decision_phase (s, time of the first decision, >= 0),
    home_lane (int); ``delta`` (IDM exponent) is shared.
    """

    desired_speed: np.ndarray
    time_headway: np.ndarray
    min_gap: np.ndarray
    max_accel: np.ndarray
    comfort_decel: np.ndarray
    politeness: np.ndarray
    threshold: np.ndarray
    home_bias: np.ndarray
    safe_decel: np.ndarray
    decision_interval: np.ndarray
    decision_phase: np.ndarray
    home_lane: np.ndarray
    delta: float = 4.0

    def __post_init__(self):
        n = None
        for name in FLOAT_FIELDS + ("home_lane",):
            a = np.array(getattr(self, name), dtype=np.int64 if name == "home_lane" else np.float64)
            if a.ndim != 1:
                raise ValueError(f"BehaviourParams.{name} must be 1-D (one value per robot), got shape {a.shape}")
            n = len(a) if n is None else n
            if len(a) != n:
                raise ValueError(f"BehaviourParams.{name} has {len(a)} values, expected {n} (one per robot)")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"BehaviourParams.{name} must be finite, got {a}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        for name in ("desired_speed", "time_headway", "max_accel", "comfort_decel", "safe_decel",
                     "decision_interval"):
            if np.any(getattr(self, name) <= 0):
                raise ValueError(f"BehaviourParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("min_gap", "politeness", "threshold", "home_bias", "decision_phase"):
            if np.any(getattr(self, name) < 0):
                raise ValueError(f"BehaviourParams.{name} must be >= 0, got {getattr(self, name)}")
        if np.any(self.home_lane < 0):
            raise ValueError(f"BehaviourParams.home_lane must be >= 0, got {self.home_lane}")
        if not self.delta > 0:
            raise ValueError(f"BehaviourParams.delta must be > 0, got {self.delta}")

    @property
    def n_robots(self) -> int:
        return len(self.desired_speed)

    @classmethod
    def sample(cls, rng: np.random.Generator, home_lane, ranges: dict | None = None) -> "BehaviourParams":
        """Draw every float parameter ~ U(lo, hi) from ``ranges`` (default :data:`PARAM_RANGES`; partial
        dicts override), in a fixed order; ``decision_phase ~ U(0, decision_interval)``."""
        home_lane = np.asarray(home_lane, dtype=np.int64)
        rng_table = dict(PARAM_RANGES)
        for key, value in (ranges or {}).items():
            if key not in PARAM_RANGES:
                raise ValueError(f"unknown behaviour parameter {key!r}; allowed: {', '.join(PARAM_RANGES)}")
            lo, hi = value
            if not lo <= hi:
                raise ValueError(f"range of {key} must have lo <= hi, got {value}")
            rng_table[key] = (float(lo), float(hi))
        n = len(home_lane)
        values = {k: rng.uniform(lo, hi, n) for k, (lo, hi) in rng_table.items()}
        values["decision_phase"] = rng.uniform(0.0, 1.0, n) * values["decision_interval"]
        return cls(home_lane=home_lane, **values)

    def as_arrays(self) -> dict:
        """The parameters as ``{name: array}`` (for saving)."""
        return {name: np.asarray(getattr(self, name)) for name in FLOAT_FIELDS + ("home_lane",)}


@dataclasses.dataclass(frozen=True)
class ControllerParams:
    """Shared FSM thresholds and low-level controller gains (ours)."""

    lateral_gain: float = 5.0        # 1/m: desired approach angle atan(k (d - d_target))
    max_approach: float = 0.35       # rad: steepest approach angle to the target lane centre
    heading_gain: float = 4.0        # 1/s: yaw rate per rad of heading error; chosen partly so that the
                                     # dtheta range (~0.09 rad/step) is near Table 2.2 (0.0997): calibrated, not a check
    max_yaw_rate: float = 2.5        # rad/s
    max_decel: float = 3.0           # m/s^2: limit of the speed command's rate of decrease
    top_speed: float = TOP_SPEED     # m/s: speed command limit
    lane_tolerance: float = 0.02     # m: lane change complete within this of the target centre ...
    heading_tolerance: float = 0.08  # rad: ... and with at most this heading error
    follow_enter: float = 0.1        # IDM interaction term (s*/gap)^2 entering FOLLOW
    follow_exit: float = 0.05        # ... and leaving it

    def __post_init__(self):
        for f in dataclasses.fields(self):
            if not getattr(self, f.name) > 0:
                raise ValueError(f"ControllerParams.{f.name} must be > 0, got {getattr(self, f.name)}")
        if self.follow_exit > self.follow_enter:
            raise ValueError(f"follow_exit must be <= follow_enter, got {self.follow_exit}, {self.follow_enter}")


# -- pure rules ---------------------------------------------------------------------------------------
def idm_acceleration(v, v_lead, gap, v0, T, s0, a_max, b, delta=4.0, return_interaction=False):
    """IDM acceleration (m/s^2) for own speed ``v``, leader speed ``v_lead`` and bumper gap ``gap`` (m;
    ``inf`` for no leader, values <= 0 count as 1 mm). Broadcasts; with ``return_interaction`` also the
    dimensionless interaction term ``(s*/gap)^2``."""
    v = np.maximum(np.asarray(v, dtype=float), 0.0)
    gap = np.maximum(np.asarray(gap, dtype=float), 1e-3)
    free = 1.0 - (v / v0) ** delta
    v_lead = np.where(np.isfinite(v_lead), v_lead, v)
    s_star = s0 + np.maximum(0.0, v * T + v * (v - v_lead) / (2.0 * np.sqrt(a_max * b)))
    inter = (s_star / gap) ** 2
    a = a_max * (free - inter)
    return (a, inter) if return_interaction else a


def lane_centring(d, d_target, heading_error, curvature, v, control: ControllerParams = ControllerParams()):
    """Yaw-rate command (rad/s) steering onto the line ``d_target`` (see the module docstring)."""
    psi_d = -np.clip(np.arctan(control.lateral_gain * (np.asarray(d) - d_target)), -control.max_approach,
                     control.max_approach)
    omega = np.asarray(v) * curvature + control.heading_gain * (psi_d - np.asarray(heading_error))
    return np.clip(omega, -control.max_yaw_rate, control.max_yaw_rate)


def wheel_speeds(v, omega, wheel_radius: float, axle_track: float, max_wheel_speed: float):
    """``(left, right)`` wheel angular speeds (rad/s) of a differential drive for body speed ``v`` (m/s)
    and yaw rate ``omega`` (rad/s); if one exceeds ``max_wheel_speed`` both are scaled by the same factor
    (the path curvature is kept, the speed drops)."""
    v, omega = np.asarray(v, dtype=float), np.asarray(omega, dtype=float)
    left = (v - 0.5 * axle_track * omega) / wheel_radius
    right = (v + 0.5 * axle_track * omega) / wheel_radius
    peak = np.maximum(np.abs(left), np.abs(right))
    scale = np.where(peak > max_wheel_speed, max_wheel_speed / np.maximum(peak, 1e-12), 1.0)
    return left * scale, right * scale


# -- the FSM ------------------------------------------------------------------------------------------
class LaneBehaviour:
    """The FSMs and controllers of ``n`` robots on ``track`` (state kept here, NumPy only).

    Call :meth:`step` once per control step with the robots' measured poses and speeds; it updates the
    FSMs and returns the body commands ``(v, omega)``. After a step, ``state``, ``lane`` (the lane the
    robot belongs to; the source lane during a change), ``target`` (the lane it steers to), ``s``, ``d``
    and ``v_cmd`` describe the robots.
    """

    def __init__(self, track: Track, params: BehaviourParams, start_lane, robot_length: float,
                 dt: float = CONTROL_DT, lane_changes: bool = True, control: ControllerParams = ControllerParams()):
        start_lane = np.asarray(start_lane, dtype=np.int64)
        if start_lane.shape != (params.n_robots,):
            raise ValueError(f"start_lane must have shape ({params.n_robots},), got {start_lane.shape}")
        track.lane_offset(start_lane)        # range check
        track.lane_offset(params.home_lane)
        if not (robot_length > 0 and dt > 0):
            raise ValueError(f"robot_length and dt must be > 0, got {robot_length}, {dt}")
        self.track, self.params, self.control = track, params, control
        self.length, self.dt, self.lane_changes = float(robot_length), float(dt), bool(lane_changes)
        n = params.n_robots
        self.n = n
        self.state = np.full(n, int(State.CRUISE), dtype=np.int8)
        self.lane = start_lane.copy()
        self.target = start_lane.copy()
        self.v_cmd = np.zeros(n)
        self.k = 0                                     # control steps taken
        self.interval_steps = np.maximum(1, np.rint(params.decision_interval / dt)).astype(np.int64)
        self.next_decision = np.rint(params.decision_phase / dt).astype(np.int64)
        self.s = self.d = None
        self._offsets = track.lane_offsets
        self._lengths = track.lane_length(self._offsets)

    # -- commands from outside ----------------------------------------------------------------------
    def force_lane_change(self, robot: int, target_lane: int):
        """Start a lane change of ``robot`` to ``target_lane`` now, bypassing MOBIL (tests, demos)."""
        if not 0 <= robot < self.n:
            raise ValueError(f"robot must be in 0..{self.n - 1}, got {robot}")
        if not 0 <= target_lane < self.track.n_lanes:
            raise ValueError(f"target_lane must be in 0..{self.track.n_lanes - 1}, got {target_lane}")
        if self.state[robot] in CHANGING:
            raise ValueError(f"robot {robot} is already changing lanes ({STATE_NAMES[self.state[robot]]})")
        if target_lane == self.lane[robot]:
            raise ValueError(f"robot {robot} is already in lane {target_lane}")
        self.target[robot] = target_lane
        self.state[robot] = State.CHANGE_LEFT if target_lane > self.lane[robot] else State.CHANGE_RIGHT

    # -- neighbours ---------------------------------------------------------------------------------
    def _gap_matrix(self, s):
        """``G[k, i, j]``: bumper gap (m) from robot i forward to robot j along lane k's line."""
        S = self.track.lane_arclength(s[None, :], self._offsets[:, None])            # (K, N)
        P = self._lengths[:, None, None]
        return np.mod(S[:, None, :] - S[:, :, None], P) - self.length

    def _neighbours(self, G, occ):
        """Leader and follower (index, gap) of every robot in every lane among that lane's occupants;
        index -1 and gap inf where there is none."""
        eye = np.eye(self.n, dtype=bool)
        ahead = np.where(occ.T[:, None, :] & ~eye[None], G, np.inf)                 # j occupies k
        lead_idx = np.argmin(ahead, axis=2)
        lead_gap = np.take_along_axis(ahead, lead_idx[..., None], 2)[..., 0]
        behind = np.where(occ.T[:, :, None] & ~eye[None], G, np.inf)                # G[k, j, i], j occupies k
        foll_idx = np.argmin(behind, axis=1)
        foll_gap = np.take_along_axis(behind, foll_idx[:, None, :], 1)[:, 0, :]
        lead_idx = np.where(np.isfinite(lead_gap), lead_idx, -1)
        foll_idx = np.where(np.isfinite(foll_gap), foll_idx, -1)
        return lead_idx, lead_gap, foll_idx, foll_gap

    def _idm(self, robots, v_self, v_lead, gap, inter=False):
        p = self.params
        return idm_acceleration(v_self, v_lead, gap, p.desired_speed[robots], p.time_headway[robots],
                                p.min_gap[robots], p.max_accel[robots], p.comfort_decel[robots], p.delta,
                                return_interaction=inter)

    def _lane_accel(self, nb, speed):
        """IDM acceleration and interaction term of every robot behind its leader in every lane (K, N)."""
        lead_idx, lead_gap = nb[0], nb[1]
        v_lead = np.where(lead_idx >= 0, speed[np.maximum(lead_idx, 0)], np.inf)
        robots = np.arange(self.n)[None, :]
        return self._idm(robots, self.v_cmd[None, :], v_lead, lead_gap, inter=True)

    # -- MOBIL --------------------------------------------------------------------------------------
    def _mobil(self, i, G, nb, a_lane, a_cur, speed):
        """The lane robot ``i`` should move to (or -1 to stay); see the module docstring."""
        p, K = self.params, self.track.n_lanes
        lead_idx, lead_gap, foll_idx, foll_gap = nb
        c, home = self.lane[i], p.home_lane[i]
        best, best_gain = -1, -np.inf
        for k in (c + 1, c - 1):
            if not 0 <= k < K:
                continue
            nl, gl, nf, gf = lead_idx[k, i], lead_gap[k, i], foll_idx[k, i], foll_gap[k, i]
            if not (gl > 0 and gf > 0):
                continue
            a_new = self._idm(i, self.v_cmd[i], speed[nl] if nl >= 0 else np.inf, gl)
            if a_new < -p.safe_decel[i]:
                continue
            gain_others = 0.0
            if nf >= 0:
                a_nf_new = self._idm(nf, self.v_cmd[nf], speed[i], gf)
                if a_nf_new < -p.safe_decel[i]:
                    continue
                gain_others += a_nf_new - a_lane[k, nf]
            of, ol = foll_idx[c, i], lead_idx[c, i]
            if of >= 0:
                if ol >= 0 and ol != of:
                    a_of_new = self._idm(of, self.v_cmd[of], speed[ol], G[c, of, ol])
                else:
                    a_of_new = self._idm(of, self.v_cmd[of], np.inf, np.inf)
                gain_others += a_of_new - a_lane[c, of]
            bias = p.home_bias[i] if abs(k - home) < abs(c - home) else -p.home_bias[i]
            gain = (a_new - a_cur[i]) + p.politeness[i] * gain_others + bias
            if gain > p.threshold[i] and gain > best_gain:
                best, best_gain = k, gain
        return best

    # -- one control step ---------------------------------------------------------------------------
    def step(self, x, y, theta, speed):
        """Update the FSMs from measured poses ``x, y, theta`` and along-heading speeds ``speed`` (all
        ``(n,)``); return the commands ``(v, omega)`` (m/s, rad/s) for this control step."""
        track, ctl, p = self.track, self.control, self.params
        speed = np.asarray(speed, dtype=float)
        s, d = track.frenet(x, y)
        psi_e = track.heading_error(theta, s)
        self.s, self.d = s, d
        # lane changes that are complete
        changing = np.isin(self.state, CHANGING)
        done = changing & (np.abs(d - self._offsets[self.target]) < ctl.lane_tolerance) & \
            (np.abs(psi_e) < ctl.heading_tolerance)
        if done.any():
            self.lane[done] = self.target[done]
            self.state[done] = State.CRUISE
            self.next_decision[done] = np.maximum(self.next_decision[done], self.k + self.interval_steps[done])
        # neighbours, accelerations
        rows = np.arange(self.n)
        occ = np.zeros((self.n, track.n_lanes), dtype=bool)
        occ[rows, self.lane] = True
        occ[rows, self.target] = True
        G = self._gap_matrix(s)
        nb = self._neighbours(G, occ)
        a_lane, inter = self._lane_accel(nb, speed)
        # decisions (MOBIL)
        if self.lane_changes:
            deciding = np.flatnonzero((self.k >= self.next_decision) & ~np.isin(self.state, CHANGING))
            for i in deciding:
                self.next_decision[i] = self.k + self.interval_steps[i]
                a_cur = np.where(occ, a_lane.T, np.inf).min(axis=1)
                k_new = self._mobil(i, G, nb, a_lane, a_cur, speed)
                if k_new >= 0:
                    self.target[i] = k_new
                    self.state[i] = (State.RETURN if k_new == p.home_lane[i] else
                                     State.CHANGE_LEFT if k_new > self.lane[i] else State.CHANGE_RIGHT)
                    occ[i, k_new] = True
                    nb = self._neighbours(G, occ)
                    a_lane, inter = self._lane_accel(nb, speed)
        a_cur = np.where(occ, a_lane.T, np.inf).min(axis=1)
        # CRUISE <-> FOLLOW (hysteresis on the own lane's interaction term)
        steady = ~np.isin(self.state, CHANGING)
        own_inter = inter[self.lane, rows]
        following = self.state == State.FOLLOW
        follow = np.where(following, own_inter >= ctl.follow_exit, own_inter >= ctl.follow_enter)
        self.state[steady] = np.where(follow[steady], State.FOLLOW, State.CRUISE)
        # speed command
        a = np.clip(a_cur, -ctl.max_decel, p.max_accel)
        self.v_cmd = np.clip(self.v_cmd + a * self.dt, 0.0, ctl.top_speed)
        # lateral control
        omega = lane_centring(d, self._offsets[self.target], psi_e, track.curvature(s, d), self.v_cmd, ctl)
        self.k += 1
        return self.v_cmd.copy(), omega
