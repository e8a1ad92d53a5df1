# One stage per notebook (papermill, paper-scale values from params.yaml), a benchmarks stage and
# the report stage. Small report artifacts are `cache: false` (committed to git, so a visitor sees
# results without running anything); bulky data under data/ is DVC-cached (rebuilt on a fresh clone).
# Downstream stages depend on data files and tables, never on executed notebooks.
stages:
  r1_10_cartpole_lqr:
    cmd: >-
      mkdir -p reports/executed/r1 && papermill notebooks/r1/10_cartpole_lqr.ipynb reports/executed/r1/10_cartpole_lqr.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r1_10_cartpole_lqr.seed}
      -p n_rollouts ${r1_10_cartpole_lqr.n_rollouts}
      -p horizon ${r1_10_cartpole_lqr.horizon}
      -p init_scale ${r1_10_cartpole_lqr.init_scale}
      -p integrator ${r1_10_cartpole_lqr.integrator}
    deps:
      - notebooks/r1/10_cartpole_lqr.ipynb
      - src/reprolib/experiments/r1_cartpole_lqr.py
      - src/reprolib/envs/cartpole.py
      - src/reprolib/policies/lqr.py
      - src/reprolib/analysis/linear_systems.py
      - src/reprolib/plotting.py
      - src/reprolib/pipeline/artifacts.py
    params:
      - r1_10_cartpole_lqr
    outs:
      - data/r1/cartpole_lqr_rollouts.npz
      - reports/tables/r1_fig04_poles_zeros.csv: {cache: false}
      - reports/tables/r1_fig04_poles_zeros.md: {cache: false}
      - reports/tables/r1_fig05a_lqr_states.csv: {cache: false}
      - reports/tables/r1_fig05a_lqr_states.md: {cache: false}
      - reports/figures/r1_fig04a_poles_open_loop.png: {cache: false}
      - reports/figures/r1_fig04b_poles_lqr.png: {cache: false}
      - reports/figures/r1_fig05a_lqr_states.png: {cache: false}
    metrics:
      - reports/metrics/r1_10_cartpole_lqr.json: {cache: false}

  r1_20_cartpole_trajectories:
    cmd: >-
      mkdir -p reports/executed/r1 && papermill notebooks/r1/20_cartpole_trajectories.ipynb reports/executed/r1/20_cartpole_trajectories.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r1_20_cartpole_trajectories.seed}
      -p n_train ${r1_20_cartpole_trajectories.n_train}
      -p n_test ${r1_20_cartpole_trajectories.n_test}
      -p popsize ${r1_20_cartpole_trajectories.popsize}
      -p max_iter ${r1_20_cartpole_trajectories.max_iter}
      -p n_survival_runs ${r1_20_cartpole_trajectories.n_survival_runs}
      -p n_workers ${r1_20_cartpole_trajectories.n_workers}
    deps:
      - notebooks/r1/20_cartpole_trajectories.ipynb
      - src/reprolib/experiments/r1_cartpole_trajectories.py
      - src/reprolib/policies/trajectories.py
      - src/reprolib/policies/cmaes.py
      - src/reprolib/policies/nn.py
      - src/reprolib/policies/lqr.py
      - src/reprolib/envs/cartpole.py
      - src/reprolib/plotting.py
    params:
      - r1_20_cartpole_trajectories
    outs:
      - data/r1/trajectories
      - reports/tables/r1_cartpole_trajectory_datasets.csv: {cache: false}
      - reports/tables/r1_cartpole_trajectory_datasets.md: {cache: false}
      - reports/tables/r1_fig05b_survival_objective.csv: {cache: false}
      - reports/tables/r1_fig05b_survival_objective.md: {cache: false}
      - reports/figures/r1_cartpole_trajectory_datasets.png: {cache: false}
      - reports/figures/r1_fig05b_survival_policy_states.png: {cache: false}
    metrics:
      - reports/metrics/r1_20_cartpole_trajectories.json: {cache: false}

  r1_30_cartpole_models:
    cmd: >-
      mkdir -p reports/executed/r1 && papermill notebooks/r1/30_cartpole_models.ipynb reports/executed/r1/30_cartpole_models.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r1_30_cartpole_models.seed}
      -p n_seeds ${r1_30_cartpole_models.n_seeds}
      -p trajectory_epochs ${r1_30_cartpole_models.trajectory_epochs}
      -p one_step_epochs ${r1_30_cartpole_models.one_step_epochs}
      -p ensemble_size ${r1_30_cartpole_models.ensemble_size}
      -p n_boot ${r1_30_cartpole_models.n_boot}
    deps:
      - notebooks/r1/30_cartpole_models.ipynb
      - data/r1/trajectories
      - src/reprolib/experiments/r1_cartpole_models.py
      - src/reprolib/models
      - src/reprolib/analysis/prediction_metrics.py
      - src/reprolib/plotting.py
    params:
      - r1_30_cartpole_models
    outs:
      - reports/tables/r1_table1_model_comparison_cartpole.csv: {cache: false}
      - reports/tables/r1_table1_model_comparison_cartpole.md: {cache: false}
      - reports/tables/r1_table2_depth_cartpole.csv: {cache: false}
      - reports/tables/r1_table2_depth_cartpole.md: {cache: false}
      - reports/tables/r1_table3_no_policy_cartpole.csv: {cache: false}
      - reports/tables/r1_table3_no_policy_cartpole.md: {cache: false}
      - reports/tables/r1_cartpole_training_variants.csv: {cache: false}
      - reports/tables/r1_cartpole_training_variants.md: {cache: false}
      - reports/tables/r1_future_7_3_ensemble.csv: {cache: false}
      - reports/tables/r1_future_7_3_ensemble.md: {cache: false}
      - reports/figures/r1_fig08_model_comparison.png: {cache: false}
      - reports/figures/r1_fig09_depth_test.png: {cache: false}
      - reports/figures/r1_fig10_depth_train.png: {cache: false}
      - reports/figures/r1_fig11_no_policy.png: {cache: false}
    metrics:
      - reports/metrics/r1_30_cartpole_models.json: {cache: false}

  r1_40_cartpole_more_data:
    cmd: >-
      mkdir -p reports/executed/r1 && papermill notebooks/r1/40_cartpole_more_data.ipynb reports/executed/r1/40_cartpole_more_data.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r1_40_cartpole_more_data.seed}
      -p n_train ${r1_40_cartpole_more_data.n_train}
      -p n_test ${r1_40_cartpole_more_data.n_test}
      -p popsize ${r1_40_cartpole_more_data.popsize}
      -p max_iter ${r1_40_cartpole_more_data.max_iter}
      -p n_workers ${r1_40_cartpole_more_data.n_workers}
      -p n_seeds ${r1_40_cartpole_more_data.n_seeds}
      -p trajectory_epochs ${r1_40_cartpole_more_data.trajectory_epochs}
      -p n_boot ${r1_40_cartpole_more_data.n_boot}
    deps:
      - notebooks/r1/40_cartpole_more_data.ipynb
      - reports/tables/r1_table2_depth_cartpole.csv
      - src/reprolib/experiments/r1_cartpole_more_data.py
      - src/reprolib/experiments/r1_cartpole_models.py
      - src/reprolib/experiments/r1_cartpole_trajectories.py
      - src/reprolib/policies/trajectories.py
      - src/reprolib/policies/cmaes.py
      - src/reprolib/models
    params:
      - r1_40_cartpole_more_data
    outs:
      - data/r1/trajectories_more
      - reports/tables/r1_future_7_1_datasets.csv: {cache: false}
      - reports/tables/r1_future_7_1_datasets.md: {cache: false}
      - reports/tables/r1_future_7_1_depth_more_data.csv: {cache: false}
      - reports/tables/r1_future_7_1_depth_more_data.md: {cache: false}
      - reports/figures/r1_future_7_1_gap.png: {cache: false}
    metrics:
      - reports/metrics/r1_40_cartpole_more_data.json: {cache: false}

  benchmarks:
    cmd:
      - python benchmarks/cartpole_rollout.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed}
      - python benchmarks/cmaes_population_rollout.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed} --depths 1
    deps:
      - benchmarks/cartpole_rollout.py
      - benchmarks/cmaes_population_rollout.py
      - src/reprolib/envs/cartpole.py
      - src/reprolib/policies/nn.py
      - src/reprolib/policies/cmaes.py
      - src/reprolib/policies/trajectories.py
      - src/reprolib/pipeline/benchmark.py
    params:
      - benchmarks
    outs:
      - reports/benchmarks/cartpole_batched_rollout.json: {cache: false}
      - reports/benchmarks/cmaes_population_rollout.json: {cache: false}
      - reports/benchmarks/r1_dataset_generation.json: {cache: false}

  report:
    cmd: python -m reprolib.pipeline.report
    deps:
      - src/reprolib/pipeline/report.py
      - src/reprolib/pipeline/claims.py
      - data/claims/registry.csv
      - data/paper_values
      - reports/tables/r1_fig04_poles_zeros.csv
      - reports/tables/r1_fig05a_lqr_states.csv
      - reports/figures/r1_fig04a_poles_open_loop.png
      - reports/figures/r1_fig04b_poles_lqr.png
      - reports/figures/r1_fig05a_lqr_states.png
      - reports/metrics/r1_10_cartpole_lqr.json
      - reports/tables/r1_cartpole_trajectory_datasets.csv
      - reports/tables/r1_fig05b_survival_objective.csv
      - reports/figures/r1_cartpole_trajectory_datasets.png
      - reports/figures/r1_fig05b_survival_policy_states.png
      - reports/metrics/r1_20_cartpole_trajectories.json
      - reports/tables/r1_table1_model_comparison_cartpole.csv
      - reports/tables/r1_table2_depth_cartpole.csv
      - reports/tables/r1_table3_no_policy_cartpole.csv
      - reports/tables/r1_cartpole_training_variants.csv
      - reports/tables/r1_future_7_3_ensemble.csv
      - reports/figures/r1_fig08_model_comparison.png
      - reports/figures/r1_fig09_depth_test.png
      - reports/figures/r1_fig10_depth_train.png
      - reports/figures/r1_fig11_no_policy.png
      - reports/metrics/r1_30_cartpole_models.json
      - reports/tables/r1_future_7_1_datasets.csv
      - reports/tables/r1_future_7_1_depth_more_data.csv
      - reports/figures/r1_future_7_1_gap.png
      - reports/metrics/r1_40_cartpole_more_data.json
      - reports/benchmarks/cartpole_batched_rollout.json
      - reports/benchmarks/cmaes_population_rollout.json
      - reports/benchmarks/r1_dataset_generation.json
    outs:
      - reports/README.md: {cache: false}
      - reports/claims.csv: {cache: false}
    metrics:
      - reports/metrics/report.json: {cache: false}
