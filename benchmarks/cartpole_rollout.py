"""Batched cartpole rollout versus a one-environment gymnasium loop, same LQR policy, same run.

value    = env-steps/s of ``reprolib.envs.cartpole.rollout`` over N cartpoles at once (NumPy)
baseline = env-steps/s of a Python loop stepping ``gymnasium.make("reprolib/CartPole-v0")``
goal     = ratio >= 300 (issue: batched population rollouts for CMA-ES)
"""
from __future__ import annotations

import argparse

import numpy as np

from reprolib.envs.registry import make
from reprolib.envs.cartpole import CartPoleParams, linearize, rollout, sample_initial_states
from reprolib.pipeline.benchmark import best_time, write_benchmark
from reprolib.policies.lqr import lqr_action, lqr_gain


def main(repeats: int, seed: int, n_envs: int = 1000, horizon: int = 250, loop_episodes: int = 4):
    params = CartPoleParams()
    K = lqr_gain(*linearize(params))
    s0 = sample_initial_states(np.random.default_rng(seed), n_envs, 0.05)
    policy = lambda s: lqr_action(s, K)  # noqa: E731
    batched_s = best_time(lambda: rollout(s0, policy, horizon, params), repeats)

    env = make("reprolib/CartPole-v0")

    def loop():
        for episode in range(loop_episodes):
            obs, _ = env.reset(seed=seed + episode)
            for _ in range(horizon):
                obs, *_ = env.step(np.atleast_1d(policy(obs)))

    loop_s = best_time(loop, repeats)
    write_benchmark(
        "cartpole_batched_rollout", "env-steps/s", n_envs * horizon / batched_s,
        loop_episodes * horizon / loop_s, goal=300.0, n_envs=n_envs, horizon=horizon, repeats=repeats,
    )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    main(args.repeats, args.seed)
