"""The 5-joint 3-D reacher of report R1 (section 5.1.2): the arm, its PyBullet simulation, a gymnasium env.

The arm (``assets/reacher3d.urdf``)
-----------------------------------
R1 describes the arm only in words (five joints in 3-D, a 3-D goal); its geometry is that of R1's code
lineage, the PETS ``reacher3d`` MuJoCo model cut after the forearm (``shared/reference/reacher3d.md``).
Body frames follow MuJoCo's: every joint sits at its body's origin and all bodies are axis-aligned at
``q = 0``; positions in metres, angles in radians, world frame = the model's frame.

==  ===============  ====  ==========================  ===================  =================
#   joint            axis  body origin in parent       range (rad)          damping (N m s/rad)
==  ===============  ====  ==========================  ===================  =================
0   shoulder pan     z     (0, -0.188, 0) (world)      [-2.2854, 1.714602]  10.0
1   shoulder lift    y     (0.1, 0, 0)                 [-0.5236, 1.3963]    10.0
2   upper-arm roll   x     (0, 0, 0)                   [-3.9, 0.8]          0.1
3   elbow flex       y     (0.4, 0, 0)                 [-2.3213, 0]         1.0
4   forearm roll     x     (0, 0, 0)                   unlimited            0.1
==  ===============  ====  ==========================  ===================  =================

The fingertip is ``(0.321, 0, 0)`` in the forearm-roll frame (the end of the forearm capsule); at
``q = 0`` it is at ``(0.821, -0.188, 0)``. Joint 2's body carries the upper arm and joint 4's the forearm
(rigidly, as in the MJCF). Masses and inertias are MuJoCo's ``inertiafromgeom`` of the capsules
(:data:`CAPSULES`, density 1000 kg/m^3; a capsule = cylinder + two hemispheres, exact formulas in
:func:`capsule_mass_properties`), combined per body by :func:`body_inertials`. The URDF is *generated*
from these numbers by :func:`urdf_text` (``python -m reprolib.envs.reacher`` rewrites it; a test checks
that the shipped file is current) and PyBullet loads it with ``URDF_USE_INERTIA_FROM_FILE``, so PyBullet
and the batched model of :mod:`reprolib.envs.arm_dynamics` use the same masses, centres of mass and
inertias (a test also reads them back with ``getDynamicsInfo``). URDF, not the MJCF itself: the package
ships ``*.urdf`` (pyproject package-data) and PyBullet's ``loadMJCF`` would recompute capsule inertias its
own way (and ignore damping and armature anyway). No collision shapes (the MJCF has ``contype 0``), zero
gravity.

Simulation (:class:`ReacherSim`, one PyBullet DIRECT client each)
----------------------------------------------------------------
- Time: physics step 0.01 s, 4 sub-steps per 0.04 s control step; the torque is held over the control
  step. PyBullet's ``stepSimulation`` is semi-implicit Euler (``q_dot += dt q_ddot; q += dt q_dot``), not
  the lineage's MuJoCo RK4 -- the batched model uses the same semi-implicit Euler so that the two agree.
- Torques: clipped to +-20 N m (:data:`TORQUE_LIMIT`), applied by TORQUE_CONTROL after PyBullet's default
  velocity motors are disabled.
- Damping: PyBullet's link damping (0.04 by default) and joint damping are set to 0; the MJCF's viscous
  joint damping is applied as the torque ``-b q_dot`` at every physics sub-step, from that sub-step's
  velocity (explicit, like MuJoCo's Euler).
- Armature (rotor inertia 0.04 kg m^2 on every joint, added to the diagonal of the joint-space mass
  matrix): PyBullet has none, so :class:`ReacherSim` adds it *exactly* in joint space. At each sub-step it
  reads PyBullet's own mass matrix ``M`` and bias torques ``h`` (``calculateMassMatrix``,
  ``calculateInverseDynamics`` at zero acceleration), solves ``(M + A) q_ddot = tau - b q_dot - h`` and
  applies ``tau - b q_dot - A q_ddot``; PyBullet's forward dynamics ``M q_ddot = applied - h`` then yields
  that ``q_ddot``. This is MuJoCo's armature (diagonal only, no coupling); baking it into the link
  inertias instead would also add it to the parent joints' rows. ``armature=0`` in :class:`ReacherParams`
  switches it off (and saves the two extra PyBullet calls per sub-step, about half of a step's cost).
- Joint limits (``joint_limits=True``, the lineage's ``limited="true"``; forearm roll unlimited) are
  PyBullet's own constraint (not MuJoCo's soft limits): a one-sided velocity constraint, active once a
  joint has reached or passed its limit at the start of a sub-step, that stops the motion into the limit
  and pushes a shallow overshoot (< 0.04 rad) back at 0.2 x overshoot / dt; a joint can overshoot by up
  to one sub-step's motion. Its impulses use PyBullet's mass matrix, which has no armature. The batched
  model reproduces this rule exactly (:mod:`reprolib.envs.arm_dynamics`); ``joint_limits=False`` removes
  the constraints in both (here by widening the limits to +-1e9 rad). Note that the reset distribution
  (``q ~ U(-0.01, 0.01)``) puts the elbow (range [-2.3213, 0]) on or past its upper limit half the time.
- PyBullet's joint-speed clamp (100 rad/s by default) is raised to 1e4 rad/s: the lightly damped roll
  joints have a terminal speed of 20 / 0.1 = 200 rad/s under full torque.

Environment ``reprolib/Reacher3d-v0``
-------------------------------------
- Action: ``Box(-1, 1, (5,), float32)``, the normalised joint torques: the torque is ``20 N m * a`` (a
  finite action outside the box is clipped to it; a non-finite or wrongly shaped one raises ValueError).
- Observation: R1's 21-dim state ``[cos q (5), sin q (5), goal (3), q_dot (5), goal - tip (3)]``
  (:func:`observation`), ``Box(21,)`` float64: cos/sin within +-1, goal within +-2 m (:data:`GOAL_BOUND`;
  a goal beyond it is refused), ``q_dot`` within PyBullet's raised speed clamp +-1e4 rad/s, ``goal - tip``
  within +-3.01 m. R1's text says ``goal - tip``; the lineage's code stores ``tip - goal``: we follow
  R1's text.
- Reward: ``-||tip - goal|| - ctrl_cost_weight ||a||^2`` with ``tip`` after the step and ``a`` the
  *normalised, clipped* action (``ctrl_cost_weight = 0.01``). The lineage penalises the action it is
  given, which there is the torque in N m: the same torque costs 400 times less here
  (``ctrl_cost_weight = 4`` reproduces the lineage's penalty in torque units).
- Start: ``reset(seed=...)`` draws ``q, q_dot ~ U(-0.01, 0.01)^5`` and ``goal ~ U(-0.5, 0.5)^3`` (m);
  ``options={"goal": (3,), "q": (5,), "q_dot": (5,)}`` fixes any of them.
- End: never terminated; truncated after ``horizon`` control steps (default 250 = 10 s, R1 section
  5.2.1; also the registered TimeLimit).
- ``info``: ``tip`` (m), ``distance`` (m), ``torque`` (N m, applied before damping), ``q``, ``q_dot``.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pybullet

from reprolib.envs.bullet import BulletSimulation
from reprolib.envs.registry import register

URDF_PATH = Path(__file__).resolve().parent / "assets" / "reacher3d.urdf"
N_JOINTS = 5
JOINT_NAMES = ("shoulder_pan", "shoulder_lift", "upper_arm_roll", "elbow_flex", "forearm_roll")
BODY_NAMES = ("shoulder_pan_link", "shoulder_lift_link", "upper_arm_roll_link", "elbow_flex_link",
              "forearm_roll_link")
JOINT_AXES = np.array([[0.0, 0, 1], [0, 1, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0]])
# joint i's origin in body i-1's frame (joint 0: in the world frame)
JOINT_OFFSETS = np.array([[0.0, -0.188, 0], [0.1, 0, 0], [0, 0, 0], [0.4, 0, 0], [0, 0, 0]])
TIP_OFFSET = np.array([0.321, 0.0, 0.0])   # fingertip in the forearm-roll frame
JOINT_LOWER = np.array([-2.2854, -0.5236, -3.9, -2.3213, -np.inf])
JOINT_UPPER = np.array([1.714602, 1.3963, 0.8, 0.0, np.inf])
DAMPING = np.array([10.0, 10.0, 0.1, 1.0, 0.1])   # N m s/rad
ARMATURE = 0.04                                    # kg m^2, every joint
DENSITY = 1000.0                                   # kg/m^3 (MuJoCo's default)
TORQUE_LIMIT = 20.0                                # N m
PHYSICS_DT = 0.01                                  # s
SUBSTEPS = 4                                       # physics steps per control step
HORIZON = 250                                      # control steps (R1 section 5.2.1)
CTRL_COST_WEIGHT = 0.01
RESET_NOISE = 0.01
GOAL_RANGE = 0.5
OBS_DIM = 21
ACTION_ALLOWED = "5 finite normalised torques (clipped to [-1, 1], x 20 N m)"
GOAL_BOUND = 2.0                                   # m, |goal coordinate| allowed (observation bound)
REACH = 1.01                                       # m, > |fingertip| anywhere (0.188 + 0.821)
MAX_JOINT_VELOCITY = 1e4                           # rad/s, PyBullet's clamp raised (see module doc)
# capsules (from, to, radius) in each body's frame: MJCF geoms of the body and its rigidly fixed children
CAPSULES = (
    (((0, 0, -0.4), (0, 0, 0.2), 0.1),),                                  # shoulder pan
    (((0, -0.1, 0), (0, 0.1, 0), 0.1),),                                  # shoulder lift
    (((-0.1, 0, 0), (0.1, 0, 0), 0.02), ((0, 0, 0), (0.4, 0, 0), 0.06)),  # upper-arm roll + upper arm
    (((0, -0.02, 0), (0, 0.02, 0), 0.06),),                               # elbow flex
    (((-0.1, 0, 0), (0.1, 0, 0), 0.02), ((0, 0, 0), (0.321, 0, 0), 0.05)),  # forearm roll + forearm
)


@dataclasses.dataclass(frozen=True)
class ReacherParams:
    """Simulation parameters shared by :class:`ReacherSim` and :class:`~reprolib.envs.arm_dynamics.ArmBatch`."""

    physics_dt: float = PHYSICS_DT
    substeps: int = SUBSTEPS
    torque_limit: float = TORQUE_LIMIT
    damping: tuple = tuple(DAMPING)
    armature: float = ARMATURE
    joint_limits: bool = True

    def __post_init__(self):
        if not (self.physics_dt > 0 and self.torque_limit > 0):
            raise ValueError(f"physics_dt and torque_limit must be > 0, got {self.physics_dt}, {self.torque_limit}")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ValueError(f"substeps must be an int >= 1, got {self.substeps!r}")
        d = np.asarray(self.damping, dtype=float)
        if d.shape != (N_JOINTS,) or not np.all(np.isfinite(d)) or np.any(d < 0):
            raise ValueError(f"damping must be 5 finite values >= 0, got {self.damping!r}")
        object.__setattr__(self, "damping", tuple(float(v) for v in d))
        if not (math.isfinite(self.armature) and self.armature >= 0):
            raise ValueError(f"armature must be finite and >= 0, got {self.armature}")

    @property
    def control_dt(self) -> float:
        return self.physics_dt * self.substeps


# -- geometry ----------------------------------------------------------------------------------------
def capsule_mass_properties(p0, p1, radius: float, density: float = DENSITY):
    """Mass (kg), centre (3,) and inertia about the centre (3, 3) of a solid capsule from ``p0`` to ``p1``.

    A cylinder of length ``h = |p1 - p0|`` and two hemispherical caps of radius ``r`` (MuJoCo's capsule):
    axial ``I_a = m_c r^2 / 2 + m_s 2 r^2 / 5``, transverse ``I_t = m_c (3 r^2 + h^2) / 12 + m_s (2 r^2 / 5
    + h^2 / 4 + 3 h r / 8)`` with ``m_c = rho pi r^2 h``, ``m_s = rho 4/3 pi r^3`` (both caps together;
    the last term is each cap's own inertia shifted to the capsule centre, exact).
    """
    p0, p1 = np.asarray(p0, dtype=float), np.asarray(p1, dtype=float)
    if not (radius > 0 and density > 0):
        raise ValueError(f"radius and density must be > 0, got {radius}, {density}")
    d = p1 - p0
    h = float(np.linalg.norm(d))
    r = float(radius)
    m_c = density * math.pi * r * r * h
    m_s = density * 4.0 / 3.0 * math.pi * r ** 3
    i_axial = m_c * r * r / 2 + m_s * 2 * r * r / 5
    i_trans = m_c * (3 * r * r + h * h) / 12 + m_s * (2 * r * r / 5 + h * h / 4 + 3 * h * r / 8)
    u = d / h if h > 0 else np.array([0.0, 0.0, 1.0])
    inertia = i_trans * np.eye(3) + (i_axial - i_trans) * np.outer(u, u)
    return m_c + m_s, 0.5 * (p0 + p1), inertia


def body_inertials(capsules=CAPSULES, density: float = DENSITY):
    """Per-body ``masses (5,)``, ``coms (5, 3)`` (body frame) and ``inertias (5, 3, 3)`` about the COM.

    Each body's capsules are combined with the parallel-axis theorem (MuJoCo's ``inertiafromgeom``).
    """
    masses, coms, inertias = [], [], []
    for geoms in capsules:
        parts = [capsule_mass_properties(p0, p1, r, density) for p0, p1, r in geoms]
        m = sum(p[0] for p in parts)
        c = sum(p[0] * p[1] for p in parts) / m
        inertia = np.zeros((3, 3))
        for mi, ci, ii in parts:
            r = ci - c
            inertia += ii + mi * (r @ r * np.eye(3) - np.outer(r, r))
        masses.append(m)
        coms.append(c)
        inertias.append(inertia)
    return np.array(masses), np.array(coms), np.array(inertias)


def _fmt(x: float) -> str:
    return repr(float(x))


def urdf_text() -> str:
    """The URDF of the arm, generated from :data:`JOINT_OFFSETS`, :data:`CAPSULES` and :func:`body_inertials`."""
    masses, coms, inertias = body_inertials()
    lines = [
        '<?xml version="1.0"?>',
        "<!--",
        "  The 5-joint 3-D reacher of R1 (section 5.1.2), after its code lineage's PETS reacher3d MuJoCo arm",
        "  cut after the forearm. GENERATED by `python -m reprolib.envs.reacher` from the constants of",
        "  reprolib/envs/reacher.py (do not edit by hand; a test checks that this file is current).",
        "  Link frames are MuJoCo's body frames (joint at the origin); inertials are MuJoCo's inertiafromgeom",
        "  of the capsules (density 1000 kg/m^3), exact. Load with URDF_USE_INERTIA_FROM_FILE. No joint",
        "  damping and no armature here: reprolib.envs.reacher.ReacherSim applies both (see its docstring).",
        "  No collision shapes (MJCF contype 0). The visual capsules are the MJCF geoms.",
        "-->",
        '<robot name="reacher3d">',
        '  <material name="arm"><color rgba="0.6 0.6 0.6 1"/></material>',
        '  <link name="base">',
        ('    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0"/>'
         '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>'),
        '  </link>',
    ]
    parents = ("base",) + BODY_NAMES[:-1]
    for i in range(N_JOINTS):
        I = inertias[i]
        lines += [
            f'  <link name="{BODY_NAMES[i]}">',
            "    <inertial>",
            f'      <origin xyz="{_fmt(coms[i][0])} {_fmt(coms[i][1])} {_fmt(coms[i][2])}" rpy="0 0 0"/>',
            f'      <mass value="{_fmt(masses[i])}"/>',
            (f'      <inertia ixx="{_fmt(I[0, 0])}" ixy="{_fmt(I[0, 1])}" ixz="{_fmt(I[0, 2])}" '
             f'iyy="{_fmt(I[1, 1])}" iyz="{_fmt(I[1, 2])}" izz="{_fmt(I[2, 2])}"/>'),
            "    </inertial>",
        ]
        for p0, p1, r in CAPSULES[i]:
            p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
            mid, d = 0.5 * (p0 + p1), p1 - p0
            rpy = {0: "0 1.5707963267948966 0", 1: "1.5707963267948966 0 0", 2: "0 0 0"}[int(np.argmax(np.abs(d)))]
            lines += [
                "    <visual>",
                f'      <origin xyz="{_fmt(mid[0])} {_fmt(mid[1])} {_fmt(mid[2])}" rpy="{rpy}"/>',
                f'      <geometry><capsule radius="{_fmt(r)}" length="{_fmt(np.linalg.norm(d))}"/></geometry>',
                '      <material name="arm"/>',
                "    </visual>",
            ]
        lines.append("  </link>")
        kind = "continuous" if not np.isfinite(JOINT_LOWER[i]) else "revolute"
        o, a = JOINT_OFFSETS[i], JOINT_AXES[i]
        lines += [
            f'  <joint name="{JOINT_NAMES[i]}" type="{kind}">',
            f'    <parent link="{parents[i]}"/>',
            f'    <child link="{BODY_NAMES[i]}"/>',
            f'    <origin xyz="{_fmt(o[0])} {_fmt(o[1])} {_fmt(o[2])}" rpy="0 0 0"/>',
            f'    <axis xyz="{_fmt(a[0])} {_fmt(a[1])} {_fmt(a[2])}"/>',
        ]
        if kind == "revolute":
            lines.append(f'    <limit lower="{_fmt(JOINT_LOWER[i])}" upper="{_fmt(JOINT_UPPER[i])}" '
                         f'effort="{_fmt(TORQUE_LIMIT)}" velocity="{_fmt(MAX_JOINT_VELOCITY)}"/>')
        lines.append("  </joint>")
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def write_urdf(path: Path | str = URDF_PATH) -> Path:
    """(Re)write the arm's URDF (:func:`urdf_text`) to ``path``."""
    path = Path(path)
    path.write_text(urdf_text())
    return path


# -- kinematics, observation, reward -------------------------------------------------------------------
def _check_array(name: str, value, last: int, allowed: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {allowed}, got {value!r}") from None
    if arr.ndim == 0 or arr.shape[-1] != last:
        raise ValueError(f"{name} must be {allowed}, got shape {arr.shape}: {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite ({allowed}), got {value!r}")
    return arr


def _check_vector(name: str, value, n: int, allowed: str) -> np.ndarray:
    """``value`` as a finite float vector of shape ``(n,)``, else ValueError naming it and what is allowed."""
    arr = _check_array(name, value, n, allowed)
    if arr.shape != (n,):
        raise ValueError(f"{name} must be {allowed}, got shape {arr.shape}: {value!r}")
    return arr


def _rotation_terms(axis: np.ndarray):
    """``(1 - a a^T, [a]_x, a a^T)``: a rotation about ``a`` is ``cos * first + sin * second + third`` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    aa = np.outer(axis, axis)
    return np.eye(3) - aa, k, aa


_ROTATION_TERMS = [_rotation_terms(a) for a in JOINT_AXES]


def link_frames(q):
    """World rotations ``(..., 5, 3, 3)`` and origins ``(..., 5, 3)`` of the five body frames at ``q (..., 5)``."""
    q = _check_array("q", q, N_JOINTS, "joint angles of shape (..., 5), rad")
    c, s = np.cos(q)[..., None, None], np.sin(q)[..., None, None]
    rot = np.eye(3)
    pos = np.zeros(3)
    rots, poss = [], []
    for i, (sym, k, aa) in enumerate(_ROTATION_TERMS):
        pos = pos + rot @ JOINT_OFFSETS[i]
        rot = rot @ (c[..., i, :, :] * sym + s[..., i, :, :] * k + aa)
        rots.append(rot)
        poss.append(np.broadcast_to(pos, rot.shape[:-1]))
    return np.stack(rots, axis=-3), np.stack(poss, axis=-2)


def fingertip_position(q) -> np.ndarray:
    """Forward kinematics: the fingertip (m, world frame) ``(..., 3)`` at joint angles ``q (..., 5)`` (rad)."""
    rots, poss = link_frames(q)
    return poss[..., -1, :] + rots[..., -1, :, :] @ TIP_OFFSET


def _observation_and_tip(q, q_dot, goal):
    q = _check_array("q", q, N_JOINTS, "joint angles of shape (..., 5), rad")
    q_dot = _check_array("q_dot", q_dot, N_JOINTS, "joint velocities of shape (..., 5), rad/s")
    goal = _check_array("goal", goal, 3, "a finite goal position of shape (..., 3), m")
    tip = fingertip_position(q)
    shape = np.broadcast_shapes(q.shape[:-1], q_dot.shape[:-1], goal.shape[:-1])
    parts = [np.cos(q), np.sin(q), goal, q_dot, goal - tip]
    return np.concatenate([np.broadcast_to(p, shape + p.shape[-1:]) for p in parts], axis=-1), tip


def observation(q, q_dot, goal) -> np.ndarray:
    """R1's 21-dim state ``[cos q, sin q, goal, q_dot, goal - tip]`` for ``q, q_dot (..., 5)``, ``goal (..., 3)``.

    ``goal - tip`` is R1's text (section 5.1.2); the lineage's code stores ``tip - goal``.
    """
    return _observation_and_tip(q, q_dot, goal)[0]


def reward(tip, goal, action, ctrl_cost_weight: float = CTRL_COST_WEIGHT) -> np.ndarray:
    """``-||tip - goal|| - ctrl_cost_weight ||action||^2`` (vectorised; ``action`` the normalised action)."""
    tip, goal, action = np.asarray(tip, float), np.asarray(goal, float), np.asarray(action, float)
    return -np.linalg.norm(tip - goal, axis=-1) - ctrl_cost_weight * np.sum(action * action, axis=-1)


# -- PyBullet ground truth -------------------------------------------------------------------------------
class ReacherSim(BulletSimulation):
    """The arm in its own PyBullet DIRECT client: set a state, step torques, read states and link frames."""

    def __init__(self, params: ReacherParams = ReacherParams(), urdf: Path | str = URDF_PATH):
        if not isinstance(params, ReacherParams):
            raise TypeError(f"params must be a ReacherParams, got {type(params).__name__}")
        self.params = params
        self.urdf = str(urdf)
        self._connect(pybullet.DIRECT)
        try:
            self._build()
        except Exception:
            self.close()
            raise

    def _build(self):
        p, prm = self._p, self.params
        p.resetSimulation()
        p.setGravity(0, 0, 0)
        p.setPhysicsEngineParameter(fixedTimeStep=prm.physics_dt, numSubSteps=0, deterministicOverlappingPairs=1)
        self.body = p.loadURDF(self.urdf, [0, 0, 0], useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE)
        names = {p.getJointInfo(self.body, j)[1].decode(): j for j in range(p.getNumJoints(self.body))}
        missing = [n for n in JOINT_NAMES if n not in names]
        if missing:
            raise ValueError(f"{self.urdf} lacks joints {', '.join(missing)}")
        self.joints = [names[n] for n in JOINT_NAMES]
        for j in [-1] + self.joints:
            p.changeDynamics(self.body, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                             maxJointVelocity=MAX_JOINT_VELOCITY)
        if not prm.joint_limits:
            for j in self.joints:
                p.changeDynamics(self.body, j, jointLowerLimit=-1e9, jointUpperLimit=1e9)
        p.setJointMotorControlArray(self.body, self.joints, p.VELOCITY_CONTROL, targetVelocities=[0.0] * N_JOINTS,
                                    forces=[0.0] * N_JOINTS)
        self._damping = np.asarray(prm.damping)
        self.set_state(np.zeros(N_JOINTS), np.zeros(N_JOINTS))

    def set_state(self, q, q_dot):
        """Put the arm at joint angles ``q`` (rad) and velocities ``q_dot`` (rad/s), both ``(5,)``."""
        self._check_open()
        q = _check_vector("q", q, N_JOINTS, "5 finite joint angles, rad")
        q_dot = _check_vector("q_dot", q_dot, N_JOINTS, "5 finite joint velocities, rad/s")
        for j, qi, vi in zip(self.joints, q, q_dot):
            self._p.resetJointState(self.body, j, float(qi), float(vi))

    def state(self):
        """``(q, q_dot)``, each ``(5,)``."""
        self._check_open()
        states = self._p.getJointStates(self.body, self.joints)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def mass_matrix(self, q) -> np.ndarray:
        """PyBullet's joint-space mass matrix ``(5, 5)`` at ``q`` (rigid bodies only, no armature)."""
        self._check_open()
        return np.array(self._p.calculateMassMatrix(self.body, [float(v) for v in q]))

    def bias_torques(self, q, q_dot) -> np.ndarray:
        """PyBullet's inverse dynamics at zero acceleration: the Coriolis/centrifugal torques ``(5,)``."""
        self._check_open()
        return np.array(self._p.calculateInverseDynamics(self.body, [float(v) for v in q], [float(v) for v in q_dot],
                                                         [0.0] * N_JOINTS))

    def step(self, torque):
        """Hold ``torque`` (N m, ``(5,)``, clipped to the limit) for one control step; returns ``(q, q_dot)``."""
        self._check_open()
        p, prm = self._p, self.params
        tau = np.clip(_check_vector("torque", torque, N_JOINTS, "5 finite joint torques, N m"),
                      -prm.torque_limit, prm.torque_limit)
        armature = prm.armature
        for _ in range(prm.substeps):
            q, q_dot = self.state()
            applied = tau - self._damping * q_dot
            if armature > 0:
                M = self.mass_matrix(q)
                h = self.bias_torques(q, q_dot)
                q_ddot = np.linalg.solve(M + armature * np.eye(N_JOINTS), applied - h)
                applied = applied - armature * q_ddot
            p.setJointMotorControlArray(self.body, self.joints, p.TORQUE_CONTROL, forces=applied.tolist())
            p.stepSimulation()
        return self.state()

    def link_frames(self):
        """World rotations ``(5, 3, 3)`` and origins ``(5, 3)`` of the body (URDF link) frames, from PyBullet."""
        self._check_open()
        rots, poss = [], []
        for st in self._p.getLinkStates(self.body, self.joints, computeForwardKinematics=True):
            poss.append(st[4])
            rots.append(np.array(self._p.getMatrixFromQuaternion(st[5])).reshape(3, 3))
        return np.array(rots), np.array(poss)

    def fingertip(self) -> np.ndarray:
        """The fingertip (m, world frame) from PyBullet's forearm-roll link frame."""
        rots, poss = self.link_frames()
        return poss[-1] + rots[-1] @ TIP_OFFSET


# -- environment ------------------------------------------------------------------------------------------
class Reacher3dEnv(gym.Env):
    """The arm reaching for a 3-D goal; see the module docstring for spaces, reward, start, end."""

    metadata = {"render_modes": []}

    def __init__(self, horizon: int = HORIZON, ctrl_cost_weight: float = CTRL_COST_WEIGHT,
                 params: ReacherParams = ReacherParams(), reset_noise: float = RESET_NOISE,
                 goal_range: float = GOAL_RANGE):
        if not (isinstance(horizon, (int, np.integer)) and horizon >= 1):
            raise ValueError(f"horizon must be an int >= 1 (control steps), got {horizon!r}")
        for name, v in (("ctrl_cost_weight", ctrl_cost_weight), ("reset_noise", reset_noise),
                        ("goal_range", goal_range)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        self.horizon, self.ctrl_cost_weight = int(horizon), float(ctrl_cost_weight)
        self.reset_noise, self.goal_range = float(reset_noise), float(goal_range)
        self.sim = ReacherSim(params)
        self.params = params
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(N_JOINTS,), dtype=np.float32)
        if self.goal_range > GOAL_BOUND:
            raise ValueError(f"goal_range must be <= {GOAL_BOUND} m (the observation bound), got {goal_range}")
        high = np.r_[np.ones(2 * N_JOINTS), np.full(3, GOAL_BOUND), np.full(N_JOINTS, MAX_JOINT_VELOCITY),
                     np.full(3, GOAL_BOUND + REACH)]
        self.observation_space = gym.spaces.Box(-high, high, dtype=np.float64)
        self.goal = None
        self.steps = 0

    def _obs(self):
        q, q_dot = self.sim.state()
        return observation(q, q_dot, self.goal)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        options = {} if options is None else dict(options)
        unknown = sorted(set(options) - {"goal", "q", "q_dot"})
        if unknown:
            raise ValueError(f"unknown reset options {unknown}; allowed: goal, q, q_dot")
        rng, n = self.np_random, self.reset_noise
        q = rng.uniform(-n, n, N_JOINTS)
        q_dot = rng.uniform(-n, n, N_JOINTS)
        goal = rng.uniform(-self.goal_range, self.goal_range, 3)
        if "goal" in options:
            allowed = f"a goal position of shape (3,), m, each coordinate within +-{GOAL_BOUND}"
            goal = _check_array("goal", options["goal"], 3, allowed)
            if goal.shape != (3,) or np.any(np.abs(goal) > GOAL_BOUND):
                raise ValueError(f"goal must be {allowed}, got {options['goal']!r}")
        if "q" in options:
            q = _check_vector("q", options["q"], N_JOINTS, "5 finite joint angles, rad")
        if "q_dot" in options:
            q_dot = _check_vector("q_dot", options["q_dot"], N_JOINTS, "5 finite joint velocities, rad/s")
        self.goal = goal.astype(float)
        self.sim.set_state(q, q_dot)
        self.steps = 0
        return self._obs(), {}

    def step(self, action):
        if self.goal is None:
            raise RuntimeError("call reset() before step()")
        a = np.clip(_check_vector("action", action, N_JOINTS, ACTION_ALLOWED), -1.0, 1.0)
        torque = a * self.params.torque_limit
        q, q_dot = self.sim.step(torque)
        obs, tip = _observation_and_tip(q, q_dot, self.goal)
        r = float(reward(tip, self.goal, a, self.ctrl_cost_weight))
        self.steps += 1
        info = {"tip": tip, "distance": float(np.linalg.norm(tip - self.goal)), "torque": torque, "q": q, "q_dot": q_dot}
        return obs, r, False, self.steps >= self.horizon, info

    def close(self):
        self.sim.close()
        super().close()


register("reprolib/Reacher3d-v0", f"{__name__}:Reacher3dEnv", max_episode_steps=HORIZON)

if __name__ == "__main__":
    print(write_urdf())
