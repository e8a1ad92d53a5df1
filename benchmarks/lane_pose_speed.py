"""R2 part 2 speed: the pose-generator env, PPO on it and a policy's closed loop, each measured side by side in one run.

Data: the recorded runs and split of stage r2_10 (``<data-root>/data/r2/lane_runs/``,
``<data-root>/data/r2/lane_preprocessing.npz``), read with
:func:`reprolib.experiments.r2_pose_agents.load_pose_data`; the env settings (``n_envs``, ``log_std_init``,
``n_history``, ``episode_length``) are the ``r2_30_rl_agents`` section of ``--params`` (default the project's
``params.yaml``). Every env trains on the **training** scenarios, as the stage. One core: torch runs one thread
and NumPy's BLAS is pinned to one thread (environment variables set before NumPy is imported). Every random
draw (actions, env seeds, PPO) comes from ``--seed``.

Record ``lane_pose_env_steps``:
    value    = env-steps/s of :class:`~reprolib.lane.pose_env.LanePoseVecEnv` with 64 envs stepped in one
               call, ``--env-steps`` env-steps (``--env-steps`` / 64 calls), random actions uniform in the
               action box, SB3's auto-reset after every finished episode (as in training)
    baseline = env-steps/s of one ``reprolib/LanePose-v0`` made with ``reprolib.envs.make`` (gymnasium's
               wrappers: passive checker, order enforcing, TimeLimit at ``episode_length``) stepped in a Python
               loop for ``--loop-steps`` steps with the same action distribution, ``reset()`` after every
               finished episode
    goal     = ratio >= 1 (the vectorised env is faster); the issue's absolute goal, value >= 50 000
               env-steps/s, is ``goal_steps_per_s`` / ``goal_steps_per_s_met``
Details add the bare ``LanePoseEnv`` loop (no gymnasium wrappers), the training stack (``VecMonitor`` over
``ScaledActionVecEnv`` over the 64-env ``LanePoseVecEnv``, random policy-unit actions) and the mean episode
length of the timed steps (random actions leave the lane within a few steps, so resets are frequent).

Record ``lane_pose_ppo_throughput``:
    value    = wall timesteps/s of SB3 ``PPO("MlpPolicy")`` learning ``--ppo-timesteps`` on the env exactly as
               :func:`~reprolib.experiments.r2_pose_agents.train_agent` builds it (``VecMonitor`` over
               :func:`~reprolib.lane.imitation.scaled_vec_env`, ``n_envs`` envs, SB3's default
               hyper-parameters, ``log_std_init``, seed ``--seed``, one torch thread, CPU)
    baseline = the same PPO on ``n_envs`` single ``reprolib/LanePose-v0`` envs in SB3's ``DummyVecEnv`` (under
               the same ``ScaledActionVecEnv`` and ``VecMonitor``), ``--ppo-baseline-timesteps``
    goal     = ratio >= 1 (the vectorisation's gain is positive); the issue's goal, 1e6 timesteps in at most
               20 minutes, is ``minutes_1e6`` (= 1e6 / value / 60) against ``goal_minutes_1e6`` with
               ``goal_minutes_1e6_met``
SB3 learns in whole rollouts of ``n_steps`` (2048) x ``n_envs`` timesteps, so both runs are rounded up to
whole rollouts (``timesteps_done``); each side is one training run (not a best of ``--repeats``), timed
around ``learn`` (model construction excluded). SB3's own ``time/fps`` (its last logged value, captured from
its logger: timesteps over wall time up to the end of the last rollout, before that rollout's update) sits
beside ours as ``sb3_fps``. The stage's checkpoint callback is left out (it only writes files).

Record ``lane_pose_policy_closed_loop``:
    value    = 1 / wall seconds for a policy network to drive the 20 robots of the first test scene for
               ``--steps`` steps (5625 = 180 s at 32 ms):
               :func:`~reprolib.experiments.r2_pose_agents.policy_closed_loop`, the actor's mean on the batch of 20
               observations every step, traced and frozen once per policy and batch shape (``lane.imitation.
               compiled_actor``, bit-identical to the eager SB3 network; the warm-up rollout, outside the timing,
               traces it, as the world building is outside the simulator's), in one no-grad scope, the per-step
               pose update compiled (``lane.pose_env.advance_poses``); the policy is the PPO trained for the
               previous record (speed does not depend on the weights)
    baseline = 1 / wall seconds for our PyBullet lane simulator to run the same scenario (its 20 robots, rebuilt
               from the recorded file) for ``--steps`` steps: control loop only (world building excluded), timed
               over ``--sim-steps`` steps and scaled linearly to ``--steps`` (``simulator_scaled``; run in full
               when ``--sim-steps`` >= ``--steps``)
    goal     = ratio >= 100 (the thesis measured about 13x); the policy's microseconds per 20-robot step are
               ``policy_step_us`` against ``goal_policy_step_us`` (32) with ``policy_step_goal_met``
Both sides are the best of ``--repeats``.

Tiny check run (about a minute on a loaded machine, no timing value): ``--repeats 1 --env-steps 6400
--loop-steps 1000 --ppo-timesteps 1 --ppo-baseline-timesteps 1 --steps 500 --sim-steps 100 --root /tmp/bench_smoke``
(add ``--data-root DIR`` for a small dataset written by r2/10's functions under ``DIR``; runs need at least
``episode_length + 6`` steps).
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):   # one BLAS thread (before NumPy)
    os.environ[_var] = "1"

import argparse
import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import torch
import yaml
from stable_baselines3 import PPO
from stable_baselines3.common.logger import KVWriter, Logger
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

from reprolib.common.torch_training import seeded_torch
from reprolib.envs.registry import make
from reprolib.experiments.r2_lane_surrogates import STEPS_180S
from reprolib.experiments.r2_pose_agents import (
    RLAgentsParams,
    load_pose_data,
    policy_closed_loop,
    test_reference,
)
from reprolib.lane import imitation as il
from reprolib.lane.dataset import scenario_from_dataset
from reprolib.lane.pose_env import ACTION_HIGH, LanePoseEnv, LanePoseVecEnv
from reprolib.lane.simulator import simulate
from reprolib.pipeline.benchmark import best_time, write_benchmark

PROJECT_ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "reprolib/LanePose-v0"
STAGE = "r2_30_rl_agents"
VEC_ENVS = 64                      # envs of the vectorised env's timed call
GOAL_STEPS_PER_S = 50_000          # issue: the vectorised env, one core
GOAL_MINUTES_1E6 = 20.0            # issue: 1e6 PPO timesteps
CLOSED_LOOP_GOAL = 100.0           # issue: policy closed loop over the simulator
GOAL_POLICY_STEP_US = 32.0         # issue: one 20-robot policy step
THESIS_CLOSED_LOOP_RATIO = 13.0    # R2's measured policy-over-Webots speed-up


def stage_params(params_file: Path, data_root: Path) -> RLAgentsParams:
    """The ``r2_30_rl_agents`` section of ``params_file`` with ``output_root = data_root``."""
    section = yaml.safe_load(Path(params_file).read_text())[STAGE]
    return RLAgentsParams(**{**section, "output_root": str(data_root)})


def uniform_actions(rng: np.random.Generator, shape: tuple, high) -> np.ndarray:
    return rng.uniform(-1.0, 1.0, (*shape, 3)) * np.asarray(high, dtype=np.float64)


def _stream(seed: int, *stream: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([int(seed), *stream]))


def vec_rate(venv, actions: np.ndarray, repeats: int, seed: int) -> tuple[float, float]:
    """Env-steps/s of ``venv.step`` over ``actions (calls, n_envs, 3)`` (best of ``repeats``; the env keeps
    running between repeats) and the mean episode length (steps per finished episode) over all repeats."""
    venv.seed(int(seed))
    venv.reset()
    ends = [0]

    def run():
        n = 0
        for a in actions:
            n += int(venv.step(a)[2].sum())
        ends[0] += n

    seconds = best_time(run, repeats)
    n_steps = actions.shape[0] * actions.shape[1]
    return n_steps / seconds, repeats * n_steps / max(ends[0], 1)


def loop_rate(env, actions: np.ndarray, repeats: int, seed: int) -> tuple[float, float]:
    """Env-steps/s of a Python loop stepping the gymnasium ``env`` over ``actions (steps, 3)``, ``reset()``
    after every finished episode (best of ``repeats``), and the mean episode length."""
    env.reset(seed=int(seed))
    ends = [0]

    def run():
        n = 0
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
                n += 1
        ends[0] += n

    seconds = best_time(run, repeats)
    return len(actions) / seconds, repeats * len(actions) / max(ends[0], 1)


def env_steps(data: dict, params: RLAgentsParams, seed: int, repeats: int, n_steps: int, loop_steps: int) -> dict:
    """Record 1's rates: the 64-env vectorised env, the training stack over it, the registered env and the
    bare env in Python loops (module docstring)."""
    train, k, L = data["pose_train"], params.n_history, params.episode_length
    calls = max(n_steps // VEC_ENVS, 1)
    out = {"vec_calls": calls, "vec_envs": VEC_ENVS, "loop_steps": int(loop_steps)}
    vec_a = uniform_actions(_stream(seed, 1), (calls, VEC_ENVS), ACTION_HIGH)
    out["vec"], out["vec_episode_length"] = vec_rate(LanePoseVecEnv(train, VEC_ENVS, k, L), vec_a, repeats, seed)
    stack = VecMonitor(il.scaled_vec_env(train, VEC_ENVS, k, L))
    policy_a = uniform_actions(_stream(seed, 2), (calls, VEC_ENVS), 1.0)
    out["stack"], _ = vec_rate(stack, policy_a, repeats, seed)
    loop_a = uniform_actions(_stream(seed, 3), (int(loop_steps),), ACTION_HIGH).astype(np.float32)
    env = make(ENV_ID, scenarios=train, n_history=k, episode_length=L, max_episode_steps=L)
    out["loop"], out["loop_episode_length"] = loop_rate(env, loop_a, repeats, seed)
    env.close()
    out["bare"], _ = loop_rate(LanePoseEnv(train, k, L), loop_a, repeats, seed)
    return out


class _Capture(KVWriter):
    """Keeps every dump of SB3's logger (``time/fps`` among them)."""

    def __init__(self):
        self.dumps: list[dict] = []

    def write(self, key_values, key_excluded, step: int = 0) -> None:
        self.dumps.append(dict(key_values))

    def close(self) -> None:
        pass


def ppo_rate(venv, params: RLAgentsParams, seed: int, timesteps: int) -> dict:
    """One ``PPO("MlpPolicy")`` training run of ``timesteps`` on ``venv``, as ``train_agent`` constructs it:
    ``model``, ``timesteps_done``, ``seconds`` (around ``learn``), ``steps_per_s`` and SB3's last ``sb3_fps``."""
    capture = _Capture()
    with seeded_torch(int(seed), 1):
        model = PPO("MlpPolicy", venv, seed=int(seed), device="cpu", verbose=0,
                    policy_kwargs={"log_std_init": float(params.log_std_init)})
        model.set_logger(Logger(folder=None, output_formats=[capture]))
        start = time.perf_counter()
        model.learn(int(timesteps), progress_bar=False)
        seconds = time.perf_counter() - start
    fps = [d["time/fps"] for d in capture.dumps if "time/fps" in d]
    done = int(model.num_timesteps)
    return {"model": model, "timesteps_done": done, "seconds": seconds, "steps_per_s": done / seconds,
            "sb3_fps": float(fps[-1]) if fps else math.nan, "rollout_timesteps": int(model.n_steps * venv.num_envs)}


def ppo_throughput(data: dict, params: RLAgentsParams, seed: int, timesteps: int, baseline_timesteps: int) -> dict:
    """Record 2: PPO on the vectorised env (``train_agent``'s stack) and on ``DummyVecEnv`` of single envs."""
    train, k, L, n = data["pose_train"], params.n_history, params.episode_length, params.n_envs
    vec = ppo_rate(VecMonitor(il.scaled_vec_env(train, n, k, L)), params, seed, timesteps)

    def single():
        return make(ENV_ID, scenarios=train, n_history=k, episode_length=L, max_episode_steps=L)

    dummy = VecMonitor(il.ScaledActionVecEnv(DummyVecEnv([single] * n)))
    base = ppo_rate(dummy, params, seed, baseline_timesteps)
    dummy.close()
    return {"vec": vec, "dummy": base}


def closed_loop(data: dict, params: RLAgentsParams, policy, seed: int, repeats: int, steps: int, sim_steps: int
                ) -> dict:
    """Record 3: the policy's closed loop of the first test scene's robots against the simulator's run."""
    ref = test_reference(data, dataclasses.replace(params, closed_loop_steps=1, closed_loop_starts=1))
    history = ref["history"][:1]                         # (1, N, n_history, 3): as time_closed_loop
    with seeded_torch(int(seed), 1):
        policy_closed_loop(policy, history, 10)          # warm-up outside the timing
        policy_s = best_time(lambda: policy_closed_loop(policy, history, int(steps)), repeats)
    scenario = scenario_from_dataset(data["test"][0])
    timed = int(min(sim_steps, steps))
    wall, setup = math.inf, math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        run = simulate(scenario, timed)
        total = time.perf_counter() - start
        wall, setup = min(wall, run["wall_time"]), min(setup, total - run["wall_time"])
    sim_s = wall * steps / timed
    return {"policy_s": policy_s, "sim_s": sim_s, "sim_timed_s": wall, "sim_timed_steps": timed,
            "sim_setup_s": setup, "scaled": timed < steps, "robots": int(history.shape[1]),
            "scenario_seed": scenario.seed}


def main(seed: int, repeats: int, env_steps_n: int, loop_steps: int, ppo_timesteps: int, ppo_baseline_timesteps: int,
         steps: int, sim_steps: int, data_root: str, root: str, params_file: str):
    for label, v in (("repeats", repeats), ("env-steps", env_steps_n), ("loop-steps", loop_steps),
                     ("ppo-timesteps", ppo_timesteps), ("ppo-baseline-timesteps", ppo_baseline_timesteps),
                     ("steps", steps), ("sim-steps", sim_steps)):
        if v < 1:
            raise ValueError(f"--{label} must be >= 1, got {v}")
    torch.set_num_threads(1)
    params = stage_params(Path(params_file), Path(data_root))
    data = load_pose_data(params)
    threads = {"torch": torch.get_num_threads(), **{v: os.environ[v] for v in
                                                     ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}}
    common = {"seed": seed, "data_root": str(data_root), "train_scenarios": list(data["ids"]["train"]),
              "n_history": params.n_history, "episode_length": params.episode_length, "threads": threads,
              "cpu_count": os.cpu_count(), "params_file": str(params_file)}

    # 1. env steps
    r = env_steps(data, params, seed, repeats, env_steps_n, loop_steps)
    p1 = write_benchmark(
        "lane_pose_env_steps", "env-steps/s", r["vec"], r["loop"], goal=1.0, root=root, **common, repeats=repeats,
        vec_envs=VEC_ENVS, vec_calls=r["vec_calls"], loop_steps=r["loop_steps"],
        goal_steps_per_s=GOAL_STEPS_PER_S, goal_steps_per_s_met=bool(r["vec"] >= GOAL_STEPS_PER_S),
        training_stack_steps_per_s=r["stack"], bare_env_loop_steps_per_s=r["bare"],
        ratio_vs_bare_env_loop=r["vec"] / r["bare"], vec_mean_episode_length=r["vec_episode_length"],
        loop_mean_episode_length=r["loop_episode_length"], actions="uniform in the action box (env units)",
        load_average=list(os.getloadavg()),
    )
    print(f"env steps: LanePoseVecEnv x{VEC_ENVS} {r['vec']:.4g}/s (goal {GOAL_STEPS_PER_S}), training stack "
          f"{r['stack']:.4g}/s; {ENV_ID} loop {r['loop']:.4g}/s, bare LanePoseEnv loop {r['bare']:.4g}/s; ratio "
          f"{r['vec'] / r['loop']:.1f}x (episodes of {r['vec_episode_length']:.1f} steps)")
    print(p1)

    # 2. PPO throughput
    t = ppo_throughput(data, params, seed, ppo_timesteps, ppo_baseline_timesteps)
    v, b = t["vec"], t["dummy"]
    minutes = 1e6 / v["steps_per_s"] / 60.0
    p2 = write_benchmark(
        "lane_pose_ppo_throughput", "timesteps/s", v["steps_per_s"], b["steps_per_s"], goal=1.0, root=root, **common,
        n_envs=params.n_envs, log_std_init=float(params.log_std_init), policy="MlpPolicy",
        ppo_timesteps=ppo_timesteps, ppo_baseline_timesteps=ppo_baseline_timesteps,
        timesteps_done=v["timesteps_done"], baseline_timesteps_done=b["timesteps_done"],
        rollout_timesteps=v["rollout_timesteps"], seconds=v["seconds"], baseline_seconds=b["seconds"],
        sb3_fps=v["sb3_fps"], baseline_sb3_fps=b["sb3_fps"], minutes_1e6=minutes,
        baseline_minutes_1e6=1e6 / b["steps_per_s"] / 60.0, goal_minutes_1e6=GOAL_MINUTES_1E6,
        goal_minutes_1e6_met=bool(minutes <= GOAL_MINUTES_1E6), runs_per_side=1,
        baseline_env=f"DummyVecEnv of {params.n_envs} x {ENV_ID} (reprolib.envs.make)",
        load_average=list(os.getloadavg()),
    )
    print(f"PPO: vectorised {v['steps_per_s']:.4g} timesteps/s (SB3 fps {v['sb3_fps']:.0f}, {v['timesteps_done']} "
          f"steps in {v['seconds']:.1f} s) -> {minutes:.1f} min per 1e6 (goal {GOAL_MINUTES_1E6:g}); DummyVecEnv "
          f"{b['steps_per_s']:.4g} timesteps/s (SB3 fps {b['sb3_fps']:.0f}); ratio "
          f"{v['steps_per_s'] / b['steps_per_s']:.2f}x")
    print(p2)

    # 3. policy closed loop against the simulator
    c = closed_loop(data, params, v["model"].policy, seed, repeats, steps, sim_steps)
    step_us = 1e6 * c["policy_s"] / steps
    p3 = write_benchmark(
        "lane_pose_policy_closed_loop", f"runs/s ({c['robots']} robots x {steps} steps)", 1.0 / c["policy_s"],
        1.0 / c["sim_s"], goal=CLOSED_LOOP_GOAL, root=root, **common, repeats=repeats, steps=steps,
        robots=c["robots"], policy_s=c["policy_s"], simulator_s=c["sim_s"], simulator_scaled=c["scaled"],
        simulator_timed_steps=c["sim_timed_steps"], simulator_timed_s=c["sim_timed_s"],
        simulator_setup_s=c["sim_setup_s"], simulator_scenario_seed=c["scenario_seed"],
        simulator_step_us=1e6 * c["sim_s"] / steps, policy_step_us=step_us, goal_policy_step_us=GOAL_POLICY_STEP_US,
        policy_step_goal_met=bool(step_us <= GOAL_POLICY_STEP_US), thesis_ratio=THESIS_CLOSED_LOOP_RATIO,
        policy=f"PPO MlpPolicy after {v['timesteps_done']} timesteps (record lane_pose_ppo_throughput)",
        simulator="reprolib.lane.simulator (PyBullet), control loop only, first test scenario"
                  + (f", {c['sim_timed_steps']} steps timed and scaled linearly to {steps}" if c["scaled"] else ""),
        load_average=list(os.getloadavg()),
    )
    print(f"closed loop, {c['robots']} robots x {steps} steps: policy {c['policy_s']:.3f} s ({step_us:.1f} us/step, "
          f"goal {GOAL_POLICY_STEP_US:g}); simulator {c['sim_s']:.2f} s"
          + (f" (scaled from {c['sim_timed_steps']} steps)" if c["scaled"] else "")
          + f"; ratio {c['sim_s'] / c['policy_s']:.0f}x (goal {CLOSED_LOOP_GOAL:g}, thesis ~{THESIS_CLOSED_LOOP_RATIO:g})")
    print(p3)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=0, help="every random draw: actions, env seeds, PPO")
    parser.add_argument("--repeats", type=int, default=3, help="best of this many timings (env steps, closed loop, "
                                                              "simulator; PPO runs once per side)")
    parser.add_argument("--env-steps", type=int, default=64_000, help=f"env-steps of the {VEC_ENVS}-env vectorised "
                                                                      "env per timing")
    parser.add_argument("--loop-steps", type=int, default=10_000, help="env-steps of the single-env Python loops")
    parser.add_argument("--ppo-timesteps", type=int, default=20_000, help="PPO timesteps on the vectorised env "
                                                                          "(rounded up to whole rollouts)")
    parser.add_argument("--ppo-baseline-timesteps", type=int, default=4096,
                        help="PPO timesteps on DummyVecEnv (rounded up to whole rollouts: n_steps x n_envs)")
    parser.add_argument("--steps", type=int, default=STEPS_180S, help="closed-loop steps of 32 ms (5625 = 180 s)")
    parser.add_argument("--sim-steps", type=int, default=1000, help="simulator steps timed, scaled to --steps "
                                                                    "(>= --steps: run in full)")
    parser.add_argument("--data-root", default=str(PROJECT_ROOT), help="root holding r2_10's data/r2/lane_runs and "
                                                                       "data/r2/lane_preprocessing.npz")
    parser.add_argument("--root", default=str(PROJECT_ROOT), help="the JSONs go to <root>/reports/benchmarks/")
    parser.add_argument("--params", default=str(PROJECT_ROOT / "params.yaml"),
                        help=f"YAML with the {STAGE} section (n_envs, log_std_init, n_history, episode_length)")
    args = parser.parse_args()
    t0 = time.perf_counter()
    main(args.seed, args.repeats, args.env_steps, args.loop_steps, args.ppo_timesteps, args.ppo_baseline_timesteps,
         args.steps, args.sim_steps, args.data_root, args.root, args.params)
    print(f"({time.perf_counter() - t0:.0f} s)")
