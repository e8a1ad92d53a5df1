"""Lane surrogates (R2 chapter 3) against the ground-truth PyBullet simulator, measured side by side in one run.

Loads the surrogates saved by ``r2/20_lane_surrogates`` (``<root>/data/r2/surrogates/<name>.pt``) and runs
:func:`reprolib.experiments.r2_lane_surrogates.timing`: one 20-robot scenario of ``--steps`` steps of 32 ms
(5625 = 180 s) in the simulator (control loop) and each surrogate's closed loop of the same length, alone and
batched over ``--scenes`` scenes, one thread, best of ``--repeats`` for both sides.

Goals (issue): MLP/CNN/LSTM >= 50x and GCN/GAT >= 10x faster than the simulator on one scenario; every surrogate
>= 500x per scenario batched over 100; GNN rollout <= 3x the MLP's.

value    = the worst goal fraction: min over the goals of achieved / goal (goal / achieved for the GNN-over-MLP
           time ratio), so >= 1 means every goal is met
baseline = 1.0
goal     = 1.0 (every goal met); each goal's value, target and verdict are in ``goals``
"""
from __future__ import annotations

import argparse

from reprolib.experiments.r2_lane_surrogates import STEPS_180S, load_models, speed_goals, timing
from reprolib.pipeline.benchmark import write_benchmark


def main(root: str, steps: int, scenes: int, repeats: int, seed: int):
    models = load_models(root)
    times = timing(models, steps, scenes, seed=seed, repeats=repeats, progress=False)
    goals = speed_goals(times)
    worst = min(g["fraction"] for g in goals.values())
    sim_s = float(times.iloc[0]["single_s"])
    print(f"simulator (PyBullet): {sim_s:.3f} s for {steps} steps x {int(models['mlp'].n_robots)} robots")
    for _, r in times.iloc[1:].iterrows():
        print(f"{r['model']:>9}: one scenario {r['single_s']:.3f} s (graph {r['single_graph_s']:.3f} s) "
              f"-> {r['speedup_single']:.1f}x; batched {scenes}: {r['batched_per_scene_s']:.4f} s/scenario "
              f"-> {r['speedup_batched']:.1f}x")
    for key, g in goals.items():
        op = "<=" if key.startswith("gnn_over_mlp") else ">="
        print(f"  {key:>22}: {g['value']:9.2f} (goal {op} {g['goal']:g}) {'met' if g['met'] else 'NOT met'}")
    path = write_benchmark(
        "lane_surrogate_speed", "worst goal fraction (achieved / goal)", worst, 1.0, goal=1.0, root=root,
        all_goals_met=all(g["met"] for g in goals.values()), goals=goals, steps=steps, scenes=scenes,
        repeats=repeats, seed=seed, simulator_s=sim_s,
        seconds={r["surrogate"]: {"single_s": r["single_s"], "single_graph_s": r["single_graph_s"],
                                  "batched_s": r["batched_s"], "batched_graph_s": r["batched_graph_s"]}
                 for _, r in times.iterrows()},
    )
    print(f"worst goal fraction {worst:.3f} -> {path}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", default=".", help="project root holding data/r2/surrogates; the JSON goes to "
                                                    "<root>/reports/benchmarks/")
    parser.add_argument("--steps", type=int, default=STEPS_180S, help="steps of 32 ms per scenario (5625 = 180 s)")
    parser.add_argument("--scenes", type=int, default=100, help="scenes of the batched closed loop")
    parser.add_argument("--repeats", type=int, default=1, help="best of this many timings, both sides")
    parser.add_argument("--seed", type=int, default=0, help="LaneScenario.from_seed of the timed scenario")
    args = parser.parse_args()
    main(args.root, args.steps, args.scenes, args.repeats, args.seed)
