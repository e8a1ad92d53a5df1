"""CMA-ES population rollouts of NN policies, and the paper-scale R1 dataset generation.

Record ``cmaes_population_rollout`` (same NN policy, same run):
    value    = env-steps/s of one batched ``rollout`` of a population of depth-1 NN policies
               (default 800 = 25 lockstepped CMA-ES runs x popsize 32, what dataset generation runs)
    baseline = env-steps/s of a Python loop stepping ``reprolib.envs.make("reprolib/CartPole-v0")``
               with the same NN policy evaluated one state at a time
    goal     = ratio >= 300

Record ``r1_dataset_generation`` (``_depth<d>`` appended for depths other than 1):
    wall time of generating one policy class at paper scale -- 100 training + 100 evaluation
    trajectories, each from its own CMA-ES run, on 2 worker processes -- against a 60 s budget.
    Encoded so that the ratio is a speed-up over the budget: value = 60 (s, the budget),
    baseline = measured seconds, ratio = 60 / seconds, goal = ratio >= 1 (i.e. seconds <= 60).
    Details give the CMA-ES budget and the share of asymptotically stable trajectories.
"""
from __future__ import annotations

import argparse

import numpy as np

from reprolib.envs.registry import make
from reprolib.envs.cartpole import CartPoleParams, rollout, sample_initial_states
from reprolib.pipeline.benchmark import best_time, write_benchmark
from reprolib.policies.nn import forward, make_policy, n_params
from reprolib.policies.cmaes import DEFAULT_MAX_ITER, DEFAULT_OBJECTIVE, DEFAULT_POPSIZE, DEFAULT_SIGMA0
from reprolib.policies.trajectories import generate_nn_dataset, is_asymptotically_stable, long_run_stable

BUDGET_S = 60.0


def rollout_record(repeats: int, seed: int, population: int, root: str, depth: int = 1, horizon: int = 250,
                   loop_episodes: int = 4):
    params = CartPoleParams()
    rng = np.random.default_rng(seed)
    theta = 0.3 * rng.standard_normal(n_params(depth))
    pop = np.tile(theta, (population, 1))
    s0 = sample_initial_states(rng, population, 0.05)
    batched_s = best_time(lambda: rollout(s0, make_policy(pop, depth), horizon, params), repeats)

    env = make("reprolib/CartPole-v0")

    def loop():
        for episode in range(loop_episodes):
            obs, _ = env.reset(seed=seed + episode)
            for _ in range(horizon):
                obs, *_ = env.step(forward(theta, obs[None], depth))

    loop_s = best_time(loop, repeats)
    return write_benchmark(
        "cmaes_population_rollout", "env-steps/s", population * horizon / batched_s,
        loop_episodes * horizon / loop_s, goal=300.0, root=root, population=population, depth=depth,
        horizon=horizon, repeats=repeats,
    )


def generation_record(repeats: int, seed: int, depth: int, root: str, n_workers: int = 2, n_per_split: int = 100):
    datasets = {}

    def generate():
        datasets["train"] = generate_nn_dataset(depth, n_per_split, seed, n_workers=n_workers)
        datasets["test"] = generate_nn_dataset(depth, n_per_split, seed + 1, n_workers=n_workers)

    seconds = best_time(generate, repeats)
    states = np.concatenate([ds["states"] for ds in datasets.values()])
    long_run = np.concatenate([long_run_stable(ds) for ds in datasets.values()])
    name = "r1_dataset_generation" + ("" if depth == 1 else f"_depth{depth}")
    return write_benchmark(
        name, "speed vs 60 s budget (60 s / measured s per 100+100 trajectories)", BUDGET_S, seconds, goal=1.0,
        root=root, seconds=seconds, depth=depth, n_trajectories=2 * n_per_split, n_workers=n_workers,
        popsize=DEFAULT_POPSIZE, max_iter=DEFAULT_MAX_ITER, sigma0=DEFAULT_SIGMA0[depth], objective=DEFAULT_OBJECTIVE,
        share_stable_5s=float(is_asymptotically_stable(states).mean()),
        share_stable_long_run=float(long_run.mean()),
        median_cost=float(np.median(np.concatenate([ds["cost"] for ds in datasets.values()]))),
        repeats=repeats, seed=seed,
    )


def main(repeats: int, seed: int, population: int, depths: list[int], gen_repeats: int, root: str):
    print(rollout_record(repeats, seed, population, root))
    for depth in depths:
        print(generation_record(gen_repeats, seed, depth, root))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3, help="timings of the rollout record (best kept)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--population", type=int, default=800)
    parser.add_argument("--depths", type=int, nargs="*", default=[1], help="policy classes to generate (none: skip)")
    parser.add_argument("--gen-repeats", type=int, default=1, help="timings of each generation record")
    parser.add_argument("--root", default=".", help="project root the records are written under")
    args = parser.parse_args()
    main(args.repeats, args.seed, args.population, args.depths, args.gen_repeats, args.root)
