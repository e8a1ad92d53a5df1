"""The 5-joint 3-D reacher (R1 section 5.1.2): the model file, PyBullet ground truth, the gymnasium env, and
the batched NumPy dynamics of ``reprolib.envs.arm_dynamics`` against PyBullet."""
import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest
import scipy.integrate
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from reprolib.envs import reacher
from reprolib.envs.arm_dynamics import ArmBatch, rollout
from reprolib.envs.reacher import (
    DAMPING,
    JOINT_LOWER,
    JOINT_UPPER,
    Reacher3dEnv,
    ReacherParams,
    ReacherSim,
    body_inertials,
    capsule_mass_properties,
    fingertip_position,
    observation,
)
from reprolib.envs.registry import make, registered

ENV_ID = "reprolib/Reacher3d-v0"
FREE = ReacherParams(joint_limits=False)
RNG_SEED = 20260


@pytest.fixture(scope="module")
def sim():
    with ReacherSim() as s:
        yield s


@pytest.fixture(scope="module")
def free_sim():
    with ReacherSim(FREE) as s:
        yield s


def mid_range(rng, n, frac=0.5):
    """Joint angles in the middle ``frac`` of each range (the unlimited forearm roll: U(-pi, pi))."""
    lo = np.where(np.isfinite(JOINT_LOWER), JOINT_LOWER, -math.pi)
    hi = np.where(np.isfinite(JOINT_UPPER), JOINT_UPPER, math.pi)
    mid, half = (lo + hi) / 2, frac * (hi - lo) / 2
    return rng.uniform(mid - half, mid + half, (n, 5))


# -- the model -----------------------------------------------------------------------------------------
def test_capsule_mass_properties_match_quadrature_of_the_solid():
    rho, r, h = 1000.0, 0.05, 0.321
    # solid of revolution about z, z in [-h/2 - r, h/2 + r]: radius profile of the cylinder and the caps
    def radius(z):
        over = abs(z) - h / 2
        return r if over <= 0 else math.sqrt(max(r * r - over * over, 0.0))
    lim = (-h / 2 - r, h / 2 + r)
    pts = [-h / 2, h / 2]
    mass = rho * scipy.integrate.quad(lambda z: math.pi * radius(z) ** 2, *lim, points=pts)[0]
    i_axial = rho * scipy.integrate.quad(lambda z: math.pi * radius(z) ** 4 / 2, *lim, points=pts)[0]
    i_trans = rho * scipy.integrate.quad(lambda z: math.pi * radius(z) ** 4 / 4 + math.pi * radius(z) ** 2 * z * z,
                                         *lim, points=pts)[0]
    m, c, inertia = capsule_mass_properties((0, 0, 0), (0.321, 0, 0), r)   # along x
    assert m == pytest.approx(mass, rel=1e-9)
    np.testing.assert_allclose(c, [h / 2, 0, 0])
    np.testing.assert_allclose(np.diag(inertia), [i_axial, i_trans, i_trans], rtol=1e-8)
    assert np.count_nonzero(inertia - np.diag(np.diag(inertia))) == 0
    m_s, _, i_s = capsule_mass_properties((0, 0, 0), (0, 0, 0), 0.1)       # zero length: a sphere
    assert m_s == pytest.approx(rho * 4 / 3 * math.pi * 0.001)
    np.testing.assert_allclose(i_s, 0.4 * m_s * 0.01 * np.eye(3))
    with pytest.raises(ValueError, match="radius"):
        capsule_mass_properties((0, 0, 0), (1, 0, 0), 0.0)


def test_shipped_urdf_is_generated_from_the_constants():
    assert reacher.URDF_PATH.name == "reacher3d.urdf"       # *.urdf: shipped by pyproject's package-data
    assert reacher.URDF_PATH.read_text() == reacher.urdf_text(), \
        "assets/reacher3d.urdf is stale: run `python -m reprolib.envs.reacher`"


def test_pybullet_loads_the_masses_coms_and_inertias_of_body_inertials(sim):
    masses, coms, inertias = body_inertials()
    assert masses.sum() == pytest.approx(43.91, abs=0.01)
    p = sim._p
    for i, j in enumerate(sim.joints):
        info = p.getDynamicsInfo(sim.body, j)
        assert info[0] == pytest.approx(masses[i], rel=1e-12)
        np.testing.assert_allclose(info[2], np.diag(inertias[i]), rtol=1e-12)
        np.testing.assert_allclose(info[3], coms[i], atol=1e-12)
        np.testing.assert_allclose(info[4], [0, 0, 0, 1], atol=1e-12)      # principal axes = link axes
        np.testing.assert_allclose(inertias[i], np.diag(np.diag(inertias[i])), atol=1e-15)
        jinfo = p.getJointInfo(sim.body, j)
        assert jinfo[1].decode() == reacher.JOINT_NAMES[i]
        np.testing.assert_allclose(jinfo[13], reacher.JOINT_AXES[i])
        if np.isfinite(JOINT_LOWER[i]):
            assert (jinfo[8], jinfo[9]) == (JOINT_LOWER[i], JOINT_UPPER[i])
        else:
            assert jinfo[8] > jinfo[9]         # continuous: no limit


def test_forward_kinematics_at_zero_and_against_pybullet(sim):
    np.testing.assert_allclose(fingertip_position(np.zeros(5)), [0.821, -0.188, 0.0], atol=1e-15)
    rng = np.random.default_rng(RNG_SEED)
    qs = rng.uniform(-math.pi, math.pi, (40, 5))
    tips = fingertip_position(qs)
    assert tips.shape == (40, 3)
    rots, poss = reacher.link_frames(qs)
    for q, tip, rot, pos in zip(qs, tips, rots, poss):
        sim.set_state(q, np.zeros(5))
        np.testing.assert_allclose(tip, sim.fingertip(), atol=1e-6)
        pb_rot, pb_pos = sim.link_frames()
        np.testing.assert_allclose(pos, pb_pos, atol=1e-6)
        np.testing.assert_allclose(rot, pb_rot, atol=1e-6)
    assert fingertip_position(qs.reshape(4, 10, 5)).shape == (4, 10, 3)
    np.testing.assert_allclose(fingertip_position(qs.reshape(4, 10, 5)).reshape(40, 3), tips)
    # the forearm roll turns the forearm about its own axis: the tip does not move
    np.testing.assert_allclose(fingertip_position(qs * [1, 1, 1, 1, 0]), tips, atol=1e-15)
    _, _, batch_tips = ArmBatch().kinematics(qs)
    np.testing.assert_allclose(batch_tips, tips, atol=1e-14)


def test_observation_is_r1s_21_dim_state_with_goal_minus_tip():
    rng = np.random.default_rng(1)
    q, qd, goal = rng.uniform(-1, 1, (7, 5)), rng.uniform(-1, 1, (7, 5)), rng.uniform(-0.5, 0.5, 3)
    obs = observation(q, qd, goal)
    assert obs.shape == (7, 21)
    np.testing.assert_array_equal(obs[:, 0:5], np.cos(q))
    np.testing.assert_array_equal(obs[:, 5:10], np.sin(q))
    np.testing.assert_array_equal(obs[:, 10:13], np.broadcast_to(goal, (7, 3)))
    np.testing.assert_array_equal(obs[:, 13:18], qd)
    np.testing.assert_allclose(obs[:, 18:21], goal - fingertip_position(q), atol=1e-15)   # R1: goal - tip
    with pytest.raises(ValueError, match=r"goal must be .*shape \(\.\.\., 3\)"):
        observation(q, qd, [0.1, 0.2])
    with pytest.raises(ValueError, match="goal must be finite"):
        observation(q, qd, [0.1, np.nan, 0.0])


# -- dynamics: PyBullet ground truth and the batched model ----------------------------------------------
def test_batched_mass_matrix_and_bias_torques_equal_pybullets(free_sim):
    rng = np.random.default_rng(2)
    q, qd = rng.uniform(-3, 3, (10, 5)), rng.uniform(-4, 4, (10, 5))
    arm = ArmBatch(FREE)
    M, h = arm.mass_matrix(q), arm.bias_torques(q, qd)
    for k in range(10):
        np.testing.assert_allclose(M[k], free_sim.mass_matrix(q[k]), atol=1e-12)
        np.testing.assert_allclose(h[k], free_sim.bias_torques(q[k], qd[k]), atol=1e-11)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    assert np.abs(h).max() > 1.0                        # the velocities do produce bias torques


def forearm_inertia_about_its_axis():
    """Independent of body_inertials: axial inertia of the two capsules on the forearm-roll axis."""
    total = 0.0
    for r, length in ((0.02, 0.2), (0.05, 0.321)):
        m_cyl = 1000.0 * math.pi * r * r * length
        m_sph = 1000.0 * 4 / 3 * math.pi * r ** 3
        total += m_cyl * r * r / 2 + m_sph * 2 * r * r / 5
    return total


@pytest.mark.parametrize("armature", [0.04, 0.0])
def test_free_decay_of_the_forearm_roll_is_a_damped_rotor(armature):
    """q = (0, pi/2, 0, -pi/2, .) puts the forearm axis perpendicular to the four other joint axes: spinning
    the (axially symmetric) forearm then exerts no torque on them, so they stay still (held by the chain
    itself) and joint 4 is a lone rotor, I q'' = -b q' with I = forearm axial inertia + armature."""
    params = ReacherParams(joint_limits=False, armature=armature)
    I = forearm_inertia_about_its_axis() + armature
    b, dt, w0 = DAMPING[4], params.physics_dt, 7.0
    q0 = np.array([0.0, math.pi / 2, 0.0, -math.pi / 2, 0.3])
    qd0 = np.array([0, 0, 0, 0, w0])
    n = np.arange(1, 26) * params.substeps              # physics steps at each control step (1 s)
    with ReacherSim(params) as s:
        s.set_state(q0, qd0)
        traj = np.array([np.concatenate(s.step(np.zeros(5))) for _ in range(25)])
    rates = traj[:, 9]
    # semi-implicit Euler of the damped rotor: q_dot_n = q_dot_0 (1 - dt b / I)^n, exactly
    np.testing.assert_allclose(rates, w0 * (1 - dt * b / I) ** n, rtol=1e-10)
    # and the continuous solution q_dot_0 exp(-b t / I) within Euler's first-order error n (dt b / I)^2 / 2
    t = n * dt
    cont = w0 * np.exp(-b * t / I)
    assert np.all(np.abs(rates - cont) <= w0 * n * (dt * b / I) ** 2 / 2 + 1e-12)
    # the time constant read off the decay is the independent I
    fitted = dt * b / (1 - (rates[-1] / w0) ** (1 / n[-1]))
    assert fitted == pytest.approx(I, rel=1e-9)
    np.testing.assert_allclose(traj[:, :4], np.broadcast_to(q0[:4], (25, 4)), atol=1e-12)   # held still
    np.testing.assert_allclose(traj[:, 5:9], 0.0, atol=1e-12)
    qb, vb = q0[None], qd0[None]
    arm = ArmBatch(params)
    for k in range(25):
        qb, vb = arm.step(qb, vb, np.zeros((1, 5)))
        assert vb[0, 4] == pytest.approx(rates[k], rel=1e-12)


def test_one_control_step_from_mid_range_states_agrees_with_pybullet(sim):
    """Joint limits on but inactive (states in the middle half of each range, one 0.04 s step)."""
    rng = np.random.default_rng(3)
    n = 60
    q, qd = mid_range(rng, n), rng.uniform(-2, 2, (n, 5))
    tau = rng.uniform(-25, 25, (n, 5))                   # partly beyond the 20 N m clip
    qb, vb = ArmBatch().step(q, qd, tau)
    err_q, err_v = [], []
    for k in range(n):
        sim.set_state(q[k], qd[k])
        q1, v1 = sim.step(tau[k])
        err_q.append(np.abs(q1 - qb[k]).max())
        err_v.append(np.abs(v1 - vb[k]).max())
        assert np.all((q1 > JOINT_LOWER) & (q1 < JOINT_UPPER))   # the limits stayed inactive
    assert max(err_q) < 1e-4                            # the bound
    assert max(err_q) < 1e-10 and max(err_v) < 1e-8    # measured ~1e-15 / ~1e-13: the same integrator


def test_long_horizon_joint_angle_errors_over_250_steps(free_sim):
    """250 control steps (10 s) of moderate smooth random torques (sinusoids, amplitudes U(0, 3) N m,
    periods 1-5 s), joint limits inactive (off), 12 arms from mid-range states. Measured (pinned versions,
    50 arms): joint-angle errors median 2e-16 rad, 99th percentile 1.8e-14, max 8.9e-14 rad, i.e.
    round-off; the issue's goal is median <= 1e-2 rad. (PyBullet against itself, started 1e-12 rad apart:
    median 1e-12 rad.)"""
    rng = np.random.default_rng(4)
    n, steps = 12, 250
    q0, qd0 = mid_range(rng, n), rng.uniform(-0.5, 0.5, (n, 5))
    amp = rng.uniform(0, 3, (n, 5))
    omega = 2 * math.pi / rng.uniform(1, 5, (n, 5))
    phase = rng.uniform(0, 2 * math.pi, (n, 5))
    t = np.arange(steps) * FREE.control_dt
    tau = amp[:, None] * np.sin(omega[:, None] * t[None, :, None] + phase[:, None])   # (n, steps, 5)
    arm = ArmBatch(FREE)
    qb, vb = q0.copy(), qd0.copy()
    batch = np.empty((n, steps, 5))
    for k in range(steps):
        qb, vb = arm.step(qb, vb, tau[:, k])
        batch[:, k] = qb
    errors = np.empty((n, steps, 5))
    for i in range(n):
        free_sim.set_state(q0[i], qd0[i])
        for k in range(steps):
            errors[i, k] = np.abs(free_sim.step(tau[i, k])[0] - batch[i, k])
    assert np.median(errors) <= 1e-2                     # the goal
    assert np.percentile(errors, 99) < 1e-8              # what is measured: round-off level
    assert np.abs(batch[:, -1] - q0).max() > 1.0         # the arms did move


def limit_runs():
    return [(np.array([0.3, 0.5, -0.5, -0.3, 0.2]), np.array([5, 0, 3, 20, 0.0])),
            (np.array([1.5, 1.2, 0.5, -2.0, 0.2]), np.array([20, 20, 3, -20, 0.0]))]


@pytest.mark.parametrize("case", [0, 1])
def test_joint_limits_are_emulated_like_pybullet(sim, case):
    """Torques drive several joints onto their limits (two or three rows active at once)."""
    q0, tau = limit_runs()[case]
    arm = ArmBatch()
    sim.set_state(q0, np.zeros(5))
    qb, vb = q0[None], np.zeros((1, 5))
    engaged, err = 0, 0.0
    for _ in range(100):
        q1, v1 = sim.step(tau)
        qb, vb = arm.step(qb, vb, tau[None])
        err = max(err, np.abs(q1 - qb[0]).max(), 0.1 * np.abs(v1 - vb[0]).max())
        engaged = max(engaged, int(np.sum((q1 <= JOINT_LOWER) | (q1 >= JOINT_UPPER))))
    assert engaged >= 2
    assert err < 1e-9


def test_limit_sweeps_reach_the_target_velocity_one_sided_and_capped():
    """The compiled projected Gauss-Seidel on hand-made rows with M^-1 = 0.5 I (rows independent): a lower-limit
    row (joint 0) and an upper-limit row (joint 2, opposite sign) reach their target velocities; a joint moving
    away from its limit gets no impulse (one-sided); a too large impulse stops at LIMIT_MAX_IMPULSE."""
    from reprolib.envs.arm_dynamics import LIMIT_ITERATIONS, LIMIT_MAX_IMPULSE, LIMIT_RESIDUAL, _limit_sweeps
    c = 0.5
    cols = np.zeros((5, 5, 3))
    cols[np.arange(5), np.arange(5)] = c
    v = np.full((5, 3), 0.3)
    v[0], v[2] = [-1.0, 2.0, -1000.0], [0.5, 0.5, 0.5]
    joint, sign = np.array([0, 2]), np.array([1.0, -1.0])
    mask = np.array([[True, True, True], [True, False, False]])
    target = np.array([[0.2, 0.2, 0.2], [0.1, 0.1, 0.1]])              # row r asks sign * v_j >= target
    _limit_sweeps(v, joint, sign, mask, target, cols, LIMIT_ITERATIONS, LIMIT_RESIDUAL, LIMIT_MAX_IMPULSE)
    assert v[0, 0] == pytest.approx(0.2) and v[2, 0] == pytest.approx(-0.1)   # both rows of arm 0 met exactly
    assert v[0, 1] == 2.0 and v[2, 1] == 0.5                                   # moving away: no impulse
    assert v[0, 2] == pytest.approx(-1000.0 + c * LIMIT_MAX_IMPULSE)           # capped impulse
    assert np.all(v[[1, 3, 4]] == 0.3)                                         # the other joints untouched


def test_compiled_arm_is_bit_identical_to_the_numpy_replay():
    """The compiled arm (the default) is generated from the traced tape the NumPy replay runs, operation for
    operation: whole rollouts agree bit for bit with the joint limits engaged (saturating policies drive
    several joints onto their limits) and without limits, and so does one step from states past the limits."""
    rng = np.random.default_rng(11)
    n = 40
    q0, qd0 = rng.uniform(-0.01, 0.01, (n, 5)), rng.uniform(-0.01, 0.01, (n, 5))
    goal = rng.uniform(-0.5, 0.5, (n, 3))
    for params, scale, damp in ((ReacherParams(), 3.0, 0.0), (FREE, 0.3, 0.1)):
        W = rng.normal(size=(21, 5))
        policy = lambda obs: scale * np.tanh(obs @ W) - damp * obs[:, 13:18]   # damped without limits: bounded
        ref = rollout(policy, q0, qd0, goal, 100, arm=ArmBatch(params, backend="numpy"))
        out = rollout(policy, q0, qd0, goal, 100, arm=ArmBatch(params))
        for field in ("q", "q_dot", "observations", "actions", "rewards"):
            np.testing.assert_array_equal(getattr(out, field), getattr(ref, field), err_msg=field)
        if params.joint_limits:
            at_limit = (ref.q <= JOINT_LOWER) | (ref.q >= JOINT_UPPER)
            assert at_limit.any(axis=(0, 1)).sum() >= 3 and at_limit.mean() > 0.05   # the limit rows did work
    q = mid_range(rng, 200)
    past = rng.random((200, 4)) < 0.5
    beyond = np.where(rng.random((200, 4)) < 0.5, JOINT_LOWER[:4] - 0.03, JOINT_UPPER[:4] + 0.03)
    q[:, :4] = np.where(past, beyond, q[:, :4])
    qd, tau = rng.uniform(-3, 3, (200, 5)), rng.uniform(-25, 25, (200, 5))
    for a, b in zip(ArmBatch().step(q, qd, tau), ArmBatch(backend="numpy").step(q, qd, tau)):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError, match="unknown backend 'torch'; allowed: compiled, numpy"):
        ArmBatch(backend="torch")


def test_compiled_kernels_are_cached_on_disk_or_compiled_in_memory(tmp_path):
    """The generated kernels go to the cache folder under the hash of their source (numba's on-disk cache
    beside them); where the folder cannot be made the same kernels are compiled in memory, same results."""
    code = f"""
import numpy as np
from reprolib.envs.arm_dynamics import ArmBatch, kernel_cache_dir
q, qd, tau = np.full((3, 5), -0.3), np.ones((3, 5)), np.full((3, 5), 20.0)
q[:, 3] = 0.01                                             # the elbow past its upper limit: the sweeps run
print(kernel_cache_dir(), repr(ArmBatch().step(q, qd, tau)[1].tolist()))
"""
    runs = {}
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    for label, folder in (("cold", tmp_path / "kernels"), ("warm", tmp_path / "kernels"), ("memory", blocker / "x")):
        env = dict(os.environ, REPROLIB_KERNEL_CACHE=str(folder))
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
        runs[label] = out.stdout.strip().splitlines()[-1]
        assert runs[label].startswith(str(folder))
    assert len({r.split(" ", 1)[1] for r in runs.values()}) == 1                       # the same velocities
    files = sorted(p.name for p in (tmp_path / "kernels").glob("*.py"))
    assert len(files) == 3 and all(f.startswith("_reprolib_arm_kernel_") for f in files)   # kinematics, free, columns
    assert any((tmp_path / "kernels" / "__pycache__").glob("*.nbi"))                    # numba's index


def test_joint_limits_off_lets_the_elbow_pass(free_sim, sim):
    q0, tau = np.array([0.0, 0.5, 0.0, -0.3, 0.0]), np.array([0, 0, 0, 20.0, 0])
    for s in (free_sim, sim):
        s.set_state(q0, np.zeros(5))
        for _ in range(20):
            q, _ = s.step(tau)
        if s is free_sim:
            assert q[3] > 0.5                              # well past the elbow's upper limit 0
        else:
            assert 0.0 <= q[3] < 0.06                      # stopped within one sub-step's overshoot
    for params, passes in ((FREE, True), (ReacherParams(), False)):
        arm, qb, vb = ArmBatch(params), q0[None], np.zeros((1, 5))
        for _ in range(20):
            qb, vb = arm.step(qb, vb, tau[None])
        assert (qb[0, 3] > 0.5) if passes else (0.0 <= qb[0, 3] < 0.06)


# -- the gymnasium env ----------------------------------------------------------------------------------
def test_env_is_registered_and_passes_both_checkers():
    assert ENV_ID in registered()
    env = make(ENV_ID)
    assert env.spec.max_episode_steps == reacher.HORIZON == 250
    with warnings.catch_warnings():
        warnings.simplefilter("error")                     # no checker warnings either
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(Reacher3dEnv(), warn=True)
    env.close()


def test_env_reset_distribution_options_reward_and_truncation():
    env = Reacher3dEnv(horizon=5)
    o1, _ = env.reset(seed=7)
    o2, _ = env.reset(seed=7)
    np.testing.assert_array_equal(o1, o2)
    qs, goals = [], []
    for seed in range(30):
        env.reset(seed=seed)
        q, qd = env.sim.state()
        qs.append(np.r_[q, qd])
        goals.append(env.goal)
    qs, goals = np.array(qs), np.array(goals)
    assert np.abs(qs).max() <= 0.01 and qs.std() > 0.003
    assert np.abs(goals).max() <= 0.5 and goals.std() > 0.15
    obs, _ = env.reset(seed=1, options={"goal": [0.1, -0.2, 0.3], "q": [0, 0.2, 0, -0.5, 0], "q_dot": np.zeros(5)})
    np.testing.assert_array_equal(obs[10:13], [0.1, -0.2, 0.3])
    np.testing.assert_allclose(obs[5:10], np.sin([0, 0.2, 0, -0.5, 0]))
    for k in range(5):
        a = np.array([0.5, -2.0, 0.1, 0.0, 1.0], dtype=np.float32)   # -2 is clipped to -1
        obs, r, terminated, truncated, info = env.step(a)
        clipped = np.clip(a, -1, 1)
        np.testing.assert_allclose(info["torque"], 20.0 * clipped)
        assert r == pytest.approx(-np.linalg.norm(info["tip"] - [0.1, -0.2, 0.3]) - 0.01 * np.sum(clipped ** 2))
        np.testing.assert_allclose(obs[18:21], [0.1, -0.2, 0.3] - info["tip"], atol=1e-15)
        assert terminated is False and truncated is (k == 4)
    env.close()


def test_env_rejects_bad_actions_goals_and_options():
    env = Reacher3dEnv()
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(5))
    env.reset(seed=0)
    for bad, pattern in (([np.nan] * 5, r"action must be finite .*\[-1, 1\]"),
                         ([1.0, 2.0, 3.0], r"action must be 5 finite .* got shape \(3,\)"),
                         (np.ones((1, 5)), r"got shape \(1, 5\)"),
                         ("fast", r"action must be .* got 'fast'")):
        with pytest.raises(ValueError, match=pattern):
            env.step(bad)
    for goal, pattern in (([0.1, np.inf, 0.0], "goal must be finite"), ([0.1, 0.2], r"shape \(2,\)"),
                          ([3.0, 0.0, 0.0], r"within \+-2.0")):
        with pytest.raises(ValueError, match=pattern):
            env.reset(options={"goal": goal})
    with pytest.raises(ValueError, match="unknown reset options.*allowed: goal, q, q_dot"):
        env.reset(options={"target": [0, 0, 0]})
    with pytest.raises(ValueError, match="horizon"):
        Reacher3dEnv(horizon=0)
    with pytest.raises(ValueError, match="damping"):
        ReacherParams(damping=(1.0, 2.0))
    env.close()


# -- batched rollouts -------------------------------------------------------------------------------------
def pd(P, D, target):
    def policy(obs):
        q = np.arctan2(obs[:, 5:10], obs[:, 0:5])
        return P * (target - q) - D * obs[:, 13:18]
    return policy


def test_rollout_reproduces_the_env_step_by_step():
    rng = np.random.default_rng(5)
    n, steps = 3, 40
    q0 = mid_range(rng, n, 0.3)
    qd0 = rng.uniform(-0.01, 0.01, (n, 5))
    goal = rng.uniform(-0.5, 0.5, (n, 3))
    P, D, target = rng.uniform(0, 1, (n, 5)), rng.uniform(0, 0.2, (n, 5)), mid_range(rng, n, 0.3)
    out = rollout(pd(P, D, target), q0, qd0, goal, steps)
    assert out.observations.shape == (n, steps + 1, 21) and out.rewards.shape == (n, steps)
    assert out.q.shape == out.q_dot.shape == (n, steps + 1, 5) and out.actions.shape == (n, steps, 5)
    env = make(ENV_ID)
    for i in range(n):
        obs, _ = env.reset(options={"q": q0[i], "q_dot": qd0[i], "goal": goal[i]})
        np.testing.assert_allclose(out.observations[i, 0], obs, atol=1e-12)
        for t in range(steps):
            a = pd(P[i:i + 1], D[i:i + 1], target[i:i + 1])(obs[None])[0]
            obs, r, *_ , info = env.step(a)
            np.testing.assert_allclose(out.observations[i, t + 1], obs, atol=1e-9)
            np.testing.assert_allclose(out.tip[i, t + 1], info["tip"], atol=1e-9)
            assert out.rewards[i, t] == pytest.approx(r, abs=1e-9)
    env.close()
    np.testing.assert_allclose(out.returns, out.rewards.sum(axis=1))
    assert np.abs(out.actions).max() <= 1.0


def test_rollout_modes_chunks_threads_and_one_output_policies_agree():
    rng = np.random.default_rng(6)
    n = 37
    q0, qd0 = rng.uniform(-0.01, 0.01, (n, 5)), rng.uniform(-0.01, 0.01, (n, 5))
    goal = rng.uniform(-0.5, 0.5, (n, 3))
    W = rng.normal(size=(21, 1))
    policy = lambda obs: np.tanh(obs @ W)
    ref = rollout(policy, q0, qd0, goal, 30)
    assert np.all(ref.actions == ref.actions[:, :, :1])
    for arm in (ArmBatch(chunk=8), ArmBatch(chunk=10, threads=2)):
        other = rollout(policy, q0, qd0, goal, 30, arm=arm)
        np.testing.assert_array_equal(other.q, ref.q)
        np.testing.assert_array_equal(other.rewards, ref.rewards)
    lean = rollout(policy, q0, qd0, goal, 30, trajectories=False)
    np.testing.assert_array_equal(lean.rewards, ref.rewards)
    np.testing.assert_array_equal(lean.q[:, 0], ref.q[:, -1])
    # the reset states put the elbow on its upper limit (0): the limit rows are exercised here
    assert (ref.q[:, :, 3] >= 0).any()
    with pytest.raises(ValueError, match=r"policy_fn must return finite actions of shape \(37, 5\)"):
        rollout(lambda obs: np.zeros((n, 3)), q0, qd0, goal, 2)
    with pytest.raises(ValueError, match=r"goal must be finite with shape \(3,\) or \(37, 3\)"):
        rollout(policy, q0, qd0, goal[:, :2], 2)
    with pytest.raises(ValueError, match=r"q_dot0 must have shape \(37, 5\)"):
        rollout(policy, q0, qd0[:3], goal, 2)
    with pytest.raises(ValueError, match="torque must be finite"):
        ArmBatch().step(q0, qd0, np.full((n, 5), np.nan))
