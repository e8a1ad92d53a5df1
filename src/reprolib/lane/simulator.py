"""The ground-truth lane simulator of report R2 (our PyBullet stand-in for its Webots world).

Scene
-----
A flat plane (lateral friction 1.0) and ``n_robots`` (20 by default) copies of
``assets/diff_drive_robot.urdf`` (0.12 m long, 0.094 m wide, 0.29 kg, wheel radius 0.025 m, axle track
0.084 m, a frictionless ball caster; see the URDF) on the :class:`~reprolib.lane.track.Track` (no walls:
the track only exists in the controllers). The robots collide with each other physically.
One PyBullet client (``bullet_client.BulletClient``, DIRECT by default) per :class:`LaneSimulator`.

- Drive: both wheels velocity-controlled (``VELOCITY_CONTROL``) towards the controller's wheel speeds,
  motor torque limit ``wheel_torque`` 0.01 Nm per wheel (~2.8 m/s^2 at most, below the 0.7 g that the
  tyre friction allows, so the wheels do not spin), wheel speed limit ``max_wheel_speed`` 20 rad/s
  (0.5 m/s at the rim). Link and joint damping off; the chassis (and with it the caster) has friction 0.
- Time: control step 32 ms (R2's sampling step), physics step ``physics_dt`` = 8 ms (4 sub-steps per
  control step), PyBullet's default 50 solver iterations and cone friction, contact breaking threshold
  2 mm. **Choice**, measured on a 6 s open-loop manoeuvre (speed ramp to 0.35 m/s, sinusoidal yaw rate
  up to 0.8 rad/s, stop) against a 1 ms / 200-iteration reference: 8 ms stays within 2.7 mm and 6.4 mrad
  (4 ms: 2.1 mm, 2.7 mrad at 2.7x the cost; 16 ms: 5.5 mm, 7.5 mrad; 8 ms with 20 iterations: 7.4 mm,
  10.7 mrad); resting contact is steady (chassis height varies by < 0.001 mm); a start rotated by
  0.5 rad ends within 0.25 mrad of the unrotated run (cone friction has no axis-aligned pull; with it off:
  8.5 mrad). Bullet's default contact breaking threshold (0.02 m, sized for metre-scale bodies, almost a
  wheel radius here) keeps stale points in the rolling wheels' manifolds (8 contact points per robot
  instead of 3) for the same accuracy (3.2 mm, 4.8 mrad) at 1.6x the physics cost, so we use 2 mm.
  That threshold is a *process-wide* global in Bullet, so :meth:`LaneSimulator.step` sets it before its
  sub-steps and puts Bullet's default back after them: other PyBullet clients in the process (e.g.
  :class:`reprolib.envs.car.CarSim`) are unaffected.
- Per control step exactly: one ``getBasePositionAndOrientation`` per robot, the FSM/controller step for
  all robots at once (NumPy), one ``setJointMotorControlArray`` per robot, ``4 x stepSimulation``
  between two ``setPhysicsEngineParameter`` calls (the threshold, above).
  Measured speeds are the displacement over the last control step projected on the heading (no extra
  PyBullet calls).

Poses
-----
``x, y`` (m) are the robot's base-link frame, the midpoint of its wheel axle (PyBullet reports the
centre of mass, 0.015 m behind it; we transform), ``theta`` (rad, wrapped to ``[-pi, pi)``) its yaw.
Robots start at rest on their lane centre, aligned with it, wheels touching the ground.

Outputs of :meth:`LaneSimulator.run` (row ``t`` is the state *before* control step ``t`` is applied, so
consecutive calls concatenate; the first row of the first call is the scenario's start)
---------------------------------------------------------------------------------------------------
``t (T,)`` float64 s; ``x, y, theta (T, N)`` float64; ``state (T, N)`` int8 (:class:`State` codes, the
state that governs step ``t``) with ``state_names``; ``lane (T, N)`` int8, the lane whose centre is
nearest; ``target_lane (T, N)`` int8, the lane the FSM steers to; ``speed (T, N)`` float64 m/s, measured.

Measured (default scenario ``from_seed(0)``, 20 robots, 3712 steps = 118.8 s, 2 CPUs shared with a
running pipeline, load ~3)
--------------------------------------------------------------------------------------------------
- Cost: 5.8 ms wall per 32 ms control step, **real-time factor 5.5** (4.0 ms CPU per step: 8.0x on CPU
  time; 4.3x wall when the load was ~3.7). CPU per step: ~2.6 ms in the four ``stepSimulation`` calls,
  ~0.6 ms FSM/controller, ~0.2 ms PyBullet I/O.
- Poses: x in [-2.119, 2.369] m, y in [-1.126, 1.128] m, theta over all of [-pi, pi) (R2 Table 2.1:
  [-2.119, 2.369], [-1.1267, 1.13]); per step dx in [-0.0121, 0.0122], dy in [-0.0117, 0.0122] m,
  dtheta in [-0.041, 0.050] rad, range 0.091 (Table 2.2: +-0.0127, +-0.0122, range 0.0997). dx stays
  below 0.0127 because this seed's fastest robot wants 0.384 m/s (the speed limit is 0.397 m/s).
- Behaviour: 29 % CRUISE, 65 % FOLLOW, 6 % changing lanes (52 changes, 2-4.5 s each); lanes 34/34/33 %
  occupied; lateral error in CRUISE/FOLLOW at most 11 mm (99 % below 2 mm); closest two robots ever got
  0.199 m (centre to centre; touching would take < 0.15 m).
"""
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import pybullet

from .behaviour import (CONTROL_DT, STATE_NAMES, BehaviourParams, ControllerParams, LaneBehaviour,
                        wheel_speeds)
from .track import Track, wrap_angle
from ..envs.bullet import BulletSimulation

URDF_PATH = Path(__file__).resolve().parent / "assets" / "diff_drive_robot.urdf"
WHEEL_JOINTS = ("left_wheel_joint", "right_wheel_joint")
ROBOT_LENGTH = 0.12           # m, chassis length (the URDF's); gaps are measured bumper to bumper
ROBOT_WIDTH = 0.094           # m, over the wheels
ROBOT_RADIUS = math.hypot(0.5 * ROBOT_LENGTH, 0.5 * ROBOT_WIDTH)   # m, bounding circle about the axle midpoint
WHEEL_RADIUS = 0.025
AXLE_TRACK = 0.084
GRAVITY = 9.81
BULLET_CONTACT_BREAKING_THRESHOLD = 0.02   # m, Bullet's default (a process-wide global)
DEFAULT_N_ROBOTS = 20


@dataclasses.dataclass(frozen=True)
class RobotParams:
    """Simulation parameters of the robots and the physics (SI units)."""

    physics_dt: float = 0.008        # s, see the module docstring
    control_dt: float = CONTROL_DT   # s
    solver_iterations: int = 50      # PyBullet's default
    contact_breaking_threshold: float = 0.002   # m (Bullet's default 0.02; see the module docstring)
    wheel_torque: float = 0.01       # Nm, velocity motor force limit per wheel
    max_wheel_speed: float = 20.0    # rad/s
    wheel_friction: float = 1.0
    ground_friction: float = 1.0
    urdf: str = str(URDF_PATH)

    def __post_init__(self):
        for name in ("physics_dt", "control_dt", "wheel_torque", "max_wheel_speed", "solver_iterations",
                     "contact_breaking_threshold"):
            if not getattr(self, name) > 0:
                raise ValueError(f"RobotParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("wheel_friction", "ground_friction"):
            if getattr(self, name) < 0:
                raise ValueError(f"RobotParams.{name} must be >= 0, got {getattr(self, name)}")
        n = round(self.control_dt / self.physics_dt)
        if n < 1 or abs(n * self.physics_dt - self.control_dt) > 1e-9:
            raise ValueError(f"control_dt must be a whole multiple of physics_dt, got {self.control_dt}, "
                             f"{self.physics_dt}")

    @property
    def substeps(self) -> int:
        return int(round(self.control_dt / self.physics_dt))


@dataclasses.dataclass(frozen=True, eq=False)
class LaneScenario:
    """Everything a run depends on: the track, start lanes and positions, behaviour parameters.

    ``lane (N,)`` int start lanes, ``s (N,)`` start reference arc lengths (m, :mod:`~reprolib.lane.track`),
    ``params`` per-robot :class:`BehaviourParams` (home lane = start lane), ``lane_changes`` whether MOBIL
    runs at all, ``seed`` the seed it was drawn from (None for hand-made ones).
    """

    track: Track
    lane: np.ndarray
    s: np.ndarray
    params: BehaviourParams
    lane_changes: bool = True
    seed: int | None = None

    def __post_init__(self):
        lane = np.array(self.lane, dtype=np.int64)
        s = np.array(self.s, dtype=np.float64)
        if lane.ndim != 1 or s.shape != lane.shape or len(lane) != self.params.n_robots:
            raise ValueError(f"lane and s must be (n_robots,) = ({self.params.n_robots},), got {lane.shape}, {s.shape}")
        self.track.lane_offset(lane)
        self.track.lane_offset(self.params.home_lane)
        lane.setflags(write=False)
        s.setflags(write=False)
        object.__setattr__(self, "lane", lane)
        object.__setattr__(self, "s", s)

    @property
    def n_robots(self) -> int:
        return len(self.lane)

    @classmethod
    def from_seed(cls, seed: int, n_robots: int = DEFAULT_N_ROBOTS, track: Track = Track(),
                  lane_changes: bool = True, min_spacing: float = 0.4, param_ranges: dict | None = None,
                  lanes=None) -> "LaneScenario":
        """Draw a scenario: each robot's lane uniformly (or ``lanes``), positions uniformly around each
        lane with at least ``min_spacing`` (m, centre to centre along the lane) between neighbours, and
        behaviour parameters from :meth:`BehaviourParams.sample` (``param_ranges`` overrides ranges)."""
        if not (isinstance(n_robots, (int, np.integer)) and n_robots >= 1):
            raise ValueError(f"n_robots must be an integer >= 1, got {n_robots!r}")
        if not min_spacing > ROBOT_LENGTH:
            raise ValueError(f"min_spacing must be > the robot length {ROBOT_LENGTH} m, got {min_spacing}")
        rng = np.random.default_rng(seed)
        if lanes is None:
            lane = rng.integers(0, track.n_lanes, n_robots)
        else:
            lane = np.broadcast_to(np.asarray(lanes, dtype=np.int64), (n_robots,)).copy()
            track.lane_offset(lane)
        s = np.empty(n_robots)
        for k in range(track.n_lanes):
            idx = np.flatnonzero(lane == k)
            m = len(idx)
            if m == 0:
                continue
            d = track.lane_offsets[k]
            P = float(track.lane_length(d))
            free = P - m * min_spacing
            if free < 0:
                raise ValueError(f"{m} robots with min_spacing {min_spacing} m do not fit in lane {k} "
                                 f"({P:.2f} m long)")
            gaps = min_spacing + free * rng.dirichlet(np.ones(m))
            sl = rng.uniform(0, P) + np.concatenate([[0.0], np.cumsum(gaps[:-1])])
            s[idx] = track.from_lane_arclength(sl, d)
        params = BehaviourParams.sample(rng, home_lane=lane, ranges=param_ranges)
        return cls(track=track, lane=lane, s=s, params=params, lane_changes=lane_changes,
                   seed=None if seed is None else int(seed))


class LaneSimulator(BulletSimulation):
    """A :class:`LaneScenario` in PyBullet; see the module docstring."""

    def __init__(self, scenario: LaneScenario, robot: RobotParams = RobotParams(),
                 control: ControllerParams = ControllerParams(), connection_mode: int = pybullet.DIRECT):
        if not isinstance(scenario, LaneScenario):
            raise TypeError(f"scenario must be a LaneScenario, got {type(scenario).__name__}")
        self.scenario, self.robot, self.control = scenario, robot, control
        self.track = scenario.track
        self.n = scenario.n_robots
        self.behaviour = LaneBehaviour(self.track, scenario.params, scenario.lane, ROBOT_LENGTH,
                                       dt=robot.control_dt, lane_changes=scenario.lane_changes, control=control)
        self._connect(connection_mode)
        self.steps = 0
        try:
            self._build()
        except Exception:
            self.close()
            raise

    # -- setup -------------------------------------------------------------------------------------
    def _build(self):
        p, prm, sc = self._p, self.robot, self.scenario
        p.resetSimulation()
        p.setGravity(0, 0, -GRAVITY)
        p.setPhysicsEngineParameter(fixedTimeStep=prm.physics_dt, numSubSteps=0, deterministicOverlappingPairs=1,
                                    numSolverIterations=int(prm.solver_iterations))
        self.plane = p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE))
        p.changeDynamics(self.plane, -1, lateralFriction=prm.ground_friction, rollingFriction=0.0,
                         spinningFriction=0.0, restitution=0.0)
        x0, y0, th0 = self.track.lane_pose(sc.s, sc.lane)
        self.bodies = []
        for i in range(self.n):
            body = p.loadURDF(prm.urdf, [float(x0[i]), float(y0[i]), WHEEL_RADIUS],
                              p.getQuaternionFromEuler([0.0, 0.0, float(th0[i])]),
                              flags=p.URDF_USE_IMPLICIT_CYLINDER)
            if i == 0:
                self._joints = self._wheel_joints(body)
                self._check_geometry(body)
                self._com = np.array(p.getDynamicsInfo(body, -1)[3][:2])   # CoM in the base-link frame
            p.changeDynamics(body, -1, lateralFriction=0.0, rollingFriction=0.0, spinningFriction=0.0,
                             linearDamping=0.0, angularDamping=0.0, restitution=0.0)
            for j in self._joints:
                p.changeDynamics(body, j, lateralFriction=prm.wheel_friction, rollingFriction=0.0,
                                 spinningFriction=0.0, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                                 restitution=0.0)
            p.setJointMotorControlArray(body, self._joints, p.VELOCITY_CONTROL, targetVelocities=[0.0, 0.0],
                                        forces=[prm.wheel_torque] * 2)
            self.bodies.append(body)
        # bound once: BulletClient resolves every attribute through __getattr__ + functools.partial
        self._get_pose = p.getBasePositionAndOrientation
        self._set_motors = p.setJointMotorControlArray
        self._step_physics = p.stepSimulation
        self._set_engine = p.setPhysicsEngineParameter
        self.x, self.y, self.theta = self._read_poses()
        self.speed = np.zeros(self.n)

    def _check_geometry(self, body):
        p = self._p
        left, right = (p.getJointInfo(body, j)[14] for j in self._joints)
        track = left[1] - right[1]
        radius = p.getCollisionShapeData(body, self._joints[0])[0][3][1]
        if abs(track - AXLE_TRACK) > 1e-6 or abs(radius - WHEEL_RADIUS) > 1e-6:
            raise ValueError(f"{self.robot.urdf}: axle track {track:.4f} m and wheel radius {radius:.4f} m, "
                             f"expected {AXLE_TRACK} and {WHEEL_RADIUS}")

    def _wheel_joints(self, body):
        p = self._p
        names = {p.getJointInfo(body, j)[1].decode(): j for j in range(p.getNumJoints(body))}
        missing = [n for n in WHEEL_JOINTS if n not in names]
        if missing:
            raise ValueError(f"{self.robot.urdf} lacks the joints {', '.join(missing)}")
        return [names[n] for n in WHEEL_JOINTS]

    def _read_poses(self):
        rows = np.array([(*pos[:2], *orn) for pos, orn in map(self._get_pose, self.bodies)])
        qx, qy, qz, qw = rows[:, 2], rows[:, 3], rows[:, 4], rows[:, 5]
        yaw = np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        c, s = np.cos(yaw), np.sin(yaw)
        cx, cy = self._com
        # base-link origin = CoM - R(yaw) @ com_offset
        x = rows[:, 0] - (c * cx - s * cy)
        y = rows[:, 1] - (s * cx + c * cy)
        return x, y, wrap_angle(yaw)

    # -- API ---------------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time (s) since the start."""
        return self.steps * self.robot.control_dt

    def force_lane_change(self, robot: int, target_lane: int):
        """Make ``robot`` change to ``target_lane`` from the next step on (see :class:`LaneBehaviour`)."""
        self._check_open()
        self.behaviour.force_lane_change(robot, target_lane)

    def step(self) -> dict:
        """One control step; returns the row recorded for it (the state before it, see the module doc)."""
        self._check_open()
        prm, b = self.robot, self.behaviour
        v, omega = b.step(self.x, self.y, self.theta, self.speed)
        row = {"t": self.time, "x": self.x, "y": self.y, "theta": self.theta, "state": b.state.copy(),
               "lane": self.track.lane_of(b.d).astype(np.int8), "target_lane": b.target.astype(np.int8),
               "speed": self.speed}
        left, right = wheel_speeds(v, omega, WHEEL_RADIUS, AXLE_TRACK, prm.max_wheel_speed)
        forces, joints, set_motors = [prm.wheel_torque] * 2, self._joints, self._set_motors
        for body, wl, wr in zip(self.bodies, left.tolist(), right.tolist()):
            set_motors(body, joints, pybullet.VELOCITY_CONTROL, targetVelocities=[wl, wr], forces=forces)
        self._set_engine(contactBreakingThreshold=prm.contact_breaking_threshold)
        try:
            for _ in range(prm.substeps):
                self._step_physics()
        finally:
            self._set_engine(contactBreakingThreshold=BULLET_CONTACT_BREAKING_THRESHOLD)
        x, y, theta = self._read_poses()
        self.speed = ((x - self.x) * np.cos(self.theta) + (y - self.y) * np.sin(self.theta)) / prm.control_dt
        self.x, self.y, self.theta = x, y, theta
        self.steps += 1
        return row

    def run(self, n_steps: int, progress: bool = False) -> dict:
        """Run ``n_steps`` control steps; per step and robot arrays (see the module docstring) plus
        ``state_names``, ``control_dt`` (s) and ``wall_time`` (s spent in this call)."""
        self._check_open()
        if not (isinstance(n_steps, (int, np.integer)) and n_steps >= 0):
            raise ValueError(f"n_steps must be an integer >= 0, got {n_steps!r}")
        T, N = int(n_steps), self.n
        out = {"t": np.empty(T), "x": np.empty((T, N)), "y": np.empty((T, N)), "theta": np.empty((T, N)),
               "state": np.empty((T, N), np.int8), "lane": np.empty((T, N), np.int8),
               "target_lane": np.empty((T, N), np.int8), "speed": np.empty((T, N))}
        steps = range(T)
        if progress:
            from tqdm.auto import tqdm
            steps = tqdm(steps, desc=f"lane sim ({N} robots)", unit="step")
        t0 = time.perf_counter()
        for t in steps:
            row = self.step()
            for key, arr in out.items():
                arr[t] = row[key]
        out["wall_time"] = time.perf_counter() - t0
        out["state_names"] = list(STATE_NAMES)
        out["control_dt"] = self.robot.control_dt
        return out



def simulate(scenario: LaneScenario, n_steps: int, progress: bool = False, **kwargs) -> dict:
    """Run ``scenario`` for ``n_steps`` control steps in a fresh :class:`LaneSimulator`."""
    with LaneSimulator(scenario, **kwargs) as sim:
        return sim.run(n_steps, progress=progress)


def real_time_factor(run: dict, control_dt: float = CONTROL_DT) -> float:
    """Simulated time over wall time of a :meth:`LaneSimulator.run` result."""
    return len(run["t"]) * control_dt / run["wall_time"]
