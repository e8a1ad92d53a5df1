"""PyBullet Ackermann car of report R3 (section 4.1), the stand-in for the V-REP "Manta", and its env.

The car (``assets/ackermann_car.urdf``)
---------------------------------------
Built to R3's numbers: wheel radius 0.09 m, track 0.35 m, wheelbase 0.6 m (checked against the loaded
URDF by :class:`CarSim`). Frame x forward, y left, z up; the chassis frame (the pose reported) is the
midpoint between the axles at axle height, and is also its centre of mass (50/50 axle load). Masses are
ours (R3 gives none): chassis 16 kg, four 1 kg wheels (solid cylinders 0.09 x 0.05 m, loaded as true
cylinders, not meshes), two 0.25 kg steering knuckles: 20.5 kg. No suspension (the Manta has one).

- Steering: each front wheel turns on its own vertical hinge through its centre; both hinges are
  position-controlled (force limit ``steer_force`` 20 Nm, speed limit ``steer_rate`` 120 deg/s, our
  choices -- R3 only says the actual steering lags the command) towards the Ackermann angles of the
  bicycle-equivalent command (:func:`ackermann_angles`: inner wheel turns more, ``cot(outer) -
  cot(inner) = track / wheelbase``; at 30 deg: inner 34.8 deg, outer 26.3 deg). The "actual steering" is
  the bicycle angle back-computed from the two hinge angles (:func:`bicycle_angle`).
- Drive: rear-wheel drive, the constant 30 Nm split equally, 15 Nm on each rear wheel (an open
  differential); the front wheels roll freely. PyBullet's default velocity motors are disabled first
  (velocity control with force 0), then each rear wheel gets ``15 - b * omega`` Nm by torque control at
  every physics step.
- Losses and friction: tyre and ground lateral friction 1.0 each (Bullet multiplies them: mu = 1,
  dry rubber); rolling and spinning friction 0; PyBullet's default link damping (0.04) switched off, so
  the only loss is the drivetrain's viscous ``b``. **Choice:** a constant torque with no
  speed-dependent loss has no top speed at all -- without ``b`` the car accelerates until PyBullet's
  joint-speed clamp (100 rad/s = 9.0 m/s), a solver artefact. The Manta's plateau comes from V-REP's
  motor model, which R3 does not give, so ``b`` is the one parameter we *identify from R3*: ``b = 15 Nm
  x 0.09 m / 3.5 m/s = 0.386 Nm s/rad`` per rear wheel (equivalently a motor whose torque falls
  linearly from 15 Nm to 0 at 38.9 rad/s). The top speed therefore matches R3 *by construction*; the
  turning radius, the acceleration and the slip are not calibrated. A realistic rolling resistance
  (c_rr ~ 0.015) would lower the top speed by only ~0.03 m/s and is left out.
- Bullet's friction is a pyramid (box) aligned with the simulator's x/y axes, not a cone: while the
  rear wheels spin at launch, a car started at 0 < |yaw| < 45 deg off an axis was turned towards it
  (0.5 rad became 0.30 rad within 1 s). :meth:`CarSim.reset` therefore always starts the car at the
  simulator's origin along +x and maps its pose to the requested (x, y, yaw) by the rigid transform of
  the flat, uniform scene (exact); launches are then straight for any yaw (1.9 mm drift in 3 s). In the
  steady full-lock circle the tyres do not saturate and the radius varies by < 0.1 mm around the lap.
- Time: physics step 1/240 s (PyBullet's default), control step 0.1 s (R3) = 24 physics steps, the
  command held over it. One client per :class:`CarSim` (``bullet_client.BulletClient``, DIRECT), so many
  cars (A3C workers) coexist. ``reset`` reloads the car body (~4 ms): ``restoreState`` was not enough
  (warm-started solver impulses leaked from one episode into the next, ~1e-5 m after one step), while a
  fresh body makes a run depend only on the reset pose and the commands (bit-identical across
  instances and histories).

Measured (:func:`measure_top_speed`, :func:`measure_turning_radius`, default params, one CPU)
--------------------------------------------------------------------------------------------
- Top speed on flat ground at 30 Nm: **3.50 m/s** (R3: 3.5; by construction of ``b``, see above),
  95 % reached after 0.9 s from rest (the launch is traction-limited: ~5.5 m/s^2, the rear wheels spin
  for the first ~0.4 s, unevenly left/right); driving straight for 10 s drifts 5 mm sideways and
  7e-5 rad in yaw.
- Steady turn at full lock (30 deg), still at the constant 30 Nm: the speed drops to 3.06 m/s (the
  steered front tyres' cornering forces point partly backwards), yaw rate 2.83 rad/s, lateral
  acceleration 8.7 m/s^2 (below mu g = 9.8, so no skid).
  Radii: rear-axle midpoint **1.04 m** (geometric ``L / tan 30 = 1.039``), chassis centre **1.08 m**
  (1.082), front-axle midpoint **1.20 m** (``L / sin 30 = 1.2``). R3's "turning radius 1.2 m" matches the
  front-axle (bicycle front wheel) radius; the radius of the rear axle is 1.04 m. Our car holds the
  geometric circle within 2 mm, i.e. it hardly slips; the Manta (suspension, V-REP tyres) may differ.
- Cost (``CarPathEnv.step``, one control step, 2 CPUs shared with other jobs): 1.3-2.1 ms (1.3 when
  quiet; ~42 us per PyBullet step x 24 plus the joint I/O and the path errors), plus ~4 ms per reset;
  ``MarinerPathEnv.step`` at 10 s (100 Euler sub-steps) takes 0.6-0.75 ms on the same machine -- the
  car costs ~2-3x the ship, not R3's 38x (no V-REP, no socket round trips).

Environment ``reprolib/CarPath-v0``
----------------------------------
Observation and reward are those of :mod:`reprolib.envs.path_following` (``MarinerPathEnv``'s, shared
through :class:`~reprolib.envs.path_following.PathFollowingEnv`), in plain SI units (``e_scale =
time_scale = 1``, Gaussian width 1 m).

- Action: ``Box(-1, 1, (1,), float64)``, the steering command ``a * 30 deg`` (clipped to the box);
  positive turns left (towards positive e).
- Observation: ``[e, e_dot, alpha, alpha_dot]`` (m, m/s, rad, rad/s), rates over the 0.1 s step.
- Reward: ``G(e) + p`` (Gaussian amplitude 2, width 1 m, or ``"uniform"``; ``p = -beta |a_t - a_{t-1}|``,
  or divided by ``dt`` with ``penalty_per="second"``, see :mod:`reprolib.envs.path_following`);
  ``max_episode_reward = 2 * 300 = 600`` (1 with ``normalize_reward=True``).
- Path: ``"straight"`` or ``"curved"`` (:mod:`reprolib.paths`, car scale), or a :class:`~reprolib.paths.Path`.
- Start (section 4.10): at the path start, U(-5, 5) m sideways (0-5 m to either side), heading U(-45,
  45) deg relative to the tangent, at rest, wheels straight; drawn from ``reset(seed=...)``;
  ``options={"offset": m, "heading": rad}`` fixes either. The car then accelerates under the constant
  torque (3.5 m/s after about 1 s).
- End: never terminated; truncated after ``episode_steps = 300`` steps (30 s; also the registered TimeLimit).
- ``info``: ``e``, ``alpha``, ``index``, ``steer_command`` and ``steer`` (commanded and actual bicycle
  steering angle, rad), ``speed`` (m/s), ``pose`` ``[x, y, yaw]``, ``G``, ``p``.
- ``close()`` disconnects the PyBullet client.
"""
from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pybullet

from reprolib.envs.bullet import BulletSimulation
from reprolib.envs import path_following as pf
from reprolib.envs.registry import register

URDF_PATH = Path(__file__).resolve().parent / "assets" / "ackermann_car.urdf"
STEER_JOINTS = ("front_left_steer_joint", "front_right_steer_joint")
DRIVE_JOINTS = ("rear_left_wheel_joint", "rear_right_wheel_joint")
FREE_JOINTS = ("front_left_wheel_joint", "front_right_wheel_joint")
WHEEL_LINKS = ("rear_left_wheel", "rear_right_wheel", "front_left_wheel", "front_right_wheel")
GRAVITY = 9.81
REPORT_TOP_SPEED = 3.5       # m/s, R3 section 4.1 (the Manta at 30 Nm)
REPORT_TURNING_RADIUS = 1.2  # m, R3 section 4.1 (at 30 deg)
# viscous drivetrain loss per rear wheel identified from R3's top speed: 15 Nm = b * (3.5 m/s / 0.09 m)
DRIVE_DAMPING = 0.5 * 30.0 * 0.09 / REPORT_TOP_SPEED


@dataclasses.dataclass(frozen=True)
class CarParams:
    """The car's parameters (SI units, angles in the unit their name says)."""

    wheel_radius: float = 0.09       # m (R3)      } geometry of the URDF: CarSim checks
    track: float = 0.35              # m (R3)      } that the loaded model matches
    wheelbase: float = 0.6           # m (R3)      }
    max_steer_deg: float = 30.0      # bicycle-equivalent steering limit (R3)
    drive_torque: float = 30.0       # Nm in all (R3), split equally: 15 Nm on each rear wheel
    drive_damping: float = DRIVE_DAMPING  # Nm s/rad on each rear wheel (drivetrain loss, see module doc)
    steer_rate: float = math.radians(120.0)   # rad/s, each steering hinge's speed limit (ours)
    steer_force: float = 20.0        # Nm, each steering hinge's position servo torque limit (ours)
    control_dt: float = 0.1          # s (R3)
    physics_dt: float = 1.0 / 240.0  # s (PyBullet's default)
    wheel_friction: float = 1.0      # lateral (Coulomb) friction of the tyres
    ground_friction: float = 1.0     # lateral friction of the ground (Bullet multiplies the two)
    rolling_friction: float = 0.0
    spinning_friction: float = 0.0
    urdf: str = str(URDF_PATH)

    def __post_init__(self):
        for name in ("wheel_radius", "track", "wheelbase", "max_steer_deg", "steer_rate", "steer_force",
                     "control_dt", "physics_dt"):
            if not getattr(self, name) > 0:
                raise ValueError(f"CarParams.{name} must be > 0, got {getattr(self, name)}")
        for name in ("drive_damping", "wheel_friction", "ground_friction", "rolling_friction",
                     "spinning_friction"):
            if getattr(self, name) < 0:
                raise ValueError(f"CarParams.{name} must be >= 0, got {getattr(self, name)}")
        if self.max_steer >= ackermann_limit(self.wheelbase, self.track):
            raise ValueError(f"max_steer_deg must be < {math.degrees(ackermann_limit(self.wheelbase, self.track)):.1f}"
                             f" for this wheelbase and track, got {self.max_steer_deg}")
        n = round(self.control_dt / self.physics_dt)
        if n < 1 or abs(n * self.physics_dt - self.control_dt) > 1e-9:
            raise ValueError(f"control_dt must be a whole multiple of physics_dt, got {self.control_dt}, "
                             f"{self.physics_dt}")

    @property
    def max_steer(self) -> float:
        return math.radians(self.max_steer_deg)

    @property
    def substeps(self) -> int:
        return int(round(self.control_dt / self.physics_dt))


def ackermann_limit(wheelbase: float, track: float) -> float:
    """Largest bicycle angle (rad) for which the inner wheel stays below 90 deg: ``atan(2 L / T)``."""
    return math.atan(2.0 * wheelbase / track)


def ackermann_angles(steer: float, wheelbase: float, track: float) -> tuple[float, float]:
    """Left and right front-wheel angles (rad) for the bicycle-equivalent angle ``steer`` (rad).

    Both wheels point at the turn centre on the rear-axle line, ``R = wheelbase / tan(steer)`` from the
    car's centre line: ``tan(left) = L tan(s) / (L - T/2 tan(s))``, ``tan(right) = L tan(s) /
    (L + T/2 tan(s))``. Positive ``steer`` turns left, so the left wheel is the inner one and turns more;
    ``cot(outer) - cot(inner) = T / L``. Needs ``|steer| < atan(2 L / T)``.
    """
    if not (wheelbase > 0 and track > 0):
        raise ValueError(f"wheelbase and track must be > 0, got {wheelbase}, {track}")
    if abs(steer) >= ackermann_limit(wheelbase, track):
        raise ValueError(f"|steer| must be < {ackermann_limit(wheelbase, track):.4f} rad, got {steer}")
    t = math.tan(steer)
    h = 0.5 * track
    return math.atan(wheelbase * t / (wheelbase - h * t)), math.atan(wheelbase * t / (wheelbase + h * t))


def bicycle_angle(left: float, right: float, wheelbase: float, track: float) -> float:
    """Bicycle-equivalent steering angle (rad) of actual wheel angles: each wheel's inverse of
    :func:`ackermann_angles`, averaged (exact when the two are in Ackermann relation)."""
    h = 0.5 * track
    tl, tr = math.tan(left), math.tan(right)
    return 0.5 * (math.atan(wheelbase * tl / (wheelbase + h * tl)) + math.atan(wheelbase * tr / (wheelbase - h * tr)))


class CarState(NamedTuple):
    """Pose of the chassis frame (wheelbase midpoint), planar speed, actual bicycle steering angle."""

    x: float
    y: float
    yaw: float
    speed: float
    steer: float


class CarSim(BulletSimulation):
    """One car on a flat plane in its own PyBullet DIRECT client."""

    def __init__(self, params: CarParams = CarParams()):
        self.params = params
        self.simulation_seconds = 0.0   # cumulative wall-clock inside stepSimulation (Table 2's "simulation")
        self._connect(pybullet.DIRECT)
        self._origin = (0.0, 0.0, 0.0, 1.0, 0.0)
        try:
            self._build()
        except Exception:
            self.close()
            raise

    # -- setup -------------------------------------------------------------------------------------
    def _build(self):
        p, prm = self._p, self.params
        p.resetSimulation()
        p.setGravity(0, 0, -GRAVITY)
        p.setPhysicsEngineParameter(fixedTimeStep=prm.physics_dt, numSubSteps=0, deterministicOverlappingPairs=1)
        plane = p.createCollisionShape(p.GEOM_PLANE)
        self.plane = p.createMultiBody(0, plane)
        p.changeDynamics(self.plane, -1, lateralFriction=prm.ground_friction, rollingFriction=0.0,
                         spinningFriction=0.0, restitution=0.0)
        self.body = None
        self._load_car()
        self._check_geometry()
        self.mass = sum(p.getDynamicsInfo(self.body, link)[0] for link in [-1] + list(range(p.getNumJoints(self.body))))

    def _load_car(self):
        """(Re)load the car at the simulator's origin, at rest; a fresh body carries no solver or contact
        state over from an earlier episode (``restoreState`` did: warm-started motor/contact impulses)."""
        p, prm = self._p, self.params
        if self.body is not None:
            p.removeBody(self.body)
        self.body = p.loadURDF(prm.urdf, [0, 0, prm.wheel_radius], useFixedBase=False,
                               flags=p.URDF_USE_IMPLICIT_CYLINDER)  # true cylinders, not meshes
        names = {}
        for j in range(p.getNumJoints(self.body)):
            info = p.getJointInfo(self.body, j)
            names[info[1].decode()] = j
            names[info[12].decode()] = j     # child link name -> its index
        missing = [n for n in STEER_JOINTS + DRIVE_JOINTS + FREE_JOINTS + WHEEL_LINKS if n not in names]
        if missing:
            raise ValueError(f"{prm.urdf} lacks {', '.join(missing)}")
        self._steer = [names[n] for n in STEER_JOINTS]
        self._drive = [names[n] for n in DRIVE_JOINTS]
        self._free = [names[n] for n in FREE_JOINTS]
        for link in [-1] + list(range(p.getNumJoints(self.body))):
            p.changeDynamics(self.body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0)
        for n in WHEEL_LINKS:
            p.changeDynamics(self.body, names[n], lateralFriction=prm.wheel_friction,
                             rollingFriction=prm.rolling_friction, spinningFriction=prm.spinning_friction,
                             restitution=0.0)
        # free the wheels of PyBullet's default velocity motors (else they act as brakes)
        p.setJointMotorControlArray(self.body, self._drive + self._free, p.VELOCITY_CONTROL,
                                    targetVelocities=[0.0] * 4, forces=[0.0] * 4)

    def _check_geometry(self):
        p, prm = self._p, self.params
        pos = {j: p.getJointInfo(self.body, j)[14] for j in self._steer + self._drive}
        (xfl, yfl, _), (xfr, yfr, _) = pos[self._steer[0]], pos[self._steer[1]]
        (xrl, yrl, _), (xrr, yrr, _) = pos[self._drive[0]], pos[self._drive[1]]
        wheelbase = 0.5 * (xfl + xfr) - 0.5 * (xrl + xrr)
        track = 0.5 * ((yfl - yfr) + (yrl - yrr))
        radius = p.getCollisionShapeData(self.body, self._drive[0])[0][3][1]
        got = {"wheelbase": wheelbase, "track": track, "wheel_radius": radius}
        bad = [f"{k} {v:.4f} (params {getattr(prm, k)})" for k, v in got.items() if abs(v - getattr(prm, k)) > 1e-6]
        if bad:
            raise ValueError(f"CarParams geometry does not match {prm.urdf}: {', '.join(bad)}")

    # -- API ---------------------------------------------------------------------------------------
    def reset(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> CarState:
        """Car at rest at (x, y) heading ``yaw`` (rad, CCW from +x), wheels on the ground, steering straight.

        Internally the car always starts at the simulator's origin heading along its +x axis and the pose
        is mapped to (x, y, yaw) by the rigid transform of the (flat, uniform) scene: Bullet's friction is
        a pyramid (box) aligned with the world axes, which, while the rear wheels spin at launch, turns a
        car started at 0 < |yaw| < 45 deg towards the nearest axis (0.5 rad became 0.30 rad in 1 s). Along
        the axis the box is symmetric, so the launch is straight whatever ``yaw`` is.
        """
        self._check_open()
        self._load_car()
        self._origin = (float(x), float(y), float(yaw), math.cos(yaw), math.sin(yaw))
        self.command = 0.0
        self._servo(0.0)
        return self.state()

    def _servo(self, steer):
        p, prm = self._p, self.params
        for j, target in zip(self._steer, ackermann_angles(steer, prm.wheelbase, prm.track)):
            p.setJointMotorControl2(self.body, j, p.POSITION_CONTROL, targetPosition=target,
                                    force=prm.steer_force, maxVelocity=prm.steer_rate)

    def step(self, steer: float) -> CarState:
        """Hold the steering command ``steer`` (rad, clipped to +-max_steer) for one control step."""
        self._check_open()
        p, prm = self._p, self.params
        self.command = float(np.clip(steer, -prm.max_steer, prm.max_steer))
        self._servo(self.command)
        tau = 0.5 * prm.drive_torque
        b = prm.drive_damping
        for _ in range(prm.substeps):
            w = [s[1] for s in p.getJointStates(self.body, self._drive)]
            p.setJointMotorControlArray(self.body, self._drive, p.TORQUE_CONTROL,
                                        forces=[tau - b * w[0], tau - b * w[1]])
            t0 = time.perf_counter()
            p.stepSimulation()
            self.simulation_seconds += time.perf_counter() - t0
        return self.state()

    def state(self) -> CarState:
        """The current :class:`CarState` (pose mapped to the frame given at :meth:`reset`)."""
        self._check_open()
        p, prm = self._p, self.params
        pos, orn = p.getBasePositionAndOrientation(self.body)
        vel, _ = p.getBaseVelocity(self.body)
        qx, qy, qz, qw = orn
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        x0, y0, yaw0, c, s = self._origin
        left, right = (js[0] for js in p.getJointStates(self.body, self._steer))
        return CarState(x0 + c * pos[0] - s * pos[1], y0 + s * pos[0] + c * pos[1],
                        (yaw0 + yaw + math.pi) % (2 * math.pi) - math.pi, math.hypot(vel[0], vel[1]),
                        bicycle_angle(left, right, prm.wheelbase, prm.track))

    def wheel_angles(self) -> tuple[float, float]:
        """Actual (left, right) front-wheel angles, rad."""
        self._check_open()
        return tuple(s[0] for s in self._p.getJointStates(self.body, self._steer))



# -- measurements -------------------------------------------------------------------------------------
def fit_circle(points):
    """Least-squares (Kasa) circle through ``points (n, 2)``: ``(cx, cy, radius)``."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise ValueError(f"points must be (n >= 3, 2), got shape {pts.shape}")
    A = np.c_[2 * pts, np.ones(len(pts))]
    (cx, cy, c), *_ = np.linalg.lstsq(A, (pts ** 2).sum(1), rcond=None)
    return float(cx), float(cy), float(math.sqrt(c + cx * cx + cy * cy))


def _drive(params: CarParams, seconds: float, steer: float):
    if not seconds > 0:
        raise ValueError(f"seconds must be > 0, got {seconds}")
    n = max(1, int(round(seconds / params.control_dt)))
    with CarSim(params) as sim:
        sim.reset()
        rows = np.array([sim.step(steer) for _ in range(n)])
    return (np.arange(1, n + 1) * params.control_dt), rows


def measure_top_speed(params: CarParams = CarParams(), seconds: float = 10.0) -> dict:
    """Drive straight from rest (steering 0, the constant drive torque) for ``seconds``.

    Returns ``top_speed`` (mean planar speed over the last second), ``t_95`` (first time at 95 % of it),
    ``lateral_drift`` (|y| at the end, m), ``yaw_drift`` (|yaw| at the end, rad) and the series ``t``,
    ``speed``, ``x``, ``y``, ``yaw`` (one value per control step).
    """
    t, rows = _drive(params, seconds, 0.0)
    speed = rows[:, 3]
    last = t > t[-1] - 1.0 - 1e-9
    top = float(speed[last].mean())
    return {"top_speed": top, "t_95": float(t[np.argmax(speed >= 0.95 * top)]),
            "lateral_drift": float(abs(rows[-1, 1])), "yaw_drift": float(abs(rows[-1, 2])),
            "t": t, "speed": speed, "x": rows[:, 0], "y": rows[:, 1], "yaw": rows[:, 2]}


def measure_turning_radius(params: CarParams = CarParams(), seconds: float = 15.0, steer: float | None = None) -> dict:
    """Drive from rest at full left lock (or ``steer`` rad) for ``seconds``; fit circles over the second half.

    Returns the steady radii of the rear-axle midpoint (``radius_rear_axle``), the chassis centre
    (``radius_center``, the pose the env tracks) and the front-axle midpoint (``radius_front_axle``), the
    steady ``speed`` and ``yaw_rate``, the slip-free geometric values for the same steering angle
    (``geometric_rear_axle = L / tan``, ``geometric_center``, ``geometric_front_axle = L / sin``), and the
    series ``t``, ``x``, ``y``, ``yaw``, ``speed_series`` (chassis-centre pose and speed per control step).
    """
    steer = params.max_steer if steer is None else float(steer)
    if steer == 0:
        raise ValueError("steer must be non-zero (a straight line has no turning radius)")
    t, rows = _drive(params, seconds, steer)
    half = t > t[-1] / 2
    if half.sum() < 3:
        raise ValueError(f"seconds too short to fit a circle, got {seconds}")
    x, y, yaw = rows[:, 0], rows[:, 1], rows[:, 2]
    h = 0.5 * params.wheelbase
    d = np.c_[np.cos(yaw), np.sin(yaw)] * h
    c = np.c_[x, y]
    L, ts = params.wheelbase, abs(math.tan(steer))
    return {
        "radius_rear_axle": fit_circle((c - d)[half])[2],
        "radius_center": fit_circle(c[half])[2],
        "radius_front_axle": fit_circle((c + d)[half])[2],
        "speed": float(rows[half, 3].mean()),
        "yaw_rate": float(np.mean(np.diff(np.unwrap(yaw[half]))) / params.control_dt),
        "geometric_rear_axle": L / ts,
        "geometric_center": math.hypot(L / ts, h),
        "geometric_front_axle": L / abs(math.sin(steer)),
        "t": t, "x": x, "y": y, "yaw": yaw, "speed_series": rows[:, 3],
    }


# -- environment --------------------------------------------------------------------------------------
class CarPathEnv(pf.PathFollowingEnv):
    """The car following a path; see the module docstring for spaces, reward, start, end."""

    def __init__(self, path="straight", reward: str = "gaussian", beta: float = 0.0,
                 width: float = pf.GAUSSIAN_WIDTH, amplitude: float = pf.AMPLITUDE, start_offset: float = 5.0,
                 start_heading_deg: float = 45.0, episode_steps: int = pf.EPISODE_STEPS,
                 normalize_reward: bool = False, params: CarParams = CarParams(), penalty_per: str = "step"):
        self._setup(path, 1.0, reward, beta, width, amplitude, 1.0, 1.0, start_offset, start_heading_deg,
                    episode_steps, normalize_reward, penalty_per)
        if not isinstance(params, CarParams):
            raise TypeError(f"params must be a CarParams, got {type(params).__name__}")
        self.params = params
        self.dt = params.control_dt
        self.sim = CarSim(params)
        self.car = None

    def _place(self, x, y, psi):
        self.car = self.sim.reset(float(x), float(y), float(psi))

    def _advance(self, a):
        sim0 = self.sim.simulation_seconds
        self.car = self.sim.step(a * self.params.max_steer)
        self.simulation_seconds += self.sim.simulation_seconds - sim0

    def _pose(self):
        return np.array([self.car.x, self.car.y]), self.car.yaw

    def _vehicle_info(self):
        return {"steer_command": self._a_prev * self.params.max_steer, "steer": self.car.steer,
                "speed": self.car.speed, "pose": np.array([self.car.x, self.car.y, self.car.yaw])}

    def close(self):
        self.sim.close()
        super().close()


register("reprolib/CarPath-v0", f"{__name__}:CarPathEnv", max_episode_steps=pf.EPISODE_STEPS)
