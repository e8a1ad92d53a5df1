"""Lane surrogates (R2 chapter 3) against the ground-truth PyBullet simulator, measured side by side in one run.

Loads the surrogates saved by ``r2/20_lane_surrogates`` (``<root>/data/r2/surrogates/<name>.pt``), builds their
exact inference-only rewrites (:func:`reprolib.lane.fast_inference.fast_surrogate`, same weights: ``<name>_fast``;
``fast_path`` in the record: the candidate measured fastest on that shape, e.g. "traced", "eager", "traced, shifted
conv", "numba") and runs
:func:`reprolib.experiments.r2_lane_surrogates.timing` on both: one 20-robot scenario of ``--steps`` steps of 32 ms
(5625 = 180 s) in the simulator (control loop) and each surrogate's closed loop of the same length, alone and
batched over ``--scenes`` scenes, one thread, best of ``--repeats`` for both sides, in rounds (each round: the
simulator, then every model; plain and fast models alternate) so that all see the same phases of the machine.

Also measured in the same run (one thread): this machine's float32 matmul peak (a ``--peak-size`` square torch
matmul, best of 3, the best round's) and, per model, the batched bare forward passes (``--forward-steps`` of them on histories of
a short simulator run), to give achieved GFLOP/s (2 x the multiply-adds of
:func:`reprolib.lane.fast_inference.forward_macs`) and their share of the peak; and the arithmetic of the
500x-per-scenario goal: the GFLOP/s (and share of peak) a model would need if ALL of the budget (simulator
step time / 500 per scene-step) went to its multiply-adds.

Goals (issue 13 item 6, :func:`issue13_goals`, on the exact rewrites): MLP, CNN and both LSTMs (R2's 20-robot
matrix reading ``lstm_matrix`` and the per-robot extra row) >= 50x and GCN/GAT >= 20x faster than the simulator on
one scenario; GNN time per step <= 2x a FIXED MLP reference of 56 us per step (the MLP's time per step when the goal
was set; it does not move if the MLP gets faster); batched forwards of MLP and CNN at >= 50 % of the matmul peak.
Issue 5's rules (:data:`reprolib.experiments.r2_lane_surrogates.SPEED_GOALS`: the single-scenario ones, every
surrogate >= 500x per scenario batched over 100, GNN rollout <= 3x the MLP's) are kept beside them. The declared extensions (``residual_mlp``, ``knn_residual_mlp``) are timed
beside them as trained (no rewrite, no goal; record key ``extensions``).

value    = the worst fraction of issue 13's goals (:func:`issue13_goals`, ``issue13_goals``) on the exact rewrites:
           min over the goals of achieved / goal (goal / achieved for the GNN time ratio), so >= 1 means every
           goal is met. The same rules of issue 5 (batched 500x, GNN <= 3x the measured MLP) are kept beside it:
           ``goals`` / ``plain_worst_fraction`` on the plain models, ``fast_goals`` / ``fast_worst_fraction`` on the
           rewrites
baseline = 1.0
goal     = 1.0 (every goal of issue 13 met); each goal's value, target and verdict are in ``issue13_goals``

Tiny check run (seconds, no timing value): ``--steps 20 --scenes 4 --forward-steps 5 --peak-size 256
--out-root scratch`` (the JSON then goes to ``scratch/reports/benchmarks/``).
"""
from __future__ import annotations

import argparse
import math

import numpy as np
import pandas as pd
import torch

from reprolib.common.torch_training import seeded_torch
from reprolib.experiments.r2_lane_surrogates import STEPS_180S, load_models, speed_goals, timing
from reprolib.lane.extensions import EXTENSIONS
from reprolib.lane.fast_inference import fast_surrogate, forward_macs
from reprolib.lane.simulator import LaneScenario, simulate
from reprolib.lane.windows import pose_features, run_poses
from reprolib.pipeline.benchmark import best_time, write_benchmark

#: the issue's fixed MLP reference (s per closed-loop step of one scenario) and the GNN goal over it
MLP_FIXED_REFERENCE_S = 56e-6
GNN_OVER_FIXED_MLP_GOAL = 2.0
BATCHED_GOAL = 500.0
#: issue 13: batched forwards of these models reach this share of the single-thread matmul peak
PEAK_SHARE_MODELS = ("mlp", "cnn")
PEAK_SHARE_GOAL = 0.5
GRAPH = ("gcn", "gat")
FAST = "_fast"


def matmul_peak(size: int, repeats: int = 3) -> dict:
    """Float32 GFLOP/s of one ``size`` x ``size`` torch matmul on one thread (best of ``repeats``, after a warm-up)."""
    if size < 1:
        raise ValueError(f"peak size must be >= 1, got {size}")
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        g = torch.Generator().manual_seed(0)
        a, b = torch.rand(size, size, generator=g), torch.rand(size, size, generator=g)
        out = torch.empty(size, size)
        torch.matmul(a, b, out=out)
        s = best_time(lambda: torch.matmul(a, b, out=out), repeats)
    finally:
        torch.set_num_threads(threads)
    return {"gflops": 2.0 * size ** 3 / s / 1e9, "size": int(size), "threads": 1, "dtype": "float32", "seconds": s}


def scene_histories(models: dict, seed: int, n_scenes: int, n_steps: int) -> dict[str, torch.Tensor]:
    """Scaled histories ``(n_scenes, N, n, 4)`` per model from one short simulator run (``n_steps``; the same
    scenario as the timed one), scenes spread over the run."""
    m0 = next(iter(models.values()))
    n_past = max(m.n_past for m in models.values())
    run = simulate(LaneScenario.from_seed(seed, n_robots=m0.n_robots), max(int(n_steps), n_past))
    poses = run_poses(run)
    starts = np.linspace(n_past - 1, len(poses) - 1, n_scenes).round().astype(np.int64)
    out = {}
    for name, m in models.items():
        past = np.stack([poses[s - m.n_past + 1:s + 1].transpose(1, 0, 2) for s in starts])
        out[name] = torch.as_tensor(m.scaler.transform_history(pose_features(past)), dtype=m.dtype)
    return out


def forward_seconds(model, x: torch.Tensor, n: int) -> float:
    """Wall seconds of ``n`` bare forward passes on ``x`` (one thread; graphs included), after a warm-up call
    (a fast model traces its shape there); the caller takes the best over its rounds."""
    with torch.inference_mode():
        model(x)

        def run():
            for _ in range(n):
                model(x)
        return best_time(run, 1)


def _goal(value: float, goal: float, time_ratio: bool) -> dict:
    fraction = goal / value if time_ratio else value / goal
    return {"value": value, "goal": goal, "fraction": fraction, "met": bool(fraction >= 1.0)}


def issue13_goals(fast_goals: dict, batched: dict) -> dict:
    """Issue 13 item 6's goals on the exact rewrites: one scenario MLP, CNN and both LSTMs >= 50x and GCN/GAT
    >= 20x the simulator, GNN time per step <= 2x the fixed 56 us MLP reference, and batched forwards of MLP
    and CNN at >= 50 % of the measured matmul peak. (Issue 5's batched 500x and GNN <= 3x the measured MLP are
    not among them: issue 13 asks for the 500x arithmetic per model, ``goal_500x``, "rather than chase it".)"""
    goals = {k: g for k, g in fast_goals.items()
             if k.startswith("speedup_single_") or k.startswith("gnn_over_fixed_mlp_56us_")}
    for n in PEAK_SHARE_MODELS:
        if n in batched:
            goals[f"batched_share_of_peak_{n}"] = _goal(batched[n]["fast_forward_share_of_peak"], PEAK_SHARE_GOAL,
                                                        time_ratio=False)
    return goals


def main(root: str, steps: int, scenes: int, repeats: int, seed: int, out_root: str | None = None,
         peak_size: int = 2048, forward_steps: int = 200, history_steps: int = 300):
    plain = load_models(root)
    names = list(plain)
    extra = load_models(root, EXTENSIONS)                  # the declared extensions: timed as trained (no rewrite)
    # traced for the timed shapes (one scene, all scenes) before any timing
    fast = {n: fast_surrogate(m).prepare(1, scenes) for n, m in plain.items()}
    both = {k: v for n in names for k, v in ((n, plain[n]), (n + FAST, fast[n]))}    # plain, fast alternating
    times = timing({**both, **extra}, steps, scenes, seed=seed, repeats=repeats, progress=False)
    goals = speed_goals(times)                              # the plain models' (rows "<name>"), as before
    worst = min(g["fraction"] for g in goals.values())
    sim_s = float(times.iloc[0]["single_s"])
    sim_step_s = sim_s / steps
    t = times.set_index("surrogate")

    # the fast models' goals: the same rules on their rows, plus the fixed-reference GNN goal
    fast_rows = times.iloc[1:][times.iloc[1:]["surrogate"].str.endswith(FAST)]
    fast_times = pd.concat([times.iloc[:1], fast_rows.assign(surrogate=fast_rows["surrogate"].str[:-len(FAST)])])
    fast_goals = speed_goals(fast_times)
    gnn_per_step = {}
    for n in GRAPH:
        if n not in t.index:
            continue
        step = {v: float(t.loc[n + sfx, "single_s"]) / steps for v, sfx in (("plain", ""), ("fast", FAST))}
        mlp = {v: float(t.loc["mlp" + sfx, "single_s"]) / steps for v, sfx in (("plain", ""), ("fast", FAST))} \
            if "mlp" in t.index else None
        gnn_per_step[n] = {
            "plain_step_us": 1e6 * step["plain"], "fast_step_us": 1e6 * step["fast"],
            "plain_over_fixed_mlp_56us": step["plain"] / MLP_FIXED_REFERENCE_S,
            "fast_over_fixed_mlp_56us": step["fast"] / MLP_FIXED_REFERENCE_S,
            **({"plain_over_measured_mlp": step["plain"] / mlp["plain"],
                "fast_over_measured_fast_mlp": step["fast"] / mlp["fast"],
                "fast_over_measured_plain_mlp": step["fast"] / mlp["plain"]} if mlp else {}),
        }
        fast_goals[f"gnn_over_fixed_mlp_56us_{n}"] = _goal(step["fast"] / MLP_FIXED_REFERENCE_S,
                                                           GNN_OVER_FIXED_MLP_GOAL, time_ratio=True)
        gnn_per_step[n]["plain_fixed_reference_goal"] = _goal(step["plain"] / MLP_FIXED_REFERENCE_S,
                                                              GNN_OVER_FIXED_MLP_GOAL, time_ratio=True)
    fast_worst = min(g["fraction"] for g in fast_goals.values())

    # (b) batched: bare forward passes, achieved GFLOP/s against the single-thread matmul peak; in rounds (the
    # peak, then every model once per round, best of ``repeats`` each) as the closed loops above
    hist = scene_histories(plain, seed, scenes, min(steps, history_steps))
    n_fwd = max(1, min(int(forward_steps), int(steps)))
    peak, fwd_s = None, {}
    with seeded_torch(seed, 1):
        for _ in range(repeats):
            p = matmul_peak(peak_size)
            peak = p if peak is None or p["gflops"] > peak["gflops"] else peak
            for n in names:
                for key, model in ((n, plain[n]), (n + FAST, fast[n])):
                    fwd_s[key] = min(fwd_s.get(key, math.inf), forward_seconds(model, hist[n], n_fwd))
    single, batched, goal_500x, max_diff = {}, {}, {}, {}
    with seeded_torch(seed, 1):
        for n in names:
            x = hist[n]
            with torch.inference_mode():
                ref_b, ref_1 = plain[n](x), plain[n](x[:1])
                max_diff[n] = max(float((fast[n](x) - ref_b).abs().nan_to_num(math.inf).max()),
                                  float((fast[n](x[:1]) - ref_1).abs().nan_to_num(math.inf).max()))
            macs = forward_macs(plain[n])
            row = {"macs_per_scene_step": macs, "forward_steps": n_fwd}
            for v, key, model in (("plain", n, plain[n]), ("fast", n + FAST, fast[n])):
                per_scene_step = float(t.loc[key, "batched_s"]) / (steps * scenes)
                fwd = fwd_s[key] / (n_fwd * scenes)
                row.update({
                    f"{v}_per_scene_step_us": 1e6 * per_scene_step, f"{v}_speedup": sim_step_s / per_scene_step,
                    f"{v}_closed_loop_gflops": 2 * macs / per_scene_step / 1e9,
                    f"{v}_closed_loop_share_of_peak": 2 * macs / per_scene_step / 1e9 / peak["gflops"],
                    f"{v}_forward_per_scene_step_us": 1e6 * fwd, f"{v}_forward_gflops": 2 * macs / fwd / 1e9,
                    f"{v}_forward_share_of_peak": 2 * macs / fwd / 1e9 / peak["gflops"],
                })
            batched[n] = row
            # (c) 500x per scenario: the whole budget per scene-step spent on the model's multiply-adds
            budget = sim_step_s / BATCHED_GOAL
            goal_500x[n] = {"budget_us_per_scene_step": 1e6 * budget, "needed_gflops": 2 * macs / budget / 1e9,
                            "needed_share_of_peak": 2 * macs / budget / 1e9 / peak["gflops"],
                            "fast_forward_share_of_peak": row["fast_forward_share_of_peak"]}
            # (a) one scenario, per step
            single[n] = {f"{v}_{q}": val for v, key in (("plain", n), ("fast", n + FAST))
                         for q, val in (("step_us", 1e6 * float(t.loc[key, "single_s"]) / steps),
                                        ("graph_step_us", 1e6 * float(t.loc[key, "single_graph_s"]) / steps),
                                        ("forward_step_us", 1e6 * float(t.loc[key, "single_forward_s"]) / steps),
                                        ("speedup", float(t.loc[key, "speedup_single"])))}
            single[n]["fast_over_plain"] = single[n]["plain_step_us"] / single[n]["fast_step_us"]
            paths = {shape[0]: path for shape, path in fast[n].paths.items()}   # by scene count
            single[n]["fast_path"], row["fast_path"] = paths.get(1), paths.get(scenes)

    extensions = {n: {"step_us": 1e6 * float(t.loc[n, "single_s"]) / steps, "speedup_single": float(t.loc[n, "speedup_single"]),
                      "speedup_batched": float(t.loc[n, "speedup_batched"]),
                      "per_scene_step_us_batched": 1e6 * float(t.loc[n, "batched_s"]) / (steps * scenes),
                      "graph_step_us": 1e6 * float(t.loc[n, "single_graph_s"]) / steps} for n in extra}

    N = int(plain[names[0]].n_robots)
    print(f"simulator (PyBullet): {sim_s:.3f} s for {steps} steps x {N} robots ({1e6 * sim_step_s:.0f} us/step)")
    for _, r in times.iloc[1:].iterrows():
        print(f"{r['model']:>9}: one scenario {r['single_s']:.3f} s (graph {r['single_graph_s']:.3f} s) "
              f"-> {r['speedup_single']:.1f}x; batched {scenes}: {r['batched_per_scene_s']:.4f} s/scenario "
              f"-> {r['speedup_batched']:.1f}x")
    print(f"one scenario, us per step (simulator {1e6 * sim_step_s:.0f}): plain / fast, speed-up over the simulator")
    for n, s in single.items():
        print(f"  {n:>5}: {s['plain_step_us']:8.1f} / {s['fast_step_us']:8.1f} us "
              f"({s['plain_speedup']:.1f}x / {s['fast_speedup']:.1f}x; fast {s['fast_over_plain']:.2f}x plain)")
    for n, g in gnn_per_step.items():
        print(f"  {n:>5} over the fixed 56 us MLP: plain {g['plain_over_fixed_mlp_56us']:.2f}, fast "
              f"{g['fast_over_fixed_mlp_56us']:.2f} (goal <= {GNN_OVER_FIXED_MLP_GOAL:g}); over the measured MLP: "
              f"plain/plain {g.get('plain_over_measured_mlp', math.nan):.2f}, "
              f"fast/fast {g.get('fast_over_measured_fast_mlp', math.nan):.2f}")
    print(f"batched {scenes} scenes, one thread; matmul peak {peak['gflops']:.1f} GFLOP/s ({peak_size}^2 float32)")
    for n, b in batched.items():
        g = goal_500x[n]
        print(f"  {n:>5}: {b['macs_per_scene_step'] / 1e3:7.1f} kMAC/scene-step; forward plain "
              f"{b['plain_forward_gflops']:.1f} / fast {b['fast_forward_gflops']:.1f} GFLOP/s "
              f"({100 * b['fast_forward_share_of_peak']:.0f} % of peak); closed loop fast {b['fast_speedup']:.0f}x; "
              f"500x needs {g['needed_gflops']:.1f} GFLOP/s = {100 * g['needed_share_of_peak']:.0f} % of peak")
    issue_goals = issue13_goals(fast_goals, batched)
    issue_worst = min(g["fraction"] for g in issue_goals.values())
    for label, gs in (("plain", goals), ("fast", fast_goals), ("issue 13", issue_goals)):
        for key, g in gs.items():
            op = "<=" if key.startswith("gnn_over") else ">="
            print(f"  {label:>8} {key:>30}: {g['value']:9.3f} (goal {op} {g['goal']:g}) "
                  f"{'met' if g['met'] else 'NOT met'}")
    for n, e in extensions.items():
        print(f"  extension {n}: {e['step_us']:.1f} us/step one scenario ({e['speedup_single']:.1f}x), batched "
              f"{e['speedup_batched']:.0f}x (no rewrite)")
    print("max |fast - plain|: " + ", ".join(f"{n} {d:.1e}" for n, d in max_diff.items()))
    path = write_benchmark(
        "lane_surrogate_speed", "worst fraction of issue 13's goals, exact rewrites (achieved / goal)", issue_worst,
        1.0, goal=1.0, root=root if out_root is None else out_root,
        issue13_goals=issue_goals, issue13_all_goals_met=all(g["met"] for g in issue_goals.values()),
        plain_worst_fraction=worst,
        all_goals_met=all(g["met"] for g in goals.values()), goals=goals, steps=steps, scenes=scenes,
        repeats=repeats, seed=seed, simulator_s=sim_s,
        seconds={r["surrogate"]: {"single_s": r["single_s"], "single_graph_s": r["single_graph_s"],
                                  "batched_s": r["batched_s"], "batched_graph_s": r["batched_graph_s"]}
                 for _, r in times.iterrows()},
        fast_goals=fast_goals, fast_worst_fraction=fast_worst,
        fast_all_goals_met=all(g["met"] for g in fast_goals.values()),
        simulator_step_us=1e6 * sim_step_s, mlp_fixed_reference_us=1e6 * MLP_FIXED_REFERENCE_S,
        single=single, gnn_per_step=gnn_per_step, matmul_peak=peak, batched=batched, goal_500x=goal_500x,
        fast_max_abs_diff=max_diff, forward_steps=n_fwd, peak_size=peak_size, extensions=extensions,
    )
    print(f"worst fraction of issue 13's goals (exact rewrites) {issue_worst:.3f}; issue 5's rules: plain {worst:.3f}, "
          f"fast {fast_worst:.3f} -> {path}")
    return path


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--root", default=".", help="project root holding data/r2/surrogates; the JSON goes to "
                                                    "<root>/reports/benchmarks/ unless --out-root is given")
    parser.add_argument("--steps", type=int, default=STEPS_180S, help="steps of 32 ms per scenario (5625 = 180 s)")
    parser.add_argument("--scenes", type=int, default=100, help="scenes of the batched closed loop")
    parser.add_argument("--repeats", type=int, default=1, help="best of this many timings, both sides")
    parser.add_argument("--seed", type=int, default=0, help="LaneScenario.from_seed of the timed scenario")
    parser.add_argument("--out-root", default=None, help="write the JSON to <out-root>/reports/benchmarks/ instead "
                                                         "(e.g. scratch, for a check run)")
    parser.add_argument("--peak-size", type=int, default=2048, help="square float32 matmul of the peak (small for "
                                                                    "a check run)")
    parser.add_argument("--forward-steps", type=int, default=200, help="batched bare forward passes per model "
                                                                       "(GFLOP/s; at most --steps)")
    args = parser.parse_args()
    main(args.root, args.steps, args.scenes, args.repeats, args.seed, out_root=args.out_root,
         peak_size=args.peak_size, forward_steps=args.forward_steps)
