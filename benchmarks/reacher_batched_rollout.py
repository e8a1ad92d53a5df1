"""Batched reacher rollouts (compiled arm) versus the PyBullet env in a Python loop, same policy, same run.

Record ``reacher_batched_rollout``:
    value    = control steps/s of ``reprolib.envs.arm_dynamics.rollout`` over ``--n-arms`` arms at once
               (observations, policy, 4 physics sub-steps, rewards), default parameters (joint limits on),
               in policy-search mode (``trajectories=False``: rewards kept, constant memory)
    baseline = control steps/s of a Python loop stepping ``reprolib.envs.make("reprolib/Reacher3d-v0")``
               (PyBullet, same physics: damping torques and the exact armature treatment every sub-step)
               with the same policy evaluated one observation at a time
    goal     = ratio >= 100 (issue "R1 on the 5-joint 3-D reacher": batched rollouts for CMA-ES)
Details add the NumPy tape replay's rate on the same arms (``ArmBatch(backend="numpy")``, the reference
the compiled default is generated from, bit-identical) and the compiled / replay ratio, the physics-only
loop rates (``ReacherSim.step``, and PyBullet with damping but no armature treatment, i.e. the cheapest
PyBullet loop of this arm), the batched rate at a CMA-ES-sized population (``--population``) keeping whole
trajectories (``trajectories=True``, as dataset generation does), the batch/PyBullet agreement over the
timed env episodes, the load average and the thread count.

The policy is a PD controller towards random joint targets (gains, targets one draw per arm, as the
lineage's PID policies draw theirs), ``a = clip(P (q* - q) - D q_dot, -1, 1)`` with ``q = atan2(sin, cos)``
read from the observation. NumPy runs single-threaded (``--threads`` splits the batch over Python threads).
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np

from reprolib.envs.arm_dynamics import ArmBatch, rollout
from reprolib.envs.reacher import (
    GOAL_RANGE,
    N_JOINTS,
    RESET_NOISE,
    TORQUE_LIMIT,
    ReacherParams,
    ReacherSim,
)
from reprolib.envs.registry import make
from reprolib.pipeline.benchmark import best_time, write_benchmark


def pd_policy(P, D, target):
    """Batched PD policy on observations ``(B, 21)`` with per-arm gains/targets ``(B, 5)``."""
    def policy(obs):
        q = np.arctan2(obs[:, 5:10], obs[:, 0:5])
        return np.clip(P * (target - q) - D * obs[:, 13:18], -1.0, 1.0)
    return policy


def draw(rng, n):
    """Per-arm policy parameters and start states (the env's reset distribution)."""
    P = rng.uniform(0.0, 1.0, (n, N_JOINTS))
    D = rng.uniform(0.0, 0.2, (n, N_JOINTS))
    target = rng.uniform(-1.0, 1.0, (n, N_JOINTS))
    q0 = rng.uniform(-RESET_NOISE, RESET_NOISE, (n, N_JOINTS))
    qd0 = rng.uniform(-RESET_NOISE, RESET_NOISE, (n, N_JOINTS))
    goal = rng.uniform(-GOAL_RANGE, GOAL_RANGE, (n, 3))
    return P, D, target, q0, qd0, goal


def loop_rate(repeats, seed, horizon, episodes, params):
    """Control steps/s of the gymnasium env in a Python loop; also returns the last episodes' joint angles."""
    rng = np.random.default_rng(seed + 1)
    P, D, target, q0, qd0, goal = draw(rng, episodes)
    env = make("reprolib/Reacher3d-v0", params=params)
    qs = np.empty((episodes, horizon + 1, N_JOINTS))

    def loop():
        for e in range(episodes):
            policy = pd_policy(P[e:e + 1], D[e:e + 1], target[e:e + 1])
            obs, _ = env.reset(seed=seed + e, options={"q": q0[e], "q_dot": qd0[e], "goal": goal[e]})
            qs[e, 0] = q0[e]
            for t in range(horizon):
                obs, _, _, _, info = env.step(policy(obs[None])[0])
                qs[e, t + 1] = info["q"]

    seconds = best_time(loop, repeats)
    env.close()
    batch = rollout(pd_policy(P, D, target), q0, qd0, goal, horizon, params)
    return episodes * horizon / seconds, np.abs(batch.q - qs)


def sim_rate(repeats, seed, horizon, params):
    """Control steps/s of ``ReacherSim.step`` alone (constant random torques, no policy, no observation)."""
    rng = np.random.default_rng(seed + 2)
    tau = rng.uniform(-0.2, 0.2, (horizon, N_JOINTS)) * TORQUE_LIMIT
    with ReacherSim(params) as sim:
        def loop():
            sim.set_state(np.zeros(N_JOINTS), np.zeros(N_JOINTS))
            for t in range(horizon):
                sim.step(tau[t])
        return horizon / best_time(loop, repeats)


def main(repeats: int, seed: int, n_arms: int, population: int, horizon: int, loop_episodes: int, threads: int,
         root: str):
    params = ReacherParams()
    arm = ArmBatch(params, threads=threads)
    rng = np.random.default_rng(seed)
    rates = {}
    for key, n, keep in (("search", n_arms, False), ("population", population, True)):
        P, D, target, q0, qd0, goal = draw(rng, n)
        policy = pd_policy(P, D, target)
        rollout(policy, q0, qd0, goal, 1, arm=arm)            # trace the programs outside the timing

        def run(policy=policy, q0=q0, qd0=qd0, goal=goal, keep=keep):
            return rollout(policy, q0, qd0, goal, horizon, arm=arm, trajectories=keep)
        rates[key] = n * horizon / best_time(run, repeats)
        if key == "search":
            replay = ArmBatch(params, threads=threads, backend="numpy")
            rates["numpy_replay"] = n * horizon / best_time(
                lambda: rollout(policy, q0, qd0, goal, horizon, arm=replay, trajectories=False), repeats)
    loop, err = loop_rate(repeats, seed, horizon, loop_episodes, params)
    physics = sim_rate(repeats, seed, horizon, params)
    bare = sim_rate(repeats, seed, horizon, ReacherParams(armature=0.0))
    path = write_benchmark(
        "reacher_batched_rollout", "control-steps/s", rates["search"], loop, goal=100.0, root=root,
        n_arms=n_arms, horizon=horizon, repeats=repeats, seed=seed, threads=threads,
        loop_episodes=loop_episodes, population=population, population_trajectories_rate=rates["population"],
        population_trajectories_ratio=rates["population"] / loop,
        numpy_replay_rate=rates["numpy_replay"],
        ratio_compiled_over_numpy_replay=rates["search"] / rates["numpy_replay"],
        sim_step_loop_rate=physics, ratio_vs_sim_step_loop=rates["search"] / physics,
        bare_pybullet_loop_rate=bare, ratio_vs_bare_pybullet_loop=rates["search"] / bare,
        agreement_max_abs_q_rad=float(err.max()), agreement_median_abs_q_rad=float(np.median(err)),
        load_average=list(os.getloadavg()), cpu_count=os.cpu_count(),
        note="2 shared CPU cores, loaded by other jobs while measured",
    )
    s, pop = rates["search"], rates["population"]
    print(f"batched {s:.3g} control steps/s ({n_arms} arms, rewards only), {pop:.3g} ({population} arms, "
          f"trajectories); env loop {loop:.3g}, ReacherSim loop {physics:.3g}, bare PyBullet loop {bare:.3g}")
    print(f"ratio vs env loop {s / loop:.0f}x (goal 100x; {pop / loop:.0f}x at {population} arms with trajectories);"
          f" vs ReacherSim loop {s / physics:.0f}x; vs bare PyBullet loop {s / bare:.0f}x;"
          f" agreement max |dq| {err.max():.2g} rad; compiled / NumPy replay {s / rates['numpy_replay']:.1f}x")
    print(path)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-arms", type=int, default=8192, help="arms in the timed batched rollout")
    parser.add_argument("--population", type=int, default=800, help="a CMA-ES-sized batch, also timed")
    parser.add_argument("--horizon", type=int, default=250, help="control steps per rollout (R1: 250)")
    parser.add_argument("--loop-episodes", type=int, default=4, help="episodes of the PyBullet env loop")
    parser.add_argument("--threads", type=int, default=1, help="Python threads over batch chunks")
    parser.add_argument("--root", default=".", help="project root the record is written under")
    args = parser.parse_args()
    t0 = time.perf_counter()
    main(args.repeats, args.seed, args.n_arms, args.population, args.horizon, args.loop_episodes, args.threads,
         args.root)
    print(f"({time.perf_counter() - t0:.0f} s)")
