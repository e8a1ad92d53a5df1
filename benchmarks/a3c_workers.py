"""A3C throughput with 1 and 2 worker processes, and the raw env step cost of ship and car, same run.

a3c_workers (one record per vehicle):
    value    = env-steps/s of A3C (``reprolib.rl.a3c.train``, Table 1 networks, straight path) with 2 workers
    baseline = the same with 1 worker, the same episodes per worker
    goal     = ratio >= 1.8 (issue: worker processes, not the report's green threads, must scale)
r3_env_step_cost:
    value    = env-steps/s of ``reprolib/MarinerPath-v0`` (10 s step), random commands, one process
    baseline = the same for ``reprolib/CarPath-v0`` (PyBullet car)
    goal     = none (R3 measured 38x between its Mariner and V-REP's Manta; recorded, not a target: goal 1)
Each A3C run is preceded by a one-episode warm-up so the worker server is running before timing.
"""
from __future__ import annotations

import argparse

from reprolib.experiments.r3_path_following import RunSpec, VEHICLE_ENVS, config_for
from reprolib.experiments.r3_vehicles import step_cost
from reprolib.pipeline.benchmark import write_benchmark
from reprolib.rl import a3c


def a3c_steps_per_s(vehicle: str, n_workers: int, episodes_per_worker: int, seed: int) -> float:
    result = a3c.train(config_for(RunSpec("bench", vehicle), seed, n_workers, episodes_per_worker * n_workers))
    return result.env_steps / result.wall_s


def main(episodes_per_worker: int, seed: int, cost_steps: int):
    a3c.train(config_for(RunSpec("warmup", "ship"), seed, 1, 1))   # starts the forkserver
    for vehicle in VEHICLE_ENVS:
        one = a3c_steps_per_s(vehicle, 1, episodes_per_worker, seed)
        two = a3c_steps_per_s(vehicle, 2, episodes_per_worker, seed)
        write_benchmark(f"a3c_workers_{vehicle}", "env-steps/s", two, one, goal=1.8, n_workers=2,
                        episodes_per_worker=episodes_per_worker, env_id=VEHICLE_ENVS[vehicle])
        print(f"A3C {vehicle}: 1 worker {one:.0f} steps/s, 2 workers {two:.0f} steps/s, ratio {two / one:.2f}")
    ship, car = step_cost("ship", cost_steps, seed), step_cost("car", cost_steps, seed)
    write_benchmark("r3_env_step_cost", "env-steps/s", 1 / ship["step_s"], 1 / car["step_s"], goal=1.0,
                    ship=ship, car=car, steps=cost_steps, report_ratio_vrep=38.0)
    print(f"raw env step: ship {ship['step_s'] * 1e3:.3f} ms, car {car['step_s'] * 1e3:.3f} ms, "
          f"car / ship {car['step_s'] / ship['step_s']:.2f} (R3: V-REP Manta / Mariner 38)")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--episodes-per-worker", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cost-steps", type=int, default=1500)
    args = parser.parse_args()
    main(args.episodes_per_worker, args.seed, args.cost_steps)
