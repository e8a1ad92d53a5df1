"""The pipeline's one stage table; ``dvc.yaml`` is generated from it.

Each :class:`Stage` names its notebook (or benchmark scripts), the data it reads and the artifacts it
writes. What a stage's code depends on is not listed by hand: :func:`stage_deps` computes it from the
import closure of the notebook (:mod:`reprolib.pipeline.deps`), so ``dvc repro`` reruns every stage
whose code changed, and only those. The ``report`` stage reads every other stage's report artifacts.

    python -m reprolib.pipeline.stages          # rewrite dvc.yaml from this table
    python -m reprolib.pipeline.stages --check  # exit 1 if dvc.yaml differs (the tests run this)

Conventions: tables go to ``reports/tables/<name>.csv`` + ``.md``; figures to
``reports/figures/<name>.png`` (a name with an extension, e.g. ``.gif``, is kept as is); a notebook
stage writes ``reports/metrics/<stage>.json`` (results), ``<stage>_headline.json`` (the few numbers
``dvc metrics show`` prints) and ``<stage>_timing.json`` (wall clock, see ``Run.timings``). Result tables
and metrics are byte-identical on rerun with the same seed; ``timing_tables`` and the timing file are not.
"""
from __future__ import annotations

import argparse
import dataclasses
import re
import sys
from pathlib import Path

import yaml

from .artifacts import BENCHMARKS, FIGURES, METRICS, TABLES, stage_name
from .deps import module_file, source_closure, source_text
from .provenance import PROJECT_ROOT

RUNNER = "src/reprolib/pipeline/run_notebook.py"
#: Committed inputs under data/ that a stage depends on when its code names them.
COMMITTED_INPUTS = ("data/paper_values",)


@dataclasses.dataclass(frozen=True)
class Plot:
    """A curve for ``dvc plots``: columns ``y`` of table ``table`` against column ``x``."""
    table: str
    x: str
    y: tuple[str, ...]
    title: str
    x_label: str
    y_label: str


@dataclasses.dataclass(frozen=True)
class Stage:
    """One DVC stage. ``name`` is also its ``params.yaml`` section (notebook stages). A second stage of
    the same notebook (a declared variant) is named ``<notebook's stage><suffix>`` and its artifacts
    carry the suffix (:func:`variant_of`, ``reprolib.pipeline.Run``)."""
    name: str
    notebook: str | None = None              # notebooks/<report>/<NN>_<topic>.ipynb
    scripts: tuple[str, ...] = ()            # benchmark stage: "benchmarks/x.py --flag ${benchmarks.key}"
    inputs: tuple[str, ...] = ()             # data or tables written by other stages
    data: tuple[str, ...] = ()               # DVC-cached outputs under data/
    tables: tuple[str, ...] = ()             # result tables: byte-identical on rerun
    timing_tables: tuple[str, ...] = ()      # tables whose purpose is a wall-clock timing
    figures: tuple[str, ...] = ()
    benchmarks: tuple[str, ...] = ()         # reports/benchmarks/<name>.json
    plots: tuple[Plot, ...] = ()
    timed: bool = False                      # measures wall clock: run it on an otherwise idle machine

    @property
    def sources(self) -> tuple[str, ...]:
        if self.notebook:
            return (self.notebook,)
        return tuple(s.split()[0] for s in self.scripts)

    @property
    def metrics_files(self) -> tuple[str, ...]:
        if not self.notebook:
            return ()
        return tuple(f"{METRICS}/{self.name}{suffix}.json" for suffix in ("", "_headline", "_timing"))

    def table_files(self, timing: bool | None = None) -> list[str]:
        names = {None: self.tables + self.timing_tables, False: self.tables, True: self.timing_tables}[timing]
        return [f"{TABLES}/{n}{ext}" for n in names for ext in (".csv", ".md")]

    @property
    def figure_files(self) -> list[str]:
        return [f"{FIGURES}/{f}" if Path(f).suffix else f"{FIGURES}/{f}.png" for f in self.figures]

    @property
    def report_outputs(self) -> list[str]:
        """Everything this stage writes under reports/ (committed to git, not DVC-cached)."""
        return (self.table_files() + self.figure_files + list(self.metrics_files)
                + [f"{BENCHMARKS}/{b}.json" for b in self.benchmarks])


def variant_of(primary: Stage, suffix: str, data: tuple[str, ...], inputs: tuple[str, ...]) -> Stage:
    """``primary``'s notebook as a second stage: its name, tables and figures with ``suffix``, its own
    ``data`` and ``inputs`` (the variant's runs live elsewhere)."""
    named = lambda names: tuple(f"{Path(n).stem}{suffix}{Path(n).suffix}" for n in names)
    return dataclasses.replace(primary, name=primary.name + suffix, data=data, inputs=inputs, tables=named(primary.tables),
                               timing_tables=named(primary.timing_tables), figures=named(primary.figures), plots=())


R3_LR = "data/r3/actor_lr_1e-4"     # runs of the declared variant profile (r3_path_following.PROFILES)

_PRIMARY: tuple[Stage, ...] = (
    Stage(
        "r1_10_cartpole_lqr",
        notebook="notebooks/r1/10_cartpole_lqr.ipynb",
        data=("data/r1/cartpole_lqr_rollouts.npz",),
        tables=("r1_fig04_poles_zeros", "r1_fig05a_lqr_states"),
        figures=("r1_fig04a_poles_open_loop", "r1_fig04b_poles_lqr", "r1_fig05a_lqr_states"),
    ),
    Stage(
        "r1_20_cartpole_trajectories",
        notebook="notebooks/r1/20_cartpole_trajectories.ipynb",
        data=("data/r1/trajectories",),
        tables=("r1_cartpole_trajectory_datasets", "r1_fig05b_survival_objective"),
        timing_tables=("r1_cartpole_trajectory_datasets_timing",),
        figures=("r1_cartpole_trajectory_datasets", "r1_fig05b_survival_policy_states"),
    ),
    Stage(
        "r1_30_cartpole_models",
        notebook="notebooks/r1/30_cartpole_models.ipynb",
        inputs=("data/r1/trajectories",),
        tables=("r1_table1_model_comparison_cartpole", "r1_table2_depth_cartpole", "r1_table3_no_policy_cartpole",
                "r1_cartpole_training_variants", "r1_future_7_3_ensemble", "r1_mse_per_step"),
        figures=("r1_fig08_model_comparison", "r1_fig09_depth_test", "r1_fig10_depth_train", "r1_fig11_no_policy"),
    ),
    Stage(
        "r1_40_cartpole_more_data",
        notebook="notebooks/r1/40_cartpole_more_data.ipynb",
        inputs=("reports/tables/r1_table2_depth_cartpole.csv",),
        data=("data/r1/trajectories_more",),
        tables=("r1_future_7_1_datasets", "r1_future_7_1_depth_more_data"),
        timing_tables=("r1_future_7_1_datasets_timing",),
        figures=("r1_future_7_1_gap",),
    ),
    Stage(
        "r1_50_cartpole_ablation",
        notebook="notebooks/r1/50_cartpole_ablation.ipynb",
        inputs=("data/r1/trajectories", "reports/metrics/r1_30_cartpole_models.json", "data/r1_protocol.csv"),
        data=("data/r1/ablation",),
        tables=("r1_protocol", "r1_ablation_lqr", "r1_ablation_metric_sources", "r1_ablation_nn"),
        timing_tables=("r1_ablation_lqr_timing",),
        figures=("r1_ablation_lqr",),
    ),
    Stage(
        "r1_60_reacher_trajectories",
        notebook="notebooks/r1/60_reacher_trajectories.ipynb",
        data=("data/r1/reacher_trajectories",),
        tables=("r1_reacher_trajectory_datasets",),
        timing_tables=("r1_reacher_trajectory_datasets_timing",),
        figures=("r1_reacher_trajectory_datasets",),
    ),
    Stage(
        "r1_62_reacher_search_budget",
        notebook="notebooks/r1/62_reacher_search_budget.ipynb",
        inputs=("reports/tables/r1_reacher_trajectory_datasets.csv",),
        data=("data/r1/reacher_trajectories_lowered_budget",),
        tables=("r1_reacher_search_budget",),
        timing_tables=("r1_reacher_search_budget_timing",),
        figures=("r1_reacher_search_budget",),
        timed=True,
    ),
    Stage(
        "r1_65_reacher_models",
        notebook="notebooks/r1/65_reacher_models.ipynb",
        inputs=("data/r1/reacher_trajectories",),
        tables=("r1_table4_model_comparison_reacher", "r1_table5_depth_reacher", "r1_table6_no_policy_reacher",
                "r1_reacher_distance_from_origin", "r1_reacher_error_by_block", "r1_reacher_variants",
                "r1_reacher_one_step_seeds"),
        figures=("r1_fig12_model_comparison_reacher", "r1_fig13_depth_test_reacher", "r1_fig14_depth_train_reacher",
                 "r1_fig15_no_policy_reacher"),
    ),
    Stage(
        "r2_10_lane_dataset",
        notebook="notebooks/r2/10_lane_dataset.ipynb",
        data=("data/r2/lane_runs", "data/r2/lane_preprocessing.npz"),
        tables=("r2_dataset_scenarios", "r2_table2_1_position_range", "r2_table2_2_velocity_range",
                "r2_dataset_class_balance"),
        timing_tables=("r2_dataset_scenarios_timing",),
        figures=("r2_fig2_2_position_distribution", "r2_fig2_3_delta_distribution", "r2_lane_scenario.gif"),
        timed=True,
    ),
    Stage(
        "r2_20_lane_surrogates",
        notebook="notebooks/r2/20_lane_surrogates.ipynb",
        inputs=("data/r2/lane_runs", "data/r2/lane_preprocessing.npz"),
        data=("data/r2/surrogates",),
        tables=("r2_surrogate_cv", "r2_surrogate_cv_summary", "r2_surrogate_metrics_per_seed", "r2_surrogate_training",
                "r2_surrogate_open_loop", "r2_surrogate_closed_loop", "r2_surrogate_extensions", "r2_surrogate_fix",
                "r2_error_growth"),
        timing_tables=("r2_surrogate_cv_timing", "r2_surrogate_metrics_per_seed_timing", "r2_surrogate_training_timing",
                       "r2_surrogate_fix_timing", "r2_surrogate_timing", "r2_table6_1_surrogates"),
        figures=("r2_surrogate_cv_heatmap", "r2_surrogate_training_curves", "r2_surrogate_error_growth",
                 "r2_surrogate_extensions", "r2_fig3_3_open_loop_mlp_cnn_lstm", "r2_fig3_4_closed_loop_mlp_cnn_lstm",
                 "r2_fig3_6_open_loop_gat", "r2_fig3_7_closed_loop_gat", "r2_surrogate_fix",
                 "r2_surrogate_fix_error_growth", "r2_surrogate_timing"),
        timed=True,
    ),
    Stage(
        "r2_30_rl_agents",
        notebook="notebooks/r2/30_rl_agents.ipynb",
        inputs=("data/r2/lane_runs", "data/r2/lane_preprocessing.npz"),
        data=("data/r2/pose_agents",),
        tables=("r2_fig4_2_reward_terms", "r2_rl_learning_curves", "r2_rl_evaluation_episodes", "r2_rl_evaluation",
                "r2_rl_closed_loop"),
        timing_tables=("r2_rl_training_timing", "r2_rl_simulation_timing"),
        figures=("r2_fig4_2_reward_terms", "r2_rl_learning_curves", "r2_rl_evaluation", "r2_fig4_9_ppo_closed_loop"),
        timed=True,
    ),
    Stage(
        "r2_40_imitation",
        notebook="notebooks/r2/40_imitation.ipynb",
        inputs=("data/r2/lane_runs", "data/r2/lane_preprocessing.npz", "data/r2/pose_agents"),
        data=("data/r2/imitation",),
        tables=("r2_imitation_demonstrations", "r2_dagger_rounds", "r2_imitation_training_curves",
                "r2_imitation_evaluation_episodes", "r2_imitation_evaluation", "r2_imitation_closed_loop"),
        timing_tables=("r2_imitation_training_timing", "r2_imitation_simulation_timing",
                       "r2_table5_3_imitation_comparison"),
        figures=("r2_imitation_training_curves", "r2_imitation_rewards", "r2_fig5_1_bc_closed_loop",
                 "r2_fig5_2_dagger_closed_loop"),
        timed=True,
    ),
    Stage(
        "r2_50_model_comparison",
        notebook="notebooks/r2/50_model_comparison.ipynb",
        inputs=("data/r2/lane_runs", "data/r2/lane_preprocessing.npz", "data/r2/pose_agents", "data/r2/imitation",
                "reports/tables/r2_table6_1_surrogates.csv", "reports/metrics/r2_20_lane_surrogates.json",
                "reports/metrics/r2_20_lane_surrogates_timing.json", "reports/tables/r2_rl_training_timing.csv",
                "reports/tables/r2_rl_simulation_timing.csv", "reports/tables/r2_imitation_training_timing.csv",
                "reports/tables/r2_imitation_simulation_timing.csv"),
        tables=("r2_lanepose_setup", "r2_policies_open_loop", "r2_policies_closed_loop", "r2_table6_1_model_comparison"),
        figures=("r2_table6_1_model_comparison",),
    ),
    Stage(
        "r3_10_vehicles",
        notebook="notebooks/r3/10_vehicles.ipynb",
        tables=("r3_sec4_1_car", "r3_sec4_2_mariner_turn", "r3_sec4_10_start_draws", "r3_table1_a3c_hyperparameters"),
        timing_tables=("r3_env_step_cost",),
        figures=("r3_sec4_1_car", "r3_sec4_2_mariner_turn", "r3_sec4_10_start_draws"),
        timed=True,
    ),
    Stage(
        "r3_20_car_from_scratch",
        notebook="notebooks/r3/20_car_from_scratch.ipynb",
        data=("data/r3/car_straight", "data/r3/car_curved"),
        tables=("r3_car_training", "r3_car_performance", "r3_car_training_curves"),
        timing_tables=("r3_car_training_timing",),
        figures=("r3_fig21_car_straight_training", "r3_fig22_car_learning_progress", "r3_fig23_car_straight_performance",
                 "r3_fig24_car_curved_training", "r3_fig25_car_curved_performance"),
    ),
    Stage(
        "r3_30_ship_from_scratch",
        notebook="notebooks/r3/30_ship_from_scratch.ipynb",
        data=("data/r3/ship_straight", "data/r3/ship_curved", "data/r3/ship_straight_1s", "data/r3/ship_straight_narrow",
              "data/r3/ship_straight_uniform"),
        tables=("r3_ship_training", "r3_ship_performance", "r3_ship_training_curves"),
        timing_tables=("r3_ship_training_timing",),
        figures=("r3_fig26_ship_training_10s", "r3_fig29_ship_training_1s", "r3_sec5_2_ship_narrow_gaussian_training",
                 "r3_sec5_reward_shape_training", "r3_fig27_ship_straight_performance", "r3_fig28_ship_curved_performance",
                 "r3_fig30_ship_straight_1s_performance", "r3_sec5_2_ship_narrow_gaussian_performance"),
    ),
    Stage(
        "r3_40_transfer_and_timing",
        notebook="notebooks/r3/40_transfer_and_timing.ipynb",
        inputs=("data/r3/ship_straight", "data/r3/car_straight", "data/r3/car_curved"),
        data=("data/r3/car_finetune",),
        tables=("r3_transfer_training", "r3_transfer_performance", "r3_results_facts"),
        timing_tables=("r3_transfer_training_timing", "r3_results_facts_timing", "r3_table2_timing_per_step",
                       "r3_transfer_learning_timing"),
        figures=("r3_fig31_finetune_training", "r3_fig32_zero_shot_transfer", "r3_fig33_finetuned_performance"),
        timed=True,
    ),
    Stage(
        "r3_50_steering_penalty",
        notebook="notebooks/r3/50_steering_penalty.ipynb",
        inputs=("data/r3/car_straight", "data/r3/ship_curved"),
        data=("data/r3/car_straight_beta01", "data/r3/ship_curved_beta04", "data/r3/car_straight_beta01_per_s",
              "data/r3/ship_curved_beta04_per_s"),
        tables=("r3_penalty_training", "r3_penalty_performance"),
        timing_tables=("r3_penalty_training_timing",),
        figures=("r3_fig34_steering_penalty_car", "r3_fig35_penalty_circling_ship", "r3_fig35_penalty_circling_ship_per_s"),
    ),
    Stage(
        "r3_60_a3c_stability",
        notebook="notebooks/r3/60_a3c_stability.ipynb",
        data=("data/r3/a3c_stability",),
        tables=("r3_a3c_stability_runs", "r3_a3c_stability"),
        timing_tables=("r3_a3c_stability_runs_timing",),
        figures=("r3_a3c_stability_curves",),
    ),
    Stage(
        "r3_60_a3c_stability_car",
        notebook="notebooks/r3/60_a3c_stability.ipynb",
        data=("data/r3/a3c_stability_car",),
        tables=("r3_a3c_stability_runs_car", "r3_a3c_stability_car"),
        timing_tables=("r3_a3c_stability_runs_timing_car",),
        figures=("r3_a3c_stability_curves_car",),
    ),
)


def _by_name(name: str) -> Stage:
    return next(s for s in _PRIMARY if s.name == name)


def _lr(name: str, runs: tuple[str, ...], reads: tuple[str, ...] = ()) -> Stage:
    """The actor-lr-1e-4 declared-variant stage of an R3 notebook: its runs under data/r3/actor_lr_1e-4."""
    return variant_of(_by_name(name), "_lr1e4", tuple(f"{R3_LR}/{r}" for r in runs), tuple(f"{R3_LR}/{r}" for r in reads))


_R3_SHIP_RUNS = ("ship_straight", "ship_curved", "ship_straight_1s", "ship_straight_narrow", "ship_straight_uniform")
_R3_VARIANTS: tuple[Stage, ...] = (
    _lr("r3_20_car_from_scratch", ("car_straight", "car_curved")),
    _lr("r3_30_ship_from_scratch", _R3_SHIP_RUNS),
    _lr("r3_40_transfer_and_timing", ("car_finetune",), ("ship_straight", "car_straight", "car_curved")),
    _lr("r3_50_steering_penalty", ("car_straight_beta01", "ship_curved_beta04", "car_straight_beta01_per_s",
                                   "ship_curved_beta04_per_s"), ("car_straight", "ship_curved")),
)
_R3_RUN_DATA = tuple(d for s in _PRIMARY + _R3_VARIANTS if s.name.startswith(("r3_2", "r3_3", "r3_4", "r3_5", "r3_6"))
                     for d in s.data)

STAGES: tuple[Stage, ...] = _PRIMARY + _R3_VARIANTS + (
    Stage(
        "r3_70_a3c_runs",
        notebook="notebooks/r3/70_a3c_runs.ipynb",
        inputs=_R3_RUN_DATA,
        tables=("r3_a3c_run_diagnosis", "r3_a3c_aggregates", "r3_a3c_variants_side_by_side"),
        figures=("r3_a3c_update_sizes",),
    ),
    Stage(
        "benchmarks",
        scripts=(
            "benchmarks/cartpole_rollout.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed}",
            "benchmarks/cmaes_population_rollout.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed} --depths 1",
            "benchmarks/a3c_workers.py --episodes-per-worker ${benchmarks.a3c_episodes_per_worker} --seed ${benchmarks.seed}",
            "benchmarks/lane_surrogate_speed.py --steps ${benchmarks.lane_steps} --repeats ${benchmarks.lane_repeats} "
            "--seed ${benchmarks.seed}",
            "benchmarks/reacher_batched_rollout.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed}",
            # reads r2_30_rl_agents' n_envs, log_std_init, n_history, episode_length from params.yaml
            "benchmarks/lane_pose_speed.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed}",
        ),
        inputs=("data/r2/surrogates", "data/r2/lane_runs", "data/r2/lane_preprocessing.npz"),
        benchmarks=("cartpole_batched_rollout", "cmaes_population_rollout", "r1_dataset_generation", "a3c_workers_car",
                    "a3c_workers_ship", "r3_env_step_cost", "lane_surrogate_speed", "reacher_batched_rollout",
                    "lane_pose_env_steps", "lane_pose_ppo_throughput", "lane_pose_policy_closed_loop"),
        timed=True,
    ),
)

#: Curves a user compares across experiments (``dvc plots diff``).
PLOTS: tuple[Plot, ...] = (
    Plot("r2_error_growth", "t_s",
         ("mlp_ade_m", "cnn_ade_m", "lstm_ade_m", "gcn_ade_m", "gat_ade_m", "constant_velocity_ade_m",
          "constant_turn_rate_ade_m"),
         "R2: closed-loop error growth", "closed-loop time (s)", "ADE (m)"),
    Plot("r1_mse_per_step", "t_s", ("mse_depth_0", "mse_depth_1", "mse_depth_3", "mse_depth_5"),
         "R1: trajectory-based model test MSE per step (Figure 9)", "time (s)", "MSE (eq. 21, per step)"),
    Plot("r3_car_training_curves", "episode", ("car_straight_seed0", "car_curved_seed0"),
         "R3: car training (seed 0)", "episode", "scaled episode reward (50-episode moving average)"),
    Plot("r3_ship_training_curves", "episode", ("ship_straight_seed0", "ship_curved_seed0", "ship_straight_1s_seed0"),
         "R3: Mariner training (seed 0)", "episode", "scaled episode reward (50-episode moving average)"),
)

REPORT_SOURCE = "src/reprolib/pipeline/report.py"
REPORT_INPUTS = ("data/claims/registry.csv", "data/claims/beyond.csv", "data/paper_values")
REPORT_OUTPUTS = ("reports/README.md", "reports/r1.md", "reports/r2.md", "reports/r3.md", "reports/claims.csv",
                  "reports/figures/summary_verdicts.png")
REPORT_METRICS = "reports/metrics/report.json"


def stage(name: str) -> Stage:
    """The stage called ``name``; ``KeyError`` listing the stage names otherwise."""
    for s in STAGES:
        if s.name == name:
            return s
    raise KeyError(f"unknown stage {name!r}; stages: {', '.join(s.name for s in STAGES)}")


def stages_of_notebook(notebook: str) -> list[Stage]:
    """The stages that run ``notebook``: its own (named after it) first, then its declared variants."""
    matches = sorted((s for s in STAGES if s.notebook == notebook), key=lambda s: s.name != stage_name(notebook))
    if not matches or matches[0].name != stage_name(notebook):
        raise KeyError(f"{notebook} has no stage named {stage_name(notebook)!r}")
    return matches


def stage_of_notebook(notebook: str) -> Stage:
    """The notebook's own stage (named after it)."""
    return stages_of_notebook(notebook)[0]


def prerequisites(s: Stage) -> list[str]:
    """The notebooks whose outputs ``s`` reads: they must run first, into the same ``output_root``."""
    producers = {p: other for other in STAGES for p in list(other.data) + other.report_outputs}
    needed = [producers[i].notebook for i in s.inputs if i in producers and producers[i].notebook]
    return list(dict.fromkeys(needed))


def code_deps(sources, root: Path = PROJECT_ROOT) -> list[str]:
    """The source files themselves, their ``src/reprolib`` closure and the committed inputs they name."""
    closure = source_closure(*sources, root=root)
    texts = [source_text(root / f) for f in list(sources) + closure if not f.endswith(".urdf")]
    named = [d for d in COMMITTED_INPUTS if any(Path(d).name in t for t in texts)]
    return list(sources) + closure + named


def stage_deps(s: Stage, root: Path = PROJECT_ROOT) -> list[str]:
    """Everything a stage's result depends on: code closure (+ the notebook runner), then its inputs."""
    runner = source_closure(RUNNER, root=root) + [RUNNER] if s.notebook else []
    deps = code_deps(s.sources, root) + runner + list(s.inputs)
    return list(dict.fromkeys(deps))          # unique, first occurrence order


def cmd_sources(cmd: str | list[str]) -> list[str]:
    """The notebooks, scripts and ``python -m reprolib...`` modules that a dvc.yaml ``cmd`` runs."""
    sources = []
    for line in [cmd] if isinstance(cmd, str) else cmd:
        words = line.split()
        sources += [w for w in words if w.endswith((".ipynb", ".py")) and not w.startswith("-")]
        sources += [str(module_file(words[i + 1])) for i, w in enumerate(words[:-1])
                    if w == "-m" and module_file(words[i + 1]) is not None]
    return list(dict.fromkeys(sources))


def missing_deps(stages: dict, root: Path = PROJECT_ROOT) -> dict[str, list[str]]:
    """For the ``stages:`` mapping of a dvc.yaml (hand-written or generated): per stage, the files its
    command's code imports (transitively, :func:`code_deps`) that its ``deps`` lack. Empty if complete."""
    problems = {}
    for name, entry in stages.items():
        deps = set(entry.get("deps", []))
        needed = code_deps(cmd_sources(entry["cmd"]), root)
        missing = [f for f in needed if f not in deps]
        if missing:
            problems[name] = missing
    return problems


def _cmd(s: Stage) -> str | list[str]:
    if s.notebook:
        own = s.name == stage_name(s.notebook)
        return f"python -m reprolib.pipeline.run_notebook {s.notebook}" + ("" if own else f" {s.name}")
    return [f"python {script}" for script in s.scripts]


def _uncached(paths) -> list:
    return [{p: {"cache": False}} for p in paths]


def dvc_stages(root: Path = PROJECT_ROOT) -> dict:
    """The ``stages:`` mapping of dvc.yaml."""
    stages = {}
    for s in STAGES:
        outs = list(s.data) + _uncached(s.table_files() + s.figure_files
                                        + [f"{BENCHMARKS}/{b}.json" for b in s.benchmarks])
        if s.metrics_files:
            full, headline, timing = s.metrics_files
            outs += _uncached([full, timing])
        entry = {"cmd": _cmd(s), "deps": stage_deps(s, root), "params": [s.name], "outs": outs}
        if s.metrics_files:
            entry["metrics"] = _uncached([headline])
        stages[s.name] = entry
    report_inputs = [p for s in STAGES for p in s.report_outputs if not p.endswith(".md")]
    stages["report"] = {
        "cmd": "python -m reprolib.pipeline.report",
        "deps": list(dict.fromkeys(code_deps([REPORT_SOURCE], root) + list(REPORT_INPUTS) + report_inputs)),
        "outs": _uncached(REPORT_OUTPUTS),
        "metrics": _uncached([REPORT_METRICS]),
    }
    return stages


def dvc_plots() -> list:
    return [{p.table: {"x": p.x, "y": {f"{TABLES}/{p.table}.csv": list(p.y)}, "title": p.title,
                       "x_label": p.x_label, "y_label": p.y_label, "template": "linear"}} for p in PLOTS]


HEADER = """\
# GENERATED from src/reprolib/pipeline/stages.py by `python -m reprolib.pipeline.stages`: edit the table
# there, not this file (a test fails when they differ). Each notebook stage runs its notebook through
# papermill with its params.yaml section (reprolib.pipeline.run_notebook); its deps are the notebook's
# import closure in src/reprolib (computed), its inputs and params. Report artifacts are `cache: false`
# (committed to git); bulky data under data/ is DVC-cached. No stage depends on an executed notebook.
"""


def dvc_yaml_text(root: Path = PROJECT_ROOT) -> str:
    doc = {"stages": dvc_stages(root)}
    if PLOTS:
        doc["plots"] = dvc_plots()
    text = yaml.safe_dump(doc, sort_keys=False, width=120, default_flow_style=False)
    return HEADER + re.sub(r"^( *- .+):\n +cache: false$", r"\1: {cache: false}", text, flags=re.M)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="Write (or --check) dvc.yaml from the stage table.")
    parser.add_argument("--check", action="store_true", help="exit 1 if dvc.yaml is not the generated text")
    args = parser.parse_args(argv)
    path = PROJECT_ROOT / "dvc.yaml"
    text = dvc_yaml_text()
    if args.check:
        problems = missing_deps(yaml.safe_load(path.read_text())["stages"])
        for name, missing in problems.items():
            print(f"stage {name} lacks deps: {', '.join(missing)}", file=sys.stderr)
        if path.read_text() != text:
            print("dvc.yaml differs from the stage table: run `python -m reprolib.pipeline.stages`", file=sys.stderr)
            return 1
        return 1 if problems else 0
    from .atomic import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
