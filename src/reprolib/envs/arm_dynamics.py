"""Batched rigid-body dynamics of the 5-joint reacher (:mod:`reprolib.envs.reacher`) for policy search.

Many arms are stepped at once with NumPy, with the *same* model, integrator and joint-limit rule as the
PyBullet simulation :class:`~reprolib.envs.reacher.ReacherSim`, so that a rollout here is, to round-off,
a rollout there:

- Model: the five bodies' masses, centres of mass and inertias of
  :func:`~reprolib.envs.reacher.body_inertials` (the numbers the URDF is generated from; the tests read
  them back from PyBullet's ``getDynamicsInfo``), the joint axes and offsets of ``reacher.py``; no gravity.
- Dynamics: ``(M(q) + A) q_ddot = tau - b q_dot - h(q, q_dot)``. The bias torques ``h`` (Coriolis and
  centrifugal) come from the recursive Newton-Euler algorithm at zero acceleration, the joint-space mass
  matrix ``M`` from the composite-rigid-body algorithm, both in body coordinates; ``A = armature * 1``
  (0.04 kg m^2 on the diagonal only, MuJoCo's rotor inertia, which ``ReacherSim`` adds the same way) and
  ``b`` the viscous joint damping; the 5x5 system is solved by an unrolled Cholesky factorisation.
- Integrator: PyBullet's ``stepSimulation``, semi-implicit Euler ``q_dot += dt q_ddot; q += dt q_dot`` at
  ``dt = 0.01 s``, 4 sub-steps per 0.04 s control step, the clipped torque held over the control step and
  the damping torque taken from each sub-step's velocity.
- Joint limits (``params.joint_limits``, on by default as in the env): PyBullet's constraint, reproduced
  as measured on pybullet 3.2.7. A limit row is active in a sub-step when the joint *starts* it at or past
  the limit (so a joint overshoots by up to one sub-step's motion). The row asks the joint velocity
  towards the free side to be at least ``0.2 * overshoot / dt`` (``LIMIT_ERP``) for an overshoot under
  0.04 rad, at least 0 for a deeper one (PyBullet then only stops it: its split-impulse threshold);
  impulses are one-sided and capped at 100 N m s, act through the rigid-body ``M^-1`` (PyBullet's
  constraint solver does not know our armature), and are found by projected Gauss-Seidel with PyBullet's
  schedule: rows in joint order (1, 0, 3, 2), sweeps alternating backwards/forwards starting backwards,
  at most 50 sweeps, each arm stopping after the first sweep whose largest squared row-velocity change is
  <= 1e-7. Against PyBullet this agrees to ~1e-14 rad/s per sub-step given the same state (30 random
  states with 1-4 joints past a limit, and 100 control steps driven into two or three limits: 1e-13 rad).
  One caveat: a joint *resting* on a limit sits there to round-off, and whether it starts the next
  sub-step at (+1e-18, active) or inside (-1e-18, free for one sub-step) depends on the last bit of the
  arithmetic, which PyBullet and NumPy do in different orders; such a flip gives a ~1e-2 rad difference.
  ``params.joint_limits=False`` drops the limits on both sides.

Agreement (``tests/test_reacher.py``): one control step from mid-range states, 200 random states and
torques: max |dq| 1.8e-15 rad, |dq_dot| 6e-14 rad/s. 250 control steps of smooth random torques
(amplitudes <= 3 N m), limits off, 50 arms: joint-angle errors median 2e-16 rad, 99 % 1.8e-14, max
8.9e-14 rad (PyBullet against itself started 1e-12 rad apart: median 1e-12 rad). Under the lineage's
PID policies (full torque, spinning roll joints) the closed loop is chaotic: PyBullet against itself
started 1e-12 rad apart ends radians apart within 250 steps, and so does this model -- compare such
rollouts in distribution, not trajectory by trajectory.

Implementation: arrays are ``(B, 5)`` (``B`` arms) at the API and ``(5, B)`` inside (each joint's quantity
a contiguous row). The algorithms are written once, generically, over 3-vectors and 3x3 matrices whose
entries are rows or Python floats (the model's constants); the helpers ``_mul``/``_add`` fold the
constant zeros and ones of the coordinate axes, offsets and diagonal inertias. Each algorithm is *traced*
once into a tape of NumPy ufunc calls (``_Program``: common subexpressions shared, buffers reused by
liveness) that replays on whole batches with preallocated outputs: 615 ufunc calls per sub-step. That
replay is the reference (``ArmBatch(backend="numpy")``). The default, ``backend="compiled"``, turns the same
tape into scalar code compiled by numba (``_compiled``, cached on disk), one loop over arms that runs a whole
control step per arm -- sub-steps, limit rows, ``M^-1``'s columns and the sweeps (``_sweep_arm``) -- in
registers, bit-identical to the replay (tested). It took 4 generations of 50 depth-1 policy searches
(1 600 arms) from 14.7 s to 7.4 s (one core, beside another job); an arm
resting on its limits costs about 5x a free one (the sweeps). Speed:
``benchmarks/reacher_batched_rollout.py`` (``reports/benchmarks/reacher_batched_rollout.json``).
"""
from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import sys
import threading
import types
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np

from reprolib.envs import reacher
from reprolib.envs.reacher import N_JOINTS, ReacherParams

# PyBullet's joint-limit constraint (btMultiBodyJointLimitConstraint with PyBullet's solver defaults), as measured
LIMIT_ITERATIONS = 50       # at most this many projected Gauss-Seidel sweeps (PyBullet's numSolverIterations)
LIMIT_RESIDUAL = 1e-7       # an arm stops after a sweep whose largest squared row-velocity change is below this
LIMIT_ROW_ORDER = (1, 0, 3, 2)  # PyBullet's order of the limit rows (its constraint sort; found by matching)
LIMIT_ERP = 0.2             # shallow overshoot: pushed back at ERP * overshoot / dt
LIMIT_DEEP = 0.04           # rad: a deeper overshoot is only stopped (split-impulse threshold), not pushed back
LIMIT_MAX_IMPULSE = 100.0   # N m s per row and sub-step
BACKENDS = ("compiled", "numpy")   # ArmBatch: the compiled arm (default) or the NumPy tape replay (its reference)


# -- constant-folding arithmetic on rows (ndarrays) and model constants (floats) -------------------------
def _mul(a, b):
    if isinstance(a, float):
        if a == 0.0:
            return 0.0
        if isinstance(b, float):
            return a * b
        if a == 1.0:
            return b
        if a == -1.0:
            return -b
        return a * b
    if isinstance(b, float):
        if b == 0.0:
            return 0.0
        if b == 1.0:
            return a
        if b == -1.0:
            return -a
    return a * b


def _add(a, b):
    if isinstance(a, float) and a == 0.0:
        return b
    if isinstance(b, float) and b == 0.0:
        return a
    return a + b


def _sub(a, b):
    if isinstance(b, float) and b == 0.0:
        return a
    if isinstance(a, float) and a == 0.0:
        return -b
    return a - b


def _sum(*terms):
    out = 0.0
    for t in terms:
        out = _add(out, t)
    return out


def _vadd(u, v):
    return tuple(_add(a, b) for a, b in zip(u, v))


def _vscale(s, v):
    return tuple(_mul(s, a) for a in v)


def _cross(u, v):
    return (_sub(_mul(u[1], v[2]), _mul(u[2], v[1])),
            _sub(_mul(u[2], v[0]), _mul(u[0], v[2])),
            _sub(_mul(u[0], v[1]), _mul(u[1], v[0])))


def _dot(u, v):
    return _sum(*(_mul(a, b) for a, b in zip(u, v)))


def _matvec(m, v):
    """``m @ v`` for a 3x3 ``m`` (rows of entries)."""
    return tuple(_dot(row, v) for row in m)


def _matTvec(m, v):
    """``m.T @ v``."""
    return tuple(_sum(*(_mul(m[k][c], v[k]) for k in range(3))) for c in range(3))


def _const_vec(v):
    return tuple(float(x) for x in v)


def _const_mat(m):
    return tuple(tuple(float(x) for x in row) for row in m)


def _rotation(axis, c, s):
    """Rows of the rotation about the constant unit ``axis`` by the angle with cosine/sine rows ``c, s``."""
    ax = [float(a) for a in axis]
    k = ((0.0, -ax[2], ax[1]), (ax[2], 0.0, -ax[0]), (-ax[1], ax[0], 0.0))
    rows = []
    for r in range(3):
        row = []
        for col in range(3):
            aa = ax[r] * ax[col]
            row.append(_sum(_mul(c, (1.0 if r == col else 0.0) - aa), _mul(s, k[r][col]), aa))
        rows.append(tuple(row))
    return tuple(rows)


def _rotate_sym(R, J):
    """``R J R^T`` for a symmetric 3x3 ``J`` (entries rows/floats)."""
    RJ = tuple(tuple(_sum(*(_mul(R[r][k], J[k][col]) for k in range(3))) for col in range(3)) for r in range(3))
    out = [[0.0] * 3 for _ in range(3)]
    for r in range(3):
        for col in range(r, 3):
            out[r][col] = out[col][r] = _sum(*(_mul(RJ[r][k], R[col][k]) for k in range(3)))
    return tuple(tuple(row) for row in out)


class _Model:
    """The arm's constants as floats, in the layout of the algorithms below."""

    def __init__(self):
        masses, coms, inertias = reacher.body_inertials()
        self.axes = [_const_vec(a) for a in reacher.JOINT_AXES]
        self.offsets = [_const_vec(o) for o in reacher.JOINT_OFFSETS]   # offsets[0] only moves the arm (FK)
        self.masses = [float(m) for m in masses]
        self.coms = [_const_vec(c) for c in coms]
        self.inertias = [_const_mat(i) for i in inertias]
        # inertia of each body about its own origin (joint): I_c + m (|c|^2 1 - c c^T)
        self.inertias_origin = []
        self.first_moments = []
        for m, c, i in zip(masses, coms, inertias):
            self.inertias_origin.append(_const_mat(i + m * (c @ c * np.eye(3) - np.outer(c, c))))
            self.first_moments.append(_const_vec(m * c))


_MODEL = _Model()


def _sqrt(x):
    return x.tape.sqrt(x) if isinstance(x, _Node) else np.sqrt(x)


def _cos(x):
    return x.tape.cos(x) if isinstance(x, _Node) else np.cos(x)


def _sin(x):
    return x.tape.sin(x) if isinstance(x, _Node) else np.sin(x)


def _rotations(c, s):
    """Rows of each joint's rotation ``R_i`` (child coordinates -> parent coordinates)."""
    return [_rotation(_MODEL.axes[i], c[i], s[i]) for i in range(N_JOINTS)]


def _bias(R, qd):
    """Recursive Newton-Euler at zero joint acceleration: the torques ``h(q, q_dot)`` (list of 5 rows)."""
    md = _MODEL
    w = dw = acc = (0.0, 0.0, 0.0)          # parent's angular velocity, angular and origin acceleration
    forces, torques = [], []
    for i in range(N_JOINTS):
        r = md.offsets[i] if i > 0 else (0.0, 0.0, 0.0)   # the base is fixed: its offset moves nothing
        # origin acceleration of body i (the point r of the parent), in the parent's frame, then rotated
        acc_parent = _vadd(acc, _vadd(_cross(dw, r), _cross(w, _cross(w, r))))
        axis_rate = _vscale(qd[i], md.axes[i])
        w_i = _vadd(_matTvec(R[i], w), axis_rate)
        dw_i = _vadd(_matTvec(R[i], dw), _cross(w_i, axis_rate))
        acc_i = _matTvec(R[i], acc_parent)
        c, I = md.coms[i], md.inertias[i]
        acc_c = _vadd(acc_i, _vadd(_cross(dw_i, c), _cross(w_i, _cross(w_i, c))))
        f = _vscale(md.masses[i], acc_c)
        n = _vadd(_matvec(I, dw_i), _cross(w_i, _matvec(I, w_i)))
        forces.append(f)
        torques.append(_vadd(n, _cross(c, f)))          # about the body origin
        w, dw, acc = w_i, dw_i, acc_i
    h = [None] * N_JOINTS
    F = N = (0.0, 0.0, 0.0)
    for i in reversed(range(N_JOINTS)):
        if i < N_JOINTS - 1:
            Fc = _matvec(R[i + 1], F)
            Nc = _vadd(_matvec(R[i + 1], N), _cross(md.offsets[i + 1], Fc))
        else:
            Fc = Nc = (0.0, 0.0, 0.0)
        F = _vadd(forces[i], Fc)
        N = _vadd(torques[i], Nc)
        h[i] = _dot(md.axes[i], N)
    return h


def _mass_matrix(R):
    """Composite-rigid-body algorithm: the upper triangle ``{(i, j): row}`` (i <= j) of the rigid ``M(q)``."""
    md = _MODEL
    mass = [0.0] * N_JOINTS
    moment = [None] * N_JOINTS     # composite first moment about body i's origin, body-i coordinates
    inertia = [None] * N_JOINTS    # composite inertia about body i's origin, body-i coordinates
    for i in reversed(range(N_JOINTS)):
        m, hm, J = md.masses[i], md.first_moments[i], md.inertias_origin[i]
        if i < N_JOINTS - 1:
            mc, r = mass[i + 1], md.offsets[i + 1]
            hc = _matvec(R[i + 1], moment[i + 1])          # child's first moment about ITS origin
            Jc = _rotate_sym(R[i + 1], inertia[i + 1])
            rr = _dot(r, r)
            rh = _dot(r, hc)
            Jn = [[None] * 3 for _ in range(3)]
            for a in range(3):
                for b in range(a, 3):
                    shift = _sub(_mul(mc, (rr if a == b else 0.0) - r[a] * r[b]),
                                 _add(_mul(r[a], hc[b]), _mul(hc[a], r[b])))
                    if a == b:
                        shift = _add(shift, _mul(2.0, rh))
                    Jn[a][b] = Jn[b][a] = _sum(J[a][b], Jc[a][b], shift)
            J = tuple(tuple(row) for row in Jn)
            hm = _vadd(hm, _vadd(hc, _vscale(mc, r)))
            m = m + mc
        mass[i], moment[i], inertia[i] = m, hm, J
    M = {}
    for j in range(N_JOINTS):
        a = md.axes[j]
        L = _matvec(inertia[j], a)        # angular momentum about origin j of composite j, unit rate
        P = _cross(a, moment[j])          # its linear momentum
        M[(j, j)] = _dot(a, L)
        for i in reversed(range(j)):
            P = _matvec(R[i + 1], P)
            L = _vadd(_matvec(R[i + 1], L), _cross(md.offsets[i + 1], P))
            M[(i, j)] = _dot(md.axes[i], L)
    return M


def _cholesky_solve(M, armature: float, rhs):
    """Solve ``(M + armature I) x = rhs`` for the upper triangle ``M`` and rows ``rhs`` (unrolled Cholesky)."""
    n = N_JOINTS
    L = {}
    inv_diag = [None] * n
    for j in range(n):
        d = _add(M[(j, j)], armature)
        for k in range(j):
            d = _sub(d, _mul(L[(j, k)], L[(j, k)]))
        inv_diag[j] = 1.0 / _sqrt(d)
        for i in range(j + 1, n):
            v = M[(j, i)]
            for k in range(j):
                v = _sub(v, _mul(L[(i, k)], L[(j, k)]))
            L[(i, j)] = _mul(v, inv_diag[j])
    y = [None] * n
    for i in range(n):
        v = rhs[i]
        for k in range(i):
            v = _sub(v, _mul(L[(i, k)], y[k]))
        y[i] = _mul(v, inv_diag[i])
    x = [None] * n
    for i in reversed(range(n)):
        v = y[i]
        for k in range(i + 1, n):
            v = _sub(v, _mul(L[(k, i)], x[k]))
        x[i] = _mul(v, inv_diag[i])
    return x


def _fingertip_rows(R):
    """Forward kinematics on rows: the fingertip (3 rows, world frame) from the joint rotations ``R``."""
    md = _MODEL
    tip = _const_vec(reacher.TIP_OFFSET)
    for i in reversed(range(N_JOINTS)):
        tip = _vadd(_matvec(R[i], tip), md.offsets[i])
    return tip


# -- tracing: record an algorithm once as a tape of NumPy ufunc calls, replay it on batches --------------------
class _Node:
    """A traced value: operators record ufunc calls on the tape (constant folding stays in the helpers)."""

    __slots__ = ("index", "tape")
    __array_ufunc__ = None   # keep NumPy from treating nodes as object arrays

    def __init__(self, tape, index):
        self.tape, self.index = tape, index

    def __add__(self, other):
        return self.tape.op(np.add, self, other)

    __radd__ = __add__

    def __mul__(self, other):
        return self.tape.op(np.multiply, self, other)

    __rmul__ = __mul__

    def __sub__(self, other):
        return self.tape.op(np.subtract, self, other)

    def __rsub__(self, other):
        return self.tape.op(np.subtract, other, self)

    def __truediv__(self, other):
        return self.tape.op(np.divide, self, other)

    def __rtruediv__(self, other):
        return self.tape.op(np.divide, other, self)

    def __neg__(self):
        return self.tape.op(np.negative, self)


class _Tape:
    def __init__(self, n_inputs: int):
        self.ops = []                       # (ufunc, args): args are node indices (int) or floats
        self.n_inputs = n_inputs
        self.inputs = [_Node(self, i) for i in range(n_inputs)]
        self._seen = {}

    def op(self, ufunc, *args):
        if ufunc is np.add or ufunc is np.multiply:   # commutative: canonical order for sharing
            args = tuple(sorted(args, key=lambda a: (0, a) if isinstance(a, float) else (1, a.index)))
        key = (ufunc,) + tuple(("c", a) if isinstance(a, float) else ("n", a.index) for a in args)
        if key not in self._seen:
            refs = tuple(a if isinstance(a, float) else a.index for a in args)
            self.ops.append((ufunc, refs))
            self._seen[key] = _Node(self, self.n_inputs + len(self.ops) - 1)
        return self._seen[key]

    def sqrt(self, x):
        return self.op(np.sqrt, x)

    def cos(self, x):
        return self.op(np.cos, x)

    def sin(self, x):
        return self.op(np.sin, x)


class _Program:
    """A traced function of ``n_inputs`` rows replayed with preallocated buffers (one set per batch size)."""

    def __init__(self, fn, n_inputs: int):
        tape = _Tape(n_inputs)
        outputs = fn(tape, tape.inputs)
        # liveness: the last instruction reading each node; outputs live to the end
        last = {}
        for k, (_, refs) in enumerate(tape.ops):
            for r in refs:
                if not isinstance(r, float):
                    last[r] = k
        out_nodes = [o.index for o in outputs if not isinstance(o, float)]
        for o in out_nodes:
            last[o] = len(tape.ops)
        slot_of, free, n_slots = {}, [], 0
        code = []
        for k, (ufunc, refs) in enumerate(tape.ops):
            node = n_inputs + k
            args = []
            for r in refs:
                args.append(("c", r) if isinstance(r, float) else
                            ("i", r) if r < n_inputs else ("s", slot_of[r]))
            for r in {r for r in refs if not isinstance(r, float) and r >= n_inputs}:
                if last.get(r) == k:
                    free.append(slot_of[r])
            if node not in last:           # dead value (never read): skip it
                continue
            if free:
                slot = free.pop()
            else:
                slot, n_slots = n_slots, n_slots + 1
            slot_of[node] = slot
            code.append((ufunc, args, slot))
        self.n_inputs, self.n_slots = n_inputs, n_slots
        self.n_ops = len(code)
        # register file: inputs, then slots, then constants
        consts = sorted({v for _, args, _ in code for kind, v in args if kind == "c"})
        cidx = {v: n_inputs + n_slots + j for j, v in enumerate(consts)}
        self._consts = consts

        def ref(kind, v):
            return v if kind == "i" else n_inputs + v if kind == "s" else cidx[v]
        self._code = []
        for u, args, s in code:
            refs = [ref(*a) for a in args]
            self._code.append((u, refs[0], refs[1] if len(refs) > 1 else -1, n_inputs + s))
        self._outputs = [o if isinstance(o, float) else
                         (("i", o.index) if o.index < n_inputs else ("s", slot_of[o.index])) for o in outputs]
        self._buffers = {}

    def __call__(self, inputs):
        """Run on ``n_inputs`` rows of equal length; returns the output rows (views of internal buffers
        for outputs that are not inputs: consume them before the next call)."""
        B = inputs[0].shape[0]
        key = (B, threading.get_ident())       # each thread replays into its own buffers
        bufs = self._buffers.get(key)
        if bufs is None:
            if len(self._buffers) > 8:
                self._buffers.clear()
            bufs = self._buffers[key] = [np.empty(B) for _ in range(self.n_slots)]
        regs = list(inputs) + bufs + self._consts
        for ufunc, a, b, out in self._code:
            if b < 0:
                ufunc(regs[a], out=regs[out])
            else:
                ufunc(regs[a], regs[b], out=regs[out])
        res = []
        for o in self._outputs:
            if isinstance(o, float):
                res.append(np.full(B, o))
            else:
                kind, v = o
                res.append(regs[v] if kind == "i" else regs[self.n_inputs + v])
        return res


# -- compiling: the same tape as scalar code, one loop over arms ---------------------------------------------
# Why by hand: the tape replay above calls ~615 ufuncs per sub-step on short rows, so a policy search spends
# its time in NumPy's per-call overhead and in memory traffic between the calls; numba compiles straight-line
# scalar code, but nothing turns a recorded tape into it, hence this small generator. Every tape instruction
# becomes one scalar operation in the same order (IEEE +, -, *, /, sqrt; math.cos / math.sin are the C
# library's, as NumPy's float64 cos / sin are on this build; no fastmath), so the compiled arm is
# bit-identical to the replay (tested: ``test_compiled_arm_is_bit_identical_to_the_numpy_replay``).
_SCALAR_OPS = {np.add: "{} + {}", np.subtract: "{} - {}", np.multiply: "{} * {}", np.divide: "{} / {}",
               np.negative: "-{}", np.sqrt: "math.sqrt({})", np.cos: "math.cos({})", np.sin: "math.sin({})"}


def _compiled(program: _Program, name: str):
    """``program`` compiled: a module with the scalar function ``name(x0, ..., x{n-1}) -> tuple of its
    outputs`` and ``batch(x (n, B), y (n_outputs, B))``, which applies it arm by arm.

    The source goes to a module file named after its hash in :func:`kernel_cache_dir`, so that numba's
    on-disk cache serves every later process (typing and compiling it takes seconds, and a policy search
    starts fresh worker processes every round); where that folder cannot be written it is compiled in memory.
    """
    n, n_slots = program.n_inputs, program.n_slots

    def ref(r):
        if r < n:
            return f"x{r}"
        if r < n + n_slots:
            return f"r{r}"
        return f"({program._consts[r - n - n_slots]!r})"
    jit = '@numba.njit(cache=True, nogil=True, error_model="numpy")'
    lines = ["import math", "import numba", "", "", jit, f"def {name}({', '.join(f'x{i}' for i in range(n))}):"]
    for ufunc, a, b, out in program._code:
        lines.append(f"    r{out} = " + _SCALAR_OPS[ufunc].format(*[ref(r) for r in (a, b) if r >= 0]))
    outs = [repr(o) if isinstance(o, float) else f"x{o[1]}" if o[0] == "i" else f"r{n + o[1]}"
            for o in program._outputs]
    lines += [f"    return ({', '.join(outs)},)", "", "", jit, "def batch(x, y):", "    for b in range(x.shape[1]):",
              f"        o = {name}({', '.join(f'x[{i}, b]' for i in range(n))})"]
    lines += [f"        y[{k}, b] = o[{k}]" for k in range(len(outs))]
    source = "\n".join(lines) + "\n"
    module_name = f"_reprolib_arm_kernel_{name}_{hashlib.sha256(source.encode()).hexdigest()[:16]}"
    if module_name in sys.modules:
        return sys.modules[module_name]
    try:
        path = kernel_cache_dir() / f"{module_name}.py"
        if not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
            tmp.write_text(source)
            os.replace(tmp, path)             # atomic: a concurrent worker sees the whole file or none
        spec = importlib.util.spec_from_file_location(module_name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[module_name] = module     # numba's cache finds a function's module by name
        spec.loader.exec_module(module)
    except OSError:                           # no cache folder: compiled in memory, for this process only
        module = types.ModuleType(module_name)
        sys.modules[module_name] = module
        exec(compile(source.replace("cache=True", "cache=False"), f"<{module_name}>", "exec"),  # noqa: S102
             module.__dict__)
    return module


def kernel_cache_dir() -> Path:
    """Where the generated kernels and numba's cache of them live: ``$REPROLIB_KERNEL_CACHE`` or
    ``~/.cache/reprolib/arm_kernels`` (a file name is the hash of its source, so stale files are never read)."""
    return Path(os.environ.get("REPROLIB_KERNEL_CACHE") or Path.home() / ".cache" / "reprolib" / "arm_kernels")


def _substeps_fn(params: ReacherParams, substeps: int, mass_matrix: bool):
    """The traced function of ``substeps`` physics steps: inputs ``q, q_dot, tau`` (15 rows).

    Outputs ``q, q_dot`` after the steps (10 rows) or, with ``mass_matrix`` (one step, for the joint
    limits), the free velocities (5 rows) and the upper triangle of the rigid ``M`` at the start (15 rows).
    """
    dt, armature = float(params.physics_dt), float(params.armature)
    damping = [float(b) for b in params.damping]

    def fn(tape, rows):
        q, qd, tau = list(rows[:5]), list(rows[5:10]), rows[10:15]
        for _ in range(substeps):
            R = _rotations([_cos(x) for x in q], [_sin(x) for x in q])
            h = _bias(R, qd)
            M = _mass_matrix(R)
            rhs = [_sub(_sub(tau[i], _mul(damping[i], qd[i])), h[i]) for i in range(N_JOINTS)]
            qdd = _cholesky_solve(M, armature, rhs)
            qd = [_add(qd[i], _mul(dt, qdd[i])) for i in range(N_JOINTS)]
            if mass_matrix:
                return qd + [M[(i, j)] for i in range(N_JOINTS) for j in range(i, N_JOINTS)]
            q = [_add(q[i], _mul(dt, qd[i])) for i in range(N_JOINTS)]
        return q + qd
    return fn


def _kinematics_fn(tape, q):
    """Traced: ``cos q (5), sin q (5), tip (3)`` from ``q`` (5 rows)."""
    c, s = [_cos(x) for x in q], [_sin(x) for x in q]
    return c + s + list(_fingertip_rows(_rotations(c, s)))


def _mass_bias_fn(tape, rows):
    """Traced: the upper triangle of ``M`` (15 rows) and ``h`` (5 rows) from ``q, q_dot`` (10 rows)."""
    q, qd = rows[:5], rows[5:10]
    R = _rotations([_cos(x) for x in q], [_sin(x) for x in q])
    M = _mass_matrix(R)
    return [M[(i, j)] for i in range(N_JOINTS) for j in range(i, N_JOINTS)] + _bias(R, qd)


def _column_fn(j: int):
    """Traced: column ``j`` of ``M^-1`` (5 rows) from the upper triangle of ``M`` (15 rows), by a Cholesky solve."""
    def fn(tape, rows):
        return _cholesky_solve(dict(zip(_UPPER, rows)), 0.0, [1.0 if i == j else 0.0 for i in range(N_JOINTS)])
    return fn


_PROGRAMS = {}


def _program(key, make):
    if key not in _PROGRAMS:
        fn, n_inputs = make()
        _PROGRAMS[key] = _Program(fn, n_inputs)
    return _PROGRAMS[key]


_UPPER = [(i, j) for i in range(N_JOINTS) for j in range(i, N_JOINTS)]


def _rows(x, name: str, B=None):
    """``(B, 5)`` (or ``(5,)``) input -> contiguous ``(5, B)`` float64 array, validated."""
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 1:
        arr = arr[None]
    if arr.ndim != 2 or arr.shape[1] != N_JOINTS or (B is not None and arr.shape[0] != B):
        want = f"({B}, 5)" if B is not None else "(B, 5)"
        raise ValueError(f"{name} must have shape {want}, got {np.shape(x)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got non-finite values in {name}")
    return np.ascontiguousarray(arr.T)


# Compiled because the sweeps are sequential per arm (each row reads the velocities the previous row changed,
# each arm stops at its own sweep): vectorised over arms in NumPy they were 75 % of a policy search's time in
# ~100 small ufunc calls per sub-step. No library solves this PyBullet-specific schedule. The arithmetic is
# the NumPy version's, operation for operation (no fastmath), so results are bit-identical to it.
@numba.njit(cache=True, nogil=True)
def _sweep_arm(v, joint, sign, active, target, cols, acc, iterations, tol, max_impulse):  # pragma: no cover
    """Projected Gauss-Seidel on one arm's limit rows (module docstring); its velocities ``v (5,)`` updated in place.

    Row ``r`` (PyBullet's order) acts on joint ``joint[r]`` with ``sign[r]`` (+1 lower, -1 upper limit) where
    ``active[r]``, asking ``sign * v_j >= target[r]``; ``cols[j]`` is column ``j`` of ``M^-1`` (5,);
    ``acc`` is scratch space of at least ``len(joint)`` entries (the accumulated impulses).
    """
    n_rows = joint.shape[0]
    acc[:n_rows] = 0.0
    for it in range(iterations):
        residual = 0.0
        for step in range(n_rows):
            r = step if it % 2 else n_rows - 1 - step
            if not active[r]:
                continue
            j = joint[r]
            c_jj = cols[j, j]
            new = acc[r] + (target[r] - sign[r] * v[j]) / c_jj
            new = min(max(new, 0.0), max_impulse) if new == new else new
            d = new - acc[r]
            acc[r] += d
            sd = sign[r] * d
            for i in range(5):
                v[i] += cols[j, i] * sd
            change = d * c_jj
            change = change * change
            if change > residual or change != change:
                residual = change
        if not residual > tol:
            break


@numba.njit(cache=True, nogil=True)
def _limit_sweeps(v, joint, sign, mask, target, cols, iterations, tol, max_impulse):  # pragma: no cover (compiled)
    """:func:`_sweep_arm` on ``k`` arms: ``v (5, k)`` updated in place, ``mask, target (n_rows, k)``,
    ``cols (5, 5, k)``."""
    acc = np.zeros(joint.shape[0])
    for a in range(v.shape[1]):
        _sweep_arm(v[:, a], joint, sign, mask[:, a], target[:, a], cols[:, :, a], acc, iterations, tol, max_impulse)


def _compiled_limit_step(free, columns, params: ReacherParams):
    """One compiled control step with the joint limits: ``step(q, q_dot, tau, q_out, q_dot_out)`` on ``(5, B)``
    rows (``tau`` clipped). Per arm and sub-step it does what :meth:`ArmBatch._chunk_step` does with NumPy:
    the free velocities and ``M`` (``free``, the traced sub-step), the active limit rows in PyBullet's order,
    ``M^-1``'s columns (``columns``) and the sweeps where a row is active, then ``q += dt v``."""
    substeps, dt = params.substeps, float(params.physics_dt)
    order = np.array(LIMIT_ROW_ORDER, dtype=np.int64)
    lower, upper = reacher.JOINT_LOWER.astype(float), reacher.JOINT_UPPER.astype(float)
    n_max = 2 * len(LIMIT_ROW_ORDER)
    erp, deep, iterations, tol, cap = LIMIT_ERP, LIMIT_DEEP, LIMIT_ITERATIONS, LIMIT_RESIDUAL, LIMIT_MAX_IMPULSE

    @numba.njit(nogil=True, error_model="numpy")
    def step(q, qd, tau, q_out, qd_out):  # pragma: no cover (compiled)
        x, v, m, cols = np.empty(5), np.empty(5), np.empty(15), np.empty((5, 5))
        row_j, row_s, row_t = np.empty(n_max, np.int64), np.empty(n_max), np.empty(n_max)
        active, acc = np.ones(n_max, np.bool_), np.empty(n_max)
        for b in range(q.shape[1]):
            for i in range(5):
                x[i], v[i] = q[i, b], qd[i, b]
            for _ in range(substeps):
                o = free(x[0], x[1], x[2], x[3], x[4], v[0], v[1], v[2], v[3], v[4],
                         tau[0, b], tau[1, b], tau[2, b], tau[3, b], tau[4, b])
                for i in range(5):
                    v[i] = o[i]
                for k in range(15):
                    m[k] = o[5 + k]
                n = 0
                for j in order:
                    for sign in (1.0, -1.0):
                        p = x[j] - lower[j] if sign > 0 else upper[j] - x[j]
                        if p <= 0:
                            row_j[n], row_s[n] = j, sign
                            row_t[n] = -erp * p / dt if p > -deep else 0.0
                            n += 1
                if n > 0:
                    c = columns(m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8], m[9], m[10], m[11], m[12],
                                m[13], m[14])
                    for k in range(25):
                        cols[k // 5, k % 5] = c[k]
                    _sweep_arm(v, row_j[:n], row_s[:n], active[:n], row_t[:n], cols, acc, iterations, tol, cap)
                for i in range(5):
                    x[i] = x[i] + dt * v[i]
            for i in range(5):
                q_out[i, b], qd_out[i, b] = x[i], v[i]
    return step


def _columns_fn(tape, rows):
    """Traced: all five columns of ``M^-1`` (25 rows, column by column) from the upper triangle of ``M``."""
    return [x for j in range(N_JOINTS) for x in _column_fn(j)(tape, rows)]


_KERNELS = {}


def _kernel(key, make):
    """A compiled kernel, built once per process (compiling takes seconds; generated code cannot use numba's cache)."""
    if key not in _KERNELS:
        _KERNELS[key] = make()
    return _KERNELS[key]


class ArmBatch:
    """``B`` reacher arms stepped at once; see the module docstring for the model and the integrator.

    The algorithms are traced once per parameter set into programs (``_Program``); ``backend`` runs them
    compiled (``"compiled"``, the default; the first arm of a process compiles for a few seconds) or as
    the NumPy replay (``"numpy"``, the reference), with bit-identical results. ``chunk`` arms at a time
    keep the working set in cache. ``threads > 1`` steps the chunks in Python threads (both backends
    release the GIL; results are identical; no gain was measured on the 2 shared, loaded cores, hence the
    default 1).
    """

    def __init__(self, params: ReacherParams = ReacherParams(), chunk: int = 8192, threads: int = 1,
                 backend: str = "compiled"):
        if not isinstance(params, ReacherParams):
            raise TypeError(f"params must be a ReacherParams, got {type(params).__name__}")
        for name, v in (("chunk", chunk), ("threads", threads)):
            if not (isinstance(v, (int, np.integer)) and v >= 1):
                raise ValueError(f"{name} must be an int >= 1, got {v!r}")
        if backend not in BACKENDS:
            raise ValueError(f"unknown backend {backend!r}; allowed: {', '.join(BACKENDS)}")
        self.params, self.chunk, self.threads, self.backend = params, int(chunk), int(threads), backend
        self._pool = None
        self._lower = reacher.JOINT_LOWER[:, None]
        self._upper = reacher.JOINT_UPPER[:, None]
        if params.joint_limits:
            self._free = _program((params, 1, True), lambda: (_substeps_fn(params, 1, True), 15))
            for j in range(N_JOINTS):
                _program(("column", j), lambda j=j: (_column_fn(j), 15))
        else:
            self._steps = _program((params, params.substeps, False),
                                   lambda: (_substeps_fn(params, params.substeps, False), 15))
        if backend == "compiled":
            self._kinematics_kernel = _compiled(_program("kinematics", lambda: (_kinematics_fn, 5)), "kinematics").batch
            if params.joint_limits:
                columns = _program("columns", lambda: (_columns_fn, 15))
                self._step_kernel = _kernel(("limit_step", params), lambda: _compiled_limit_step(
                    _compiled(self._free, "free").free, _compiled(columns, "columns").columns, params))
            else:
                self._step_kernel = _compiled(self._steps, "steps").batch

    # -- joint-space quantities at the API shape (B, 5) -----------------------------------------------------
    def _mass_bias(self, q, q_dot):
        qr = _rows(q, "q")
        vr = _rows(q_dot, "q_dot", qr.shape[1])
        out = _program("mass_bias", lambda: (_mass_bias_fn, 10))(list(qr) + list(vr))
        M = np.empty((qr.shape[1], N_JOINTS, N_JOINTS))
        for (i, j), v in zip(_UPPER, out[:15]):
            M[:, i, j] = M[:, j, i] = v
        return M, np.stack(out[15:], axis=1)

    def mass_matrix(self, q) -> np.ndarray:
        """The rigid-body joint-space mass matrix ``(B, 5, 5)`` (no armature) at ``q (B, 5)``."""
        q = np.atleast_2d(np.asarray(q, dtype=float))
        return self._mass_bias(q, np.zeros_like(q))[0]

    def bias_torques(self, q, q_dot) -> np.ndarray:
        """Coriolis/centrifugal torques ``h (B, 5)``: inverse dynamics at zero acceleration."""
        return self._mass_bias(q, q_dot)[1]

    def kinematics(self, q):
        """``cos q, sin q (B, 5)`` and the fingertip ``(B, 3)`` (m, world frame) at ``q (B, 5)``."""
        qr = _rows(q, "q")
        out = _program("kinematics", lambda: (_kinematics_fn, 5))(list(qr))
        return np.stack(out[:5], axis=1), np.stack(out[5:10], axis=1), np.stack(out[10:], axis=1)

    # -- stepping (on (5, B) rows) ------------------------------------------------------------------------------
    def _limits(self, q, v, M):
        """PyBullet's joint-limit impulses (see the module docstring), applied to the velocities ``v`` in place.

        ``q, v`` are ``(5, B)`` rows, ``M`` the 15 rows of the rigid mass matrix's upper triangle.
        """
        pen_lo = q - self._lower           # <= 0: at or past the lower limit
        pen_hi = self._upper - q
        lo, hi = pen_lo <= 0, pen_hi <= 0
        arms = np.nonzero((lo | hi).any(axis=0))[0]
        if arms.size == 0:
            return
        k = arms.size
        dt = self.params.physics_dt
        rows = []                                     # (joint, sign, mask, target) in PyBullet's order
        for j in LIMIT_ROW_ORDER:
            for sign, active, pen in ((1.0, lo, pen_lo), (-1.0, hi, pen_hi)):
                mask = active[j, arms]
                if mask.any():
                    p = pen[j, arms]
                    rows.append((j, sign, mask, np.where(p > -LIMIT_DEEP, -LIMIT_ERP * p / dt, 0.0)))
        Mk = [m[arms] for m in M]
        cols = np.zeros((N_JOINTS, N_JOINTS, k))      # cols[j]: column j of M^-1 (5 rows of k), joints in use
        for j in {r[0] for r in rows}:
            cols[j] = _program(("column", j), lambda j=j: (_column_fn(j), 15))(Mk)
        v_arms = np.ascontiguousarray(v[:, arms])
        _limit_sweeps(v_arms, np.array([r[0] for r in rows], dtype=np.int64), np.array([r[1] for r in rows]),
                      np.array([r[2] for r in rows]), np.array([r[3] for r in rows]), cols,
                      LIMIT_ITERATIONS, LIMIT_RESIDUAL, LIMIT_MAX_IMPULSE)
        v[:, arms] = v_arms

    def _chunk_step(self, q, qd, tau):
        if self.backend == "compiled":
            if not self.params.joint_limits:
                out = np.empty((2 * N_JOINTS, q.shape[1]))
                self._step_kernel(np.concatenate([q, qd, tau]), out)
                return out[:N_JOINTS], out[N_JOINTS:]
            qn, vn = np.empty_like(q), np.empty_like(qd)
            self._step_kernel(q, qd, tau, qn, vn)
            return qn, vn
        if not self.params.joint_limits:
            out = self._steps(list(q) + list(qd) + list(tau))
            return np.array(out[:5]), np.array(out[5:])
        dt = self.params.physics_dt
        for _ in range(self.params.substeps):
            out = self._free(list(q) + list(qd) + list(tau))
            v = np.array(out[:5])
            self._limits(q, v, out[5:])
            q, qd = q + dt * v, v
        return q, qd

    def _control_step(self, q, qd, tau):
        """One control step on contiguous ``(5, B)`` rows (torques in N m, clipped here)."""
        lim = self.params.torque_limit
        tau = np.clip(tau, -lim, lim)
        B = q.shape[1]
        n_chunks = max(self.threads, -(-B // self.chunk))
        if n_chunks == 1 or B < 2 * n_chunks:
            return self._chunk_step(q, qd, tau)
        qn, vn = np.empty_like(q), np.empty_like(qd)
        edges = np.linspace(0, B, n_chunks + 1).astype(int)

        def run(c):
            sl = slice(edges[c], edges[c + 1])
            qn[:, sl], vn[:, sl] = self._chunk_step(*(np.ascontiguousarray(x[:, sl]) for x in (q, qd, tau)))
        if self.threads > 1:
            if self._pool is None:
                self._pool = ThreadPoolExecutor(self.threads)
            list(self._pool.map(run, range(n_chunks)))
        else:
            for c in range(n_chunks):
                run(c)
        return qn, vn

    def step(self, q, q_dot, torque):
        """One control step (``substeps`` physics steps, torque clipped and held): ``(q, q_dot)``, each ``(B, 5)``."""
        qr = _rows(q, "q")
        vr = _rows(q_dot, "q_dot", qr.shape[1])
        tr = _rows(torque, "torque", qr.shape[1])
        qr, vr = self._control_step(qr, vr, tr)
        return qr.T.copy(), vr.T.copy()


class Rollout(NamedTuple):
    """Batched trajectories of ``B`` arms over ``T`` control steps (time along axis 1).

    ``q, q_dot (B, T+1, 5)``, ``tip (B, T+1, 3)`` (m), ``observations (B, T+1, 21)``, ``actions (B, T, 5)``
    (normalised, clipped), ``rewards (B, T)``. The arrays may be strided views of one buffer. With
    ``trajectories=False`` only ``rewards`` is kept and the other fields hold the final step alone
    (``T+1`` replaced by 1, ``actions`` by the last action).
    """

    q: np.ndarray
    q_dot: np.ndarray
    tip: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    observations: np.ndarray

    @property
    def returns(self) -> np.ndarray:
        """Summed rewards per arm ``(B,)``."""
        return self.rewards.sum(axis=1)


_FRAME = reacher.OBS_DIM + N_JOINTS + 3     # rows per recorded step: observation, q, tip


def rollout(policy_fn: Callable[[np.ndarray], np.ndarray], q0, q_dot0, goal, steps: int,
            params: ReacherParams = ReacherParams(), ctrl_cost_weight: float = reacher.CTRL_COST_WEIGHT,
            arm: ArmBatch | None = None, trajectories: bool = True, policy_reads_q: bool = False) -> Rollout:
    """Roll ``B`` arms for ``steps`` control steps under ``policy_fn``, exactly as ``Reacher3dEnv`` steps.

    ``policy_fn`` maps observations ``(B, 21)`` (:func:`reprolib.envs.reacher.observation`; a strided view)
    to normalised actions ``(B, 5)``, or ``(B,)`` / ``(B, 1)`` broadcast to all five joints (the lineage's
    one-output NN); actions are clipped to [-1, 1] and scaled by the torque limit. ``q0, q_dot0`` are
    ``(B, 5)``, ``goal`` ``(B, 3)`` or ``(3,)``. Rewards are the env's (:func:`reprolib.envs.reacher.reward`:
    the tip after each step, the normalised action). ``arm`` (an :class:`ArmBatch`) overrides ``params``.
    ``trajectories=False`` keeps only the rewards and the final state (policy search: constant memory).
    ``policy_reads_q=True`` calls ``policy_fn(observations, q)`` with the joint angles ``q (B, 5)`` (rad)
    as well (a joint-space controller: the observation holds only cos q and sin q).
    """
    if not (isinstance(steps, (int, np.integer)) and steps >= 0):
        raise ValueError(f"steps must be an int >= 0, got {steps!r}")
    if not (np.isfinite(ctrl_cost_weight) and ctrl_cost_weight >= 0):
        raise ValueError(f"ctrl_cost_weight must be finite and >= 0, got {ctrl_cost_weight!r}")
    arm = ArmBatch(params) if arm is None else arm
    q = _rows(q0, "q0")
    B = q.shape[1]
    qd = _rows(q_dot0, "q_dot0", B)
    goal = np.asarray(goal, dtype=float)
    if goal.shape not in ((3,), (B, 3)) or not np.all(np.isfinite(goal)):
        raise ValueError(f"goal must be finite with shape (3,) or ({B}, 3), got shape {goal.shape}: {goal!r}")
    goal_rows = np.ascontiguousarray(np.broadcast_to(goal, (B, 3)).T)
    kin = _program("kinematics", lambda: (_kinematics_fn, 5))
    lim, w = arm.params.torque_limit, float(ctrl_cost_weight)
    n_frames = steps + 1 if trajectories else 2
    frames = np.empty((n_frames, _FRAME, B))        # per step: rows [observation (21), q (5), tip (3)]
    actions = np.empty((steps if trajectories else min(steps, 1), N_JOINTS, B))
    rewards = np.empty((steps, B))

    kin_rows = np.empty((13, B)) if arm.backend == "compiled" else None

    def record(t, q, qd):
        f = frames[t if trajectories else t % 2]
        if kin_rows is None:
            out = kin(list(q))
        else:
            arm._kinematics_kernel(q, kin_rows)
            out = kin_rows
        f[0:10] = out[:10]
        f[10:13] = goal_rows
        f[13:18] = qd
        f[26:29] = out[10:13]
        np.subtract(goal_rows, f[26:29], out=f[18:21])
        f[21:26] = q
        return f

    f = record(0, q, qd)
    for t in range(steps):
        obs = f[:reacher.OBS_DIM].T
        a = np.asarray(policy_fn(obs, f[21:26].T) if policy_reads_q else policy_fn(obs), dtype=float)
        if a.shape in ((B,), (B, 1)):
            a = np.broadcast_to(a.reshape(B, 1), (B, N_JOINTS))
        if a.shape != (B, N_JOINTS) or not np.all(np.isfinite(a)):
            raise ValueError(f"policy_fn must return finite actions of shape ({B}, 5), ({B},) or ({B}, 1), "
                             f"got shape {a.shape}")
        a_rows = actions[t if trajectories else 0]
        np.clip(a.T, -1.0, 1.0, out=a_rows)
        q, qd = arm._control_step(q, qd, a_rows * lim)
        f = record(t + 1, q, qd)
        e = f[18:21]
        rewards[t] = -np.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) - w * np.einsum("jb,jb->b", a_rows, a_rows)
    if not trajectories:
        frames = f[None]
    f = frames.transpose(2, 0, 1)                  # (B, frames, rows): views, no copy
    return Rollout(q=f[:, :, 21:26], q_dot=f[:, :, 13:18], tip=f[:, :, 26:29], actions=actions.transpose(2, 0, 1),
                   rewards=rewards.T, observations=f[:, :, :reacher.OBS_DIM])
