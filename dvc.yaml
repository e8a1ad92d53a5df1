# GENERATED from src/reprolib/pipeline/stages.py by `python -m reprolib.pipeline.stages`: edit the table
# there, not this file (a test fails when they differ). Each notebook stage runs its notebook through
# papermill with its params.yaml section (reprolib.pipeline.run_notebook); its deps are the notebook's
# import closure in src/reprolib (computed), its inputs and params. Report artifacts are `cache: false`
# (committed to git); bulky data under data/ is DVC-cached. No stage depends on an executed notebook.
stages:
  r1_10_cartpole_lqr:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r1/10_cartpole_lqr.ipynb
    deps:
    - notebooks/r1/10_cartpole_lqr.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/analysis/__init__.py
    - src/reprolib/analysis/linear_systems.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/cartpole.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r1_cartpole_lqr.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r1.py
    - src/reprolib/policies/__init__.py
    - src/reprolib/policies/lqr.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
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
    - reports/metrics/r1_10_cartpole_lqr.json: {cache: false}
    - reports/metrics/r1_10_cartpole_lqr_timing.json: {cache: false}
    metrics:
    - reports/metrics/r1_10_cartpole_lqr_headline.json: {cache: false}
  r1_20_cartpole_trajectories:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r1/20_cartpole_trajectories.ipynb
    deps:
    - notebooks/r1/20_cartpole_trajectories.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/cartpole.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r1_cartpole_trajectories.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r1.py
    - src/reprolib/policies/__init__.py
    - src/reprolib/policies/cmaes.py
    - src/reprolib/policies/lqr.py
    - src/reprolib/policies/nn.py
    - src/reprolib/policies/trajectories.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    params:
    - r1_20_cartpole_trajectories
    outs:
    - data/r1/trajectories
    - reports/tables/r1_cartpole_trajectory_datasets.csv: {cache: false}
    - reports/tables/r1_cartpole_trajectory_datasets.md: {cache: false}
    - reports/tables/r1_fig05b_survival_objective.csv: {cache: false}
    - reports/tables/r1_fig05b_survival_objective.md: {cache: false}
    - reports/tables/r1_cartpole_trajectory_datasets_timing.csv: {cache: false}
    - reports/tables/r1_cartpole_trajectory_datasets_timing.md: {cache: false}
    - reports/figures/r1_cartpole_trajectory_datasets.png: {cache: false}
    - reports/figures/r1_fig05b_survival_policy_states.png: {cache: false}
    - reports/metrics/r1_20_cartpole_trajectories.json: {cache: false}
    - reports/metrics/r1_20_cartpole_trajectories_timing.json: {cache: false}
    metrics:
    - reports/metrics/r1_20_cartpole_trajectories_headline.json: {cache: false}
  r1_30_cartpole_models:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r1/30_cartpole_models.ipynb
    deps:
    - notebooks/r1/30_cartpole_models.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/analysis/__init__.py
    - src/reprolib/analysis/prediction_metrics.py
    - src/reprolib/common/__init__.py
    - src/reprolib/common/torch_training.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/cartpole.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r1_cartpole_models.py
    - src/reprolib/experiments/r1_cartpole_trajectories.py
    - src/reprolib/models/__init__.py
    - src/reprolib/models/normalize.py
    - src/reprolib/models/one_step.py
    - src/reprolib/models/trajectory.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r1.py
    - src/reprolib/policies/__init__.py
    - src/reprolib/policies/cmaes.py
    - src/reprolib/policies/lqr.py
    - src/reprolib/policies/nn.py
    - src/reprolib/policies/trajectories.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r1/trajectories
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
    - reports/tables/r1_mse_per_step.csv: {cache: false}
    - reports/tables/r1_mse_per_step.md: {cache: false}
    - reports/figures/r1_fig08_model_comparison.png: {cache: false}
    - reports/figures/r1_fig09_depth_test.png: {cache: false}
    - reports/figures/r1_fig10_depth_train.png: {cache: false}
    - reports/figures/r1_fig11_no_policy.png: {cache: false}
    - reports/metrics/r1_30_cartpole_models.json: {cache: false}
    - reports/metrics/r1_30_cartpole_models_timing.json: {cache: false}
    metrics:
    - reports/metrics/r1_30_cartpole_models_headline.json: {cache: false}
  r1_40_cartpole_more_data:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r1/40_cartpole_more_data.ipynb
    deps:
    - notebooks/r1/40_cartpole_more_data.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/analysis/__init__.py
    - src/reprolib/analysis/prediction_metrics.py
    - src/reprolib/common/__init__.py
    - src/reprolib/common/torch_training.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/cartpole.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r1_cartpole_models.py
    - src/reprolib/experiments/r1_cartpole_more_data.py
    - src/reprolib/experiments/r1_cartpole_trajectories.py
    - src/reprolib/models/__init__.py
    - src/reprolib/models/normalize.py
    - src/reprolib/models/one_step.py
    - src/reprolib/models/trajectory.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/policies/__init__.py
    - src/reprolib/policies/cmaes.py
    - src/reprolib/policies/lqr.py
    - src/reprolib/policies/nn.py
    - src/reprolib/policies/trajectories.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - reports/tables/r1_table2_depth_cartpole.csv
    params:
    - r1_40_cartpole_more_data
    outs:
    - data/r1/trajectories_more
    - reports/tables/r1_future_7_1_datasets.csv: {cache: false}
    - reports/tables/r1_future_7_1_datasets.md: {cache: false}
    - reports/tables/r1_future_7_1_depth_more_data.csv: {cache: false}
    - reports/tables/r1_future_7_1_depth_more_data.md: {cache: false}
    - reports/tables/r1_future_7_1_datasets_timing.csv: {cache: false}
    - reports/tables/r1_future_7_1_datasets_timing.md: {cache: false}
    - reports/figures/r1_future_7_1_gap.png: {cache: false}
    - reports/metrics/r1_40_cartpole_more_data.json: {cache: false}
    - reports/metrics/r1_40_cartpole_more_data_timing.json: {cache: false}
    metrics:
    - reports/metrics/r1_40_cartpole_more_data_headline.json: {cache: false}
  r1_50_cartpole_ablation:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r1/50_cartpole_ablation.ipynb
    deps:
    - notebooks/r1/50_cartpole_ablation.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/analysis/__init__.py
    - src/reprolib/analysis/prediction_metrics.py
    - src/reprolib/common/__init__.py
    - src/reprolib/common/torch_training.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/cartpole.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r1_cartpole_ablation.py
    - src/reprolib/experiments/r1_cartpole_models.py
    - src/reprolib/experiments/r1_cartpole_trajectories.py
    - src/reprolib/models/__init__.py
    - src/reprolib/models/normalize.py
    - src/reprolib/models/one_step.py
    - src/reprolib/models/trajectory.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/policies/__init__.py
    - src/reprolib/policies/cmaes.py
    - src/reprolib/policies/lqr.py
    - src/reprolib/policies/nn.py
    - src/reprolib/policies/trajectories.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r1/trajectories
    - reports/metrics/r1_30_cartpole_models.json
    - data/r1_protocol.csv
    params:
    - r1_50_cartpole_ablation
    outs:
    - data/r1/ablation
    - reports/tables/r1_protocol.csv: {cache: false}
    - reports/tables/r1_protocol.md: {cache: false}
    - reports/tables/r1_ablation_lqr.csv: {cache: false}
    - reports/tables/r1_ablation_lqr.md: {cache: false}
    - reports/tables/r1_ablation_metric_sources.csv: {cache: false}
    - reports/tables/r1_ablation_metric_sources.md: {cache: false}
    - reports/tables/r1_ablation_nn.csv: {cache: false}
    - reports/tables/r1_ablation_nn.md: {cache: false}
    - reports/tables/r1_ablation_lqr_timing.csv: {cache: false}
    - reports/tables/r1_ablation_lqr_timing.md: {cache: false}
    - reports/figures/r1_ablation_lqr.png: {cache: false}
    - reports/metrics/r1_50_cartpole_ablation.json: {cache: false}
    - reports/metrics/r1_50_cartpole_ablation_timing.json: {cache: false}
    metrics:
    - reports/metrics/r1_50_cartpole_ablation_headline.json: {cache: false}
  r1_60_reacher_trajectories:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r1/60_reacher_trajectories.ipynb
    deps:
    - notebooks/r1/60_reacher_trajectories.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/arm_dynamics.py
    - src/reprolib/envs/assets/reacher3d.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/cartpole.py
    - src/reprolib/envs/reacher.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r1_reacher_trajectories.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r1.py
    - src/reprolib/policies/__init__.py
    - src/reprolib/policies/cmaes.py
    - src/reprolib/policies/lqr.py
    - src/reprolib/policies/nn.py
    - src/reprolib/policies/pid.py
    - src/reprolib/policies/reacher_trajectories.py
    - src/reprolib/policies/trajectories.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    params:
    - r1_60_reacher_trajectories
    outs:
    - data/r1/reacher_trajectories
    - reports/tables/r1_reacher_trajectory_datasets.csv: {cache: false}
    - reports/tables/r1_reacher_trajectory_datasets.md: {cache: false}
    - reports/tables/r1_reacher_trajectory_datasets_timing.csv: {cache: false}
    - reports/tables/r1_reacher_trajectory_datasets_timing.md: {cache: false}
    - reports/figures/r1_reacher_trajectory_datasets.png: {cache: false}
    - reports/metrics/r1_60_reacher_trajectories.json: {cache: false}
    - reports/metrics/r1_60_reacher_trajectories_timing.json: {cache: false}
    metrics:
    - reports/metrics/r1_60_reacher_trajectories_headline.json: {cache: false}
  r1_62_reacher_search_budget:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r1/62_reacher_search_budget.ipynb
    deps:
    - notebooks/r1/62_reacher_search_budget.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/arm_dynamics.py
    - src/reprolib/envs/assets/reacher3d.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/cartpole.py
    - src/reprolib/envs/reacher.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r1_reacher_search_budget.py
    - src/reprolib/experiments/r1_reacher_trajectories.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/policies/__init__.py
    - src/reprolib/policies/cmaes.py
    - src/reprolib/policies/lqr.py
    - src/reprolib/policies/nn.py
    - src/reprolib/policies/pid.py
    - src/reprolib/policies/reacher_trajectories.py
    - src/reprolib/policies/trajectories.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - reports/tables/r1_reacher_trajectory_datasets.csv
    params:
    - r1_62_reacher_search_budget
    outs:
    - data/r1/reacher_trajectories_lowered_budget
    - reports/tables/r1_reacher_search_budget.csv: {cache: false}
    - reports/tables/r1_reacher_search_budget.md: {cache: false}
    - reports/tables/r1_reacher_search_budget_timing.csv: {cache: false}
    - reports/tables/r1_reacher_search_budget_timing.md: {cache: false}
    - reports/figures/r1_reacher_search_budget.png: {cache: false}
    - reports/metrics/r1_62_reacher_search_budget.json: {cache: false}
    - reports/metrics/r1_62_reacher_search_budget_timing.json: {cache: false}
    metrics:
    - reports/metrics/r1_62_reacher_search_budget_headline.json: {cache: false}
  r1_65_reacher_models:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r1/65_reacher_models.ipynb
    deps:
    - notebooks/r1/65_reacher_models.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/analysis/__init__.py
    - src/reprolib/analysis/prediction_metrics.py
    - src/reprolib/common/__init__.py
    - src/reprolib/common/torch_training.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/arm_dynamics.py
    - src/reprolib/envs/assets/reacher3d.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/cartpole.py
    - src/reprolib/envs/reacher.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r1_cartpole_models.py
    - src/reprolib/experiments/r1_cartpole_trajectories.py
    - src/reprolib/experiments/r1_reacher_models.py
    - src/reprolib/experiments/r1_reacher_trajectories.py
    - src/reprolib/models/__init__.py
    - src/reprolib/models/normalize.py
    - src/reprolib/models/one_step.py
    - src/reprolib/models/trajectory.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r1.py
    - src/reprolib/policies/__init__.py
    - src/reprolib/policies/cmaes.py
    - src/reprolib/policies/lqr.py
    - src/reprolib/policies/nn.py
    - src/reprolib/policies/pid.py
    - src/reprolib/policies/reacher_trajectories.py
    - src/reprolib/policies/trajectories.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r1/reacher_trajectories
    params:
    - r1_65_reacher_models
    outs:
    - reports/tables/r1_table4_model_comparison_reacher.csv: {cache: false}
    - reports/tables/r1_table4_model_comparison_reacher.md: {cache: false}
    - reports/tables/r1_table5_depth_reacher.csv: {cache: false}
    - reports/tables/r1_table5_depth_reacher.md: {cache: false}
    - reports/tables/r1_table6_no_policy_reacher.csv: {cache: false}
    - reports/tables/r1_table6_no_policy_reacher.md: {cache: false}
    - reports/tables/r1_reacher_distance_from_origin.csv: {cache: false}
    - reports/tables/r1_reacher_distance_from_origin.md: {cache: false}
    - reports/tables/r1_reacher_error_by_block.csv: {cache: false}
    - reports/tables/r1_reacher_error_by_block.md: {cache: false}
    - reports/tables/r1_reacher_variants.csv: {cache: false}
    - reports/tables/r1_reacher_variants.md: {cache: false}
    - reports/tables/r1_reacher_one_step_seeds.csv: {cache: false}
    - reports/tables/r1_reacher_one_step_seeds.md: {cache: false}
    - reports/figures/r1_fig12_model_comparison_reacher.png: {cache: false}
    - reports/figures/r1_fig13_depth_test_reacher.png: {cache: false}
    - reports/figures/r1_fig14_depth_train_reacher.png: {cache: false}
    - reports/figures/r1_fig15_no_policy_reacher.png: {cache: false}
    - reports/metrics/r1_65_reacher_models.json: {cache: false}
    - reports/metrics/r1_65_reacher_models_timing.json: {cache: false}
    metrics:
    - reports/metrics/r1_65_reacher_models_headline.json: {cache: false}
  r2_10_lane_dataset:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r2/10_lane_dataset.ipynb
    deps:
    - notebooks/r2/10_lane_dataset.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/bullet.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r2_lane_dataset.py
    - src/reprolib/lane/__init__.py
    - src/reprolib/lane/assets/diff_drive_robot.urdf
    - src/reprolib/lane/behaviour.py
    - src/reprolib/lane/dataset.py
    - src/reprolib/lane/simulator.py
    - src/reprolib/lane/track.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    params:
    - r2_10_lane_dataset
    outs:
    - data/r2/lane_runs
    - data/r2/lane_preprocessing.npz
    - reports/tables/r2_dataset_scenarios.csv: {cache: false}
    - reports/tables/r2_dataset_scenarios.md: {cache: false}
    - reports/tables/r2_table2_1_position_range.csv: {cache: false}
    - reports/tables/r2_table2_1_position_range.md: {cache: false}
    - reports/tables/r2_table2_2_velocity_range.csv: {cache: false}
    - reports/tables/r2_table2_2_velocity_range.md: {cache: false}
    - reports/tables/r2_dataset_class_balance.csv: {cache: false}
    - reports/tables/r2_dataset_class_balance.md: {cache: false}
    - reports/tables/r2_dataset_scenarios_timing.csv: {cache: false}
    - reports/tables/r2_dataset_scenarios_timing.md: {cache: false}
    - reports/figures/r2_fig2_2_position_distribution.png: {cache: false}
    - reports/figures/r2_fig2_3_delta_distribution.png: {cache: false}
    - reports/figures/r2_lane_scenario.gif: {cache: false}
    - reports/metrics/r2_10_lane_dataset.json: {cache: false}
    - reports/metrics/r2_10_lane_dataset_timing.json: {cache: false}
    metrics:
    - reports/metrics/r2_10_lane_dataset_headline.json: {cache: false}
  r2_20_lane_surrogates:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r2/20_lane_surrogates.ipynb
    deps:
    - notebooks/r2/20_lane_surrogates.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/common/__init__.py
    - src/reprolib/common/torch_training.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/bullet.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r2_lane_dataset.py
    - src/reprolib/experiments/r2_lane_surrogates.py
    - src/reprolib/lane/__init__.py
    - src/reprolib/lane/assets/diff_drive_robot.urdf
    - src/reprolib/lane/baselines.py
    - src/reprolib/lane/behaviour.py
    - src/reprolib/lane/dataset.py
    - src/reprolib/lane/extensions.py
    - src/reprolib/lane/graphs.py
    - src/reprolib/lane/metrics.py
    - src/reprolib/lane/rollout.py
    - src/reprolib/lane/simulator.py
    - src/reprolib/lane/surrogates.py
    - src/reprolib/lane/track.py
    - src/reprolib/lane/training.py
    - src/reprolib/lane/windows.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/seeds.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r2/lane_runs
    - data/r2/lane_preprocessing.npz
    params:
    - r2_20_lane_surrogates
    outs:
    - data/r2/surrogates
    - reports/tables/r2_surrogate_cv.csv: {cache: false}
    - reports/tables/r2_surrogate_cv.md: {cache: false}
    - reports/tables/r2_surrogate_cv_summary.csv: {cache: false}
    - reports/tables/r2_surrogate_cv_summary.md: {cache: false}
    - reports/tables/r2_surrogate_metrics_per_seed.csv: {cache: false}
    - reports/tables/r2_surrogate_metrics_per_seed.md: {cache: false}
    - reports/tables/r2_surrogate_training.csv: {cache: false}
    - reports/tables/r2_surrogate_training.md: {cache: false}
    - reports/tables/r2_surrogate_open_loop.csv: {cache: false}
    - reports/tables/r2_surrogate_open_loop.md: {cache: false}
    - reports/tables/r2_surrogate_closed_loop.csv: {cache: false}
    - reports/tables/r2_surrogate_closed_loop.md: {cache: false}
    - reports/tables/r2_surrogate_extensions.csv: {cache: false}
    - reports/tables/r2_surrogate_extensions.md: {cache: false}
    - reports/tables/r2_surrogate_fix.csv: {cache: false}
    - reports/tables/r2_surrogate_fix.md: {cache: false}
    - reports/tables/r2_error_growth.csv: {cache: false}
    - reports/tables/r2_error_growth.md: {cache: false}
    - reports/tables/r2_surrogate_cv_timing.csv: {cache: false}
    - reports/tables/r2_surrogate_cv_timing.md: {cache: false}
    - reports/tables/r2_surrogate_metrics_per_seed_timing.csv: {cache: false}
    - reports/tables/r2_surrogate_metrics_per_seed_timing.md: {cache: false}
    - reports/tables/r2_surrogate_training_timing.csv: {cache: false}
    - reports/tables/r2_surrogate_training_timing.md: {cache: false}
    - reports/tables/r2_surrogate_fix_timing.csv: {cache: false}
    - reports/tables/r2_surrogate_fix_timing.md: {cache: false}
    - reports/tables/r2_surrogate_timing.csv: {cache: false}
    - reports/tables/r2_surrogate_timing.md: {cache: false}
    - reports/tables/r2_table6_1_surrogates.csv: {cache: false}
    - reports/tables/r2_table6_1_surrogates.md: {cache: false}
    - reports/figures/r2_surrogate_cv_heatmap.png: {cache: false}
    - reports/figures/r2_surrogate_training_curves.png: {cache: false}
    - reports/figures/r2_surrogate_error_growth.png: {cache: false}
    - reports/figures/r2_surrogate_extensions.png: {cache: false}
    - reports/figures/r2_fig3_3_open_loop_mlp_cnn_lstm.png: {cache: false}
    - reports/figures/r2_fig3_4_closed_loop_mlp_cnn_lstm.png: {cache: false}
    - reports/figures/r2_fig3_6_open_loop_gat.png: {cache: false}
    - reports/figures/r2_fig3_7_closed_loop_gat.png: {cache: false}
    - reports/figures/r2_surrogate_fix.png: {cache: false}
    - reports/figures/r2_surrogate_fix_error_growth.png: {cache: false}
    - reports/figures/r2_surrogate_timing.png: {cache: false}
    - reports/metrics/r2_20_lane_surrogates.json: {cache: false}
    - reports/metrics/r2_20_lane_surrogates_timing.json: {cache: false}
    metrics:
    - reports/metrics/r2_20_lane_surrogates_headline.json: {cache: false}
  r2_30_rl_agents:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r2/30_rl_agents.ipynb
    deps:
    - notebooks/r2/30_rl_agents.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/common/__init__.py
    - src/reprolib/common/run_aggregates.py
    - src/reprolib/common/torch_training.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r2_lane_dataset.py
    - src/reprolib/experiments/r2_lane_surrogates.py
    - src/reprolib/experiments/r2_pose_agents.py
    - src/reprolib/lane/__init__.py
    - src/reprolib/lane/assets/diff_drive_robot.urdf
    - src/reprolib/lane/baselines.py
    - src/reprolib/lane/behaviour.py
    - src/reprolib/lane/dataset.py
    - src/reprolib/lane/extensions.py
    - src/reprolib/lane/graphs.py
    - src/reprolib/lane/imitation.py
    - src/reprolib/lane/metrics.py
    - src/reprolib/lane/pose_env.py
    - src/reprolib/lane/pose_reward.py
    - src/reprolib/lane/rollout.py
    - src/reprolib/lane/simulator.py
    - src/reprolib/lane/surrogates.py
    - src/reprolib/lane/track.py
    - src/reprolib/lane/training.py
    - src/reprolib/lane/windows.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/seeds.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r2/lane_runs
    - data/r2/lane_preprocessing.npz
    params:
    - r2_30_rl_agents
    outs:
    - data/r2/pose_agents
    - reports/tables/r2_fig4_2_reward_terms.csv: {cache: false}
    - reports/tables/r2_fig4_2_reward_terms.md: {cache: false}
    - reports/tables/r2_rl_learning_curves.csv: {cache: false}
    - reports/tables/r2_rl_learning_curves.md: {cache: false}
    - reports/tables/r2_rl_evaluation_episodes.csv: {cache: false}
    - reports/tables/r2_rl_evaluation_episodes.md: {cache: false}
    - reports/tables/r2_rl_evaluation.csv: {cache: false}
    - reports/tables/r2_rl_evaluation.md: {cache: false}
    - reports/tables/r2_rl_closed_loop.csv: {cache: false}
    - reports/tables/r2_rl_closed_loop.md: {cache: false}
    - reports/tables/r2_rl_training_timing.csv: {cache: false}
    - reports/tables/r2_rl_training_timing.md: {cache: false}
    - reports/tables/r2_rl_simulation_timing.csv: {cache: false}
    - reports/tables/r2_rl_simulation_timing.md: {cache: false}
    - reports/figures/r2_fig4_2_reward_terms.png: {cache: false}
    - reports/figures/r2_rl_learning_curves.png: {cache: false}
    - reports/figures/r2_rl_evaluation.png: {cache: false}
    - reports/figures/r2_fig4_9_ppo_closed_loop.png: {cache: false}
    - reports/metrics/r2_30_rl_agents.json: {cache: false}
    - reports/metrics/r2_30_rl_agents_timing.json: {cache: false}
    metrics:
    - reports/metrics/r2_30_rl_agents_headline.json: {cache: false}
  r2_40_imitation:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r2/40_imitation.ipynb
    deps:
    - notebooks/r2/40_imitation.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/common/__init__.py
    - src/reprolib/common/run_aggregates.py
    - src/reprolib/common/torch_training.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r2_lane_dataset.py
    - src/reprolib/experiments/r2_lane_surrogates.py
    - src/reprolib/experiments/r2_pose_agents.py
    - src/reprolib/lane/__init__.py
    - src/reprolib/lane/assets/diff_drive_robot.urdf
    - src/reprolib/lane/baselines.py
    - src/reprolib/lane/behaviour.py
    - src/reprolib/lane/dataset.py
    - src/reprolib/lane/extensions.py
    - src/reprolib/lane/graphs.py
    - src/reprolib/lane/imitation.py
    - src/reprolib/lane/metrics.py
    - src/reprolib/lane/pose_env.py
    - src/reprolib/lane/pose_reward.py
    - src/reprolib/lane/rollout.py
    - src/reprolib/lane/simulator.py
    - src/reprolib/lane/surrogates.py
    - src/reprolib/lane/track.py
    - src/reprolib/lane/training.py
    - src/reprolib/lane/windows.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/seeds.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r2/lane_runs
    - data/r2/lane_preprocessing.npz
    - data/r2/pose_agents
    params:
    - r2_40_imitation
    outs:
    - data/r2/imitation
    - reports/tables/r2_imitation_demonstrations.csv: {cache: false}
    - reports/tables/r2_imitation_demonstrations.md: {cache: false}
    - reports/tables/r2_dagger_rounds.csv: {cache: false}
    - reports/tables/r2_dagger_rounds.md: {cache: false}
    - reports/tables/r2_imitation_training_curves.csv: {cache: false}
    - reports/tables/r2_imitation_training_curves.md: {cache: false}
    - reports/tables/r2_imitation_evaluation_episodes.csv: {cache: false}
    - reports/tables/r2_imitation_evaluation_episodes.md: {cache: false}
    - reports/tables/r2_imitation_evaluation.csv: {cache: false}
    - reports/tables/r2_imitation_evaluation.md: {cache: false}
    - reports/tables/r2_imitation_closed_loop.csv: {cache: false}
    - reports/tables/r2_imitation_closed_loop.md: {cache: false}
    - reports/tables/r2_imitation_training_timing.csv: {cache: false}
    - reports/tables/r2_imitation_training_timing.md: {cache: false}
    - reports/tables/r2_imitation_simulation_timing.csv: {cache: false}
    - reports/tables/r2_imitation_simulation_timing.md: {cache: false}
    - reports/tables/r2_table5_3_imitation_comparison.csv: {cache: false}
    - reports/tables/r2_table5_3_imitation_comparison.md: {cache: false}
    - reports/figures/r2_imitation_training_curves.png: {cache: false}
    - reports/figures/r2_imitation_rewards.png: {cache: false}
    - reports/figures/r2_fig5_1_bc_closed_loop.png: {cache: false}
    - reports/figures/r2_fig5_2_dagger_closed_loop.png: {cache: false}
    - reports/metrics/r2_40_imitation.json: {cache: false}
    - reports/metrics/r2_40_imitation_timing.json: {cache: false}
    metrics:
    - reports/metrics/r2_40_imitation_headline.json: {cache: false}
  r2_50_model_comparison:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r2/50_model_comparison.ipynb
    deps:
    - notebooks/r2/50_model_comparison.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/common/__init__.py
    - src/reprolib/common/run_aggregates.py
    - src/reprolib/common/torch_training.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r2_lane_dataset.py
    - src/reprolib/experiments/r2_lane_surrogates.py
    - src/reprolib/experiments/r2_model_comparison.py
    - src/reprolib/experiments/r2_pose_agents.py
    - src/reprolib/lane/__init__.py
    - src/reprolib/lane/assets/diff_drive_robot.urdf
    - src/reprolib/lane/baselines.py
    - src/reprolib/lane/behaviour.py
    - src/reprolib/lane/dataset.py
    - src/reprolib/lane/extensions.py
    - src/reprolib/lane/graphs.py
    - src/reprolib/lane/imitation.py
    - src/reprolib/lane/metrics.py
    - src/reprolib/lane/pose_env.py
    - src/reprolib/lane/pose_reward.py
    - src/reprolib/lane/rollout.py
    - src/reprolib/lane/simulator.py
    - src/reprolib/lane/surrogates.py
    - src/reprolib/lane/track.py
    - src/reprolib/lane/training.py
    - src/reprolib/lane/windows.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r2/lane_runs
    - data/r2/lane_preprocessing.npz
    - data/r2/pose_agents
    - data/r2/imitation
    - reports/tables/r2_table6_1_surrogates.csv
    - reports/metrics/r2_20_lane_surrogates.json
    - reports/metrics/r2_20_lane_surrogates_timing.json
    - reports/tables/r2_rl_training_timing.csv
    - reports/tables/r2_rl_simulation_timing.csv
    - reports/tables/r2_imitation_training_timing.csv
    - reports/tables/r2_imitation_simulation_timing.csv
    params:
    - r2_50_model_comparison
    outs:
    - reports/tables/r2_lanepose_setup.csv: {cache: false}
    - reports/tables/r2_lanepose_setup.md: {cache: false}
    - reports/tables/r2_policies_open_loop.csv: {cache: false}
    - reports/tables/r2_policies_open_loop.md: {cache: false}
    - reports/tables/r2_policies_closed_loop.csv: {cache: false}
    - reports/tables/r2_policies_closed_loop.md: {cache: false}
    - reports/tables/r2_table6_1_model_comparison.csv: {cache: false}
    - reports/tables/r2_table6_1_model_comparison.md: {cache: false}
    - reports/figures/r2_table6_1_model_comparison.png: {cache: false}
    - reports/metrics/r2_50_model_comparison.json: {cache: false}
    - reports/metrics/r2_50_model_comparison_timing.json: {cache: false}
    metrics:
    - reports/metrics/r2_50_model_comparison_headline.json: {cache: false}
  r3_10_vehicles:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/10_vehicles.ipynb
    deps:
    - notebooks/r3/10_vehicles.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/experiments/r3_vehicles.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    params:
    - r3_10_vehicles
    outs:
    - reports/tables/r3_sec4_1_car.csv: {cache: false}
    - reports/tables/r3_sec4_1_car.md: {cache: false}
    - reports/tables/r3_sec4_2_mariner_turn.csv: {cache: false}
    - reports/tables/r3_sec4_2_mariner_turn.md: {cache: false}
    - reports/tables/r3_sec4_10_start_draws.csv: {cache: false}
    - reports/tables/r3_sec4_10_start_draws.md: {cache: false}
    - reports/tables/r3_table1_a3c_hyperparameters.csv: {cache: false}
    - reports/tables/r3_table1_a3c_hyperparameters.md: {cache: false}
    - reports/tables/r3_env_step_cost.csv: {cache: false}
    - reports/tables/r3_env_step_cost.md: {cache: false}
    - reports/figures/r3_sec4_1_car.png: {cache: false}
    - reports/figures/r3_sec4_2_mariner_turn.png: {cache: false}
    - reports/figures/r3_sec4_10_start_draws.png: {cache: false}
    - reports/metrics/r3_10_vehicles.json: {cache: false}
    - reports/metrics/r3_10_vehicles_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_10_vehicles_headline.json: {cache: false}
  r3_20_car_from_scratch:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/20_car_from_scratch.ipynb
    deps:
    - notebooks/r3/20_car_from_scratch.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r3.py
    - src/reprolib/plotting/seeds.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    params:
    - r3_20_car_from_scratch
    outs:
    - data/r3/car_straight
    - data/r3/car_curved
    - reports/tables/r3_car_training.csv: {cache: false}
    - reports/tables/r3_car_training.md: {cache: false}
    - reports/tables/r3_car_performance.csv: {cache: false}
    - reports/tables/r3_car_performance.md: {cache: false}
    - reports/tables/r3_car_training_curves.csv: {cache: false}
    - reports/tables/r3_car_training_curves.md: {cache: false}
    - reports/tables/r3_car_training_timing.csv: {cache: false}
    - reports/tables/r3_car_training_timing.md: {cache: false}
    - reports/figures/r3_fig21_car_straight_training.png: {cache: false}
    - reports/figures/r3_fig22_car_learning_progress.png: {cache: false}
    - reports/figures/r3_fig23_car_straight_performance.png: {cache: false}
    - reports/figures/r3_fig24_car_curved_training.png: {cache: false}
    - reports/figures/r3_fig25_car_curved_performance.png: {cache: false}
    - reports/metrics/r3_20_car_from_scratch.json: {cache: false}
    - reports/metrics/r3_20_car_from_scratch_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_20_car_from_scratch_headline.json: {cache: false}
  r3_30_ship_from_scratch:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/30_ship_from_scratch.ipynb
    deps:
    - notebooks/r3/30_ship_from_scratch.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r3.py
    - src/reprolib/plotting/seeds.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    params:
    - r3_30_ship_from_scratch
    outs:
    - data/r3/ship_straight
    - data/r3/ship_curved
    - data/r3/ship_straight_1s
    - data/r3/ship_straight_narrow
    - data/r3/ship_straight_uniform
    - reports/tables/r3_ship_training.csv: {cache: false}
    - reports/tables/r3_ship_training.md: {cache: false}
    - reports/tables/r3_ship_performance.csv: {cache: false}
    - reports/tables/r3_ship_performance.md: {cache: false}
    - reports/tables/r3_ship_training_curves.csv: {cache: false}
    - reports/tables/r3_ship_training_curves.md: {cache: false}
    - reports/tables/r3_ship_training_timing.csv: {cache: false}
    - reports/tables/r3_ship_training_timing.md: {cache: false}
    - reports/figures/r3_fig26_ship_training_10s.png: {cache: false}
    - reports/figures/r3_fig29_ship_training_1s.png: {cache: false}
    - reports/figures/r3_sec5_2_ship_narrow_gaussian_training.png: {cache: false}
    - reports/figures/r3_sec5_reward_shape_training.png: {cache: false}
    - reports/figures/r3_fig27_ship_straight_performance.png: {cache: false}
    - reports/figures/r3_fig28_ship_curved_performance.png: {cache: false}
    - reports/figures/r3_fig30_ship_straight_1s_performance.png: {cache: false}
    - reports/figures/r3_sec5_2_ship_narrow_gaussian_performance.png: {cache: false}
    - reports/metrics/r3_30_ship_from_scratch.json: {cache: false}
    - reports/metrics/r3_30_ship_from_scratch_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_30_ship_from_scratch_headline.json: {cache: false}
  r3_40_transfer_and_timing:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/40_transfer_and_timing.ipynb
    deps:
    - notebooks/r3/40_transfer_and_timing.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_a3c_stability.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/experiments/r3_results.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r3.py
    - src/reprolib/plotting/seeds.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r3/ship_straight
    - data/r3/car_straight
    - data/r3/car_curved
    params:
    - r3_40_transfer_and_timing
    outs:
    - data/r3/car_finetune
    - reports/tables/r3_transfer_training.csv: {cache: false}
    - reports/tables/r3_transfer_training.md: {cache: false}
    - reports/tables/r3_transfer_performance.csv: {cache: false}
    - reports/tables/r3_transfer_performance.md: {cache: false}
    - reports/tables/r3_results_facts.csv: {cache: false}
    - reports/tables/r3_results_facts.md: {cache: false}
    - reports/tables/r3_transfer_training_timing.csv: {cache: false}
    - reports/tables/r3_transfer_training_timing.md: {cache: false}
    - reports/tables/r3_results_facts_timing.csv: {cache: false}
    - reports/tables/r3_results_facts_timing.md: {cache: false}
    - reports/tables/r3_table2_timing_per_step.csv: {cache: false}
    - reports/tables/r3_table2_timing_per_step.md: {cache: false}
    - reports/tables/r3_transfer_learning_timing.csv: {cache: false}
    - reports/tables/r3_transfer_learning_timing.md: {cache: false}
    - reports/figures/r3_fig31_finetune_training.png: {cache: false}
    - reports/figures/r3_fig32_zero_shot_transfer.png: {cache: false}
    - reports/figures/r3_fig33_finetuned_performance.png: {cache: false}
    - reports/metrics/r3_40_transfer_and_timing.json: {cache: false}
    - reports/metrics/r3_40_transfer_and_timing_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_40_transfer_and_timing_headline.json: {cache: false}
  r3_50_steering_penalty:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/50_steering_penalty.ipynb
    deps:
    - notebooks/r3/50_steering_penalty.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r3.py
    - src/reprolib/plotting/seeds.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r3/car_straight
    - data/r3/ship_curved
    params:
    - r3_50_steering_penalty
    outs:
    - data/r3/car_straight_beta01
    - data/r3/ship_curved_beta04
    - data/r3/car_straight_beta01_per_s
    - data/r3/ship_curved_beta04_per_s
    - reports/tables/r3_penalty_training.csv: {cache: false}
    - reports/tables/r3_penalty_training.md: {cache: false}
    - reports/tables/r3_penalty_performance.csv: {cache: false}
    - reports/tables/r3_penalty_performance.md: {cache: false}
    - reports/tables/r3_penalty_training_timing.csv: {cache: false}
    - reports/tables/r3_penalty_training_timing.md: {cache: false}
    - reports/figures/r3_fig34_steering_penalty_car.png: {cache: false}
    - reports/figures/r3_fig35_penalty_circling_ship.png: {cache: false}
    - reports/figures/r3_fig35_penalty_circling_ship_per_s.png: {cache: false}
    - reports/metrics/r3_50_steering_penalty.json: {cache: false}
    - reports/metrics/r3_50_steering_penalty_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_50_steering_penalty_headline.json: {cache: false}
  r3_60_a3c_stability:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/60_a3c_stability.ipynb
    deps:
    - notebooks/r3/60_a3c_stability.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_a3c_stability.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/experiments/r3_results.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r3.py
    - src/reprolib/plotting/seeds.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    params:
    - r3_60_a3c_stability
    outs:
    - data/r3/a3c_stability
    - reports/tables/r3_a3c_stability_runs.csv: {cache: false}
    - reports/tables/r3_a3c_stability_runs.md: {cache: false}
    - reports/tables/r3_a3c_stability.csv: {cache: false}
    - reports/tables/r3_a3c_stability.md: {cache: false}
    - reports/tables/r3_a3c_stability_runs_timing.csv: {cache: false}
    - reports/tables/r3_a3c_stability_runs_timing.md: {cache: false}
    - reports/figures/r3_a3c_stability_curves.png: {cache: false}
    - reports/metrics/r3_60_a3c_stability.json: {cache: false}
    - reports/metrics/r3_60_a3c_stability_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_60_a3c_stability_headline.json: {cache: false}
  r3_60_a3c_stability_car:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/60_a3c_stability.ipynb r3_60_a3c_stability_car
    deps:
    - notebooks/r3/60_a3c_stability.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_a3c_stability.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/experiments/r3_results.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r3.py
    - src/reprolib/plotting/seeds.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    params:
    - r3_60_a3c_stability_car
    outs:
    - data/r3/a3c_stability_car
    - reports/tables/r3_a3c_stability_runs_car.csv: {cache: false}
    - reports/tables/r3_a3c_stability_runs_car.md: {cache: false}
    - reports/tables/r3_a3c_stability_car.csv: {cache: false}
    - reports/tables/r3_a3c_stability_car.md: {cache: false}
    - reports/tables/r3_a3c_stability_runs_timing_car.csv: {cache: false}
    - reports/tables/r3_a3c_stability_runs_timing_car.md: {cache: false}
    - reports/figures/r3_a3c_stability_curves_car.png: {cache: false}
    - reports/metrics/r3_60_a3c_stability_car.json: {cache: false}
    - reports/metrics/r3_60_a3c_stability_car_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_60_a3c_stability_car_headline.json: {cache: false}
  r3_20_car_from_scratch_lr1e4:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/20_car_from_scratch.ipynb r3_20_car_from_scratch_lr1e4
    deps:
    - notebooks/r3/20_car_from_scratch.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r3.py
    - src/reprolib/plotting/seeds.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    params:
    - r3_20_car_from_scratch_lr1e4
    outs:
    - data/r3/actor_lr_1e-4/car_straight
    - data/r3/actor_lr_1e-4/car_curved
    - reports/tables/r3_car_training_lr1e4.csv: {cache: false}
    - reports/tables/r3_car_training_lr1e4.md: {cache: false}
    - reports/tables/r3_car_performance_lr1e4.csv: {cache: false}
    - reports/tables/r3_car_performance_lr1e4.md: {cache: false}
    - reports/tables/r3_car_training_curves_lr1e4.csv: {cache: false}
    - reports/tables/r3_car_training_curves_lr1e4.md: {cache: false}
    - reports/tables/r3_car_training_timing_lr1e4.csv: {cache: false}
    - reports/tables/r3_car_training_timing_lr1e4.md: {cache: false}
    - reports/figures/r3_fig21_car_straight_training_lr1e4.png: {cache: false}
    - reports/figures/r3_fig22_car_learning_progress_lr1e4.png: {cache: false}
    - reports/figures/r3_fig23_car_straight_performance_lr1e4.png: {cache: false}
    - reports/figures/r3_fig24_car_curved_training_lr1e4.png: {cache: false}
    - reports/figures/r3_fig25_car_curved_performance_lr1e4.png: {cache: false}
    - reports/metrics/r3_20_car_from_scratch_lr1e4.json: {cache: false}
    - reports/metrics/r3_20_car_from_scratch_lr1e4_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_20_car_from_scratch_lr1e4_headline.json: {cache: false}
  r3_30_ship_from_scratch_lr1e4:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/30_ship_from_scratch.ipynb r3_30_ship_from_scratch_lr1e4
    deps:
    - notebooks/r3/30_ship_from_scratch.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r3.py
    - src/reprolib/plotting/seeds.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    params:
    - r3_30_ship_from_scratch_lr1e4
    outs:
    - data/r3/actor_lr_1e-4/ship_straight
    - data/r3/actor_lr_1e-4/ship_curved
    - data/r3/actor_lr_1e-4/ship_straight_1s
    - data/r3/actor_lr_1e-4/ship_straight_narrow
    - data/r3/actor_lr_1e-4/ship_straight_uniform
    - reports/tables/r3_ship_training_lr1e4.csv: {cache: false}
    - reports/tables/r3_ship_training_lr1e4.md: {cache: false}
    - reports/tables/r3_ship_performance_lr1e4.csv: {cache: false}
    - reports/tables/r3_ship_performance_lr1e4.md: {cache: false}
    - reports/tables/r3_ship_training_curves_lr1e4.csv: {cache: false}
    - reports/tables/r3_ship_training_curves_lr1e4.md: {cache: false}
    - reports/tables/r3_ship_training_timing_lr1e4.csv: {cache: false}
    - reports/tables/r3_ship_training_timing_lr1e4.md: {cache: false}
    - reports/figures/r3_fig26_ship_training_10s_lr1e4.png: {cache: false}
    - reports/figures/r3_fig29_ship_training_1s_lr1e4.png: {cache: false}
    - reports/figures/r3_sec5_2_ship_narrow_gaussian_training_lr1e4.png: {cache: false}
    - reports/figures/r3_sec5_reward_shape_training_lr1e4.png: {cache: false}
    - reports/figures/r3_fig27_ship_straight_performance_lr1e4.png: {cache: false}
    - reports/figures/r3_fig28_ship_curved_performance_lr1e4.png: {cache: false}
    - reports/figures/r3_fig30_ship_straight_1s_performance_lr1e4.png: {cache: false}
    - reports/figures/r3_sec5_2_ship_narrow_gaussian_performance_lr1e4.png: {cache: false}
    - reports/metrics/r3_30_ship_from_scratch_lr1e4.json: {cache: false}
    - reports/metrics/r3_30_ship_from_scratch_lr1e4_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_30_ship_from_scratch_lr1e4_headline.json: {cache: false}
  r3_40_transfer_and_timing_lr1e4:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/40_transfer_and_timing.ipynb r3_40_transfer_and_timing_lr1e4
    deps:
    - notebooks/r3/40_transfer_and_timing.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_a3c_stability.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/experiments/r3_results.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r3.py
    - src/reprolib/plotting/seeds.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r3/actor_lr_1e-4/ship_straight
    - data/r3/actor_lr_1e-4/car_straight
    - data/r3/actor_lr_1e-4/car_curved
    params:
    - r3_40_transfer_and_timing_lr1e4
    outs:
    - data/r3/actor_lr_1e-4/car_finetune
    - reports/tables/r3_transfer_training_lr1e4.csv: {cache: false}
    - reports/tables/r3_transfer_training_lr1e4.md: {cache: false}
    - reports/tables/r3_transfer_performance_lr1e4.csv: {cache: false}
    - reports/tables/r3_transfer_performance_lr1e4.md: {cache: false}
    - reports/tables/r3_results_facts_lr1e4.csv: {cache: false}
    - reports/tables/r3_results_facts_lr1e4.md: {cache: false}
    - reports/tables/r3_transfer_training_timing_lr1e4.csv: {cache: false}
    - reports/tables/r3_transfer_training_timing_lr1e4.md: {cache: false}
    - reports/tables/r3_results_facts_timing_lr1e4.csv: {cache: false}
    - reports/tables/r3_results_facts_timing_lr1e4.md: {cache: false}
    - reports/tables/r3_table2_timing_per_step_lr1e4.csv: {cache: false}
    - reports/tables/r3_table2_timing_per_step_lr1e4.md: {cache: false}
    - reports/tables/r3_transfer_learning_timing_lr1e4.csv: {cache: false}
    - reports/tables/r3_transfer_learning_timing_lr1e4.md: {cache: false}
    - reports/figures/r3_fig31_finetune_training_lr1e4.png: {cache: false}
    - reports/figures/r3_fig32_zero_shot_transfer_lr1e4.png: {cache: false}
    - reports/figures/r3_fig33_finetuned_performance_lr1e4.png: {cache: false}
    - reports/metrics/r3_40_transfer_and_timing_lr1e4.json: {cache: false}
    - reports/metrics/r3_40_transfer_and_timing_lr1e4_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_40_transfer_and_timing_lr1e4_headline.json: {cache: false}
  r3_50_steering_penalty_lr1e4:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/50_steering_penalty.ipynb r3_50_steering_penalty_lr1e4
    deps:
    - notebooks/r3/50_steering_penalty.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/plotting/__init__.py
    - src/reprolib/plotting/r3.py
    - src/reprolib/plotting/seeds.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r3/actor_lr_1e-4/car_straight
    - data/r3/actor_lr_1e-4/ship_curved
    params:
    - r3_50_steering_penalty_lr1e4
    outs:
    - data/r3/actor_lr_1e-4/car_straight_beta01
    - data/r3/actor_lr_1e-4/ship_curved_beta04
    - data/r3/actor_lr_1e-4/car_straight_beta01_per_s
    - data/r3/actor_lr_1e-4/ship_curved_beta04_per_s
    - reports/tables/r3_penalty_training_lr1e4.csv: {cache: false}
    - reports/tables/r3_penalty_training_lr1e4.md: {cache: false}
    - reports/tables/r3_penalty_performance_lr1e4.csv: {cache: false}
    - reports/tables/r3_penalty_performance_lr1e4.md: {cache: false}
    - reports/tables/r3_penalty_training_timing_lr1e4.csv: {cache: false}
    - reports/tables/r3_penalty_training_timing_lr1e4.md: {cache: false}
    - reports/figures/r3_fig34_steering_penalty_car_lr1e4.png: {cache: false}
    - reports/figures/r3_fig35_penalty_circling_ship_lr1e4.png: {cache: false}
    - reports/figures/r3_fig35_penalty_circling_ship_per_s_lr1e4.png: {cache: false}
    - reports/metrics/r3_50_steering_penalty_lr1e4.json: {cache: false}
    - reports/metrics/r3_50_steering_penalty_lr1e4_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_50_steering_penalty_lr1e4_headline.json: {cache: false}
  r3_70_a3c_runs:
    cmd: python -m reprolib.pipeline.run_notebook notebooks/r3/70_a3c_runs.ipynb
    deps:
    - notebooks/r3/70_a3c_runs.ipynb
    - src/reprolib/__init__.py
    - src/reprolib/common/__init__.py
    - src/reprolib/common/run_aggregates.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r3_a3c_stability.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/experiments/r3_results.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - src/reprolib/pipeline/run_notebook.py
    - data/r3/car_straight
    - data/r3/car_curved
    - data/r3/ship_straight
    - data/r3/ship_curved
    - data/r3/ship_straight_1s
    - data/r3/ship_straight_narrow
    - data/r3/ship_straight_uniform
    - data/r3/car_finetune
    - data/r3/car_straight_beta01
    - data/r3/ship_curved_beta04
    - data/r3/car_straight_beta01_per_s
    - data/r3/ship_curved_beta04_per_s
    - data/r3/a3c_stability
    - data/r3/a3c_stability_car
    - data/r3/actor_lr_1e-4/car_straight
    - data/r3/actor_lr_1e-4/car_curved
    - data/r3/actor_lr_1e-4/ship_straight
    - data/r3/actor_lr_1e-4/ship_curved
    - data/r3/actor_lr_1e-4/ship_straight_1s
    - data/r3/actor_lr_1e-4/ship_straight_narrow
    - data/r3/actor_lr_1e-4/ship_straight_uniform
    - data/r3/actor_lr_1e-4/car_finetune
    - data/r3/actor_lr_1e-4/car_straight_beta01
    - data/r3/actor_lr_1e-4/ship_curved_beta04
    - data/r3/actor_lr_1e-4/car_straight_beta01_per_s
    - data/r3/actor_lr_1e-4/ship_curved_beta04_per_s
    params:
    - r3_70_a3c_runs
    outs:
    - reports/tables/r3_a3c_run_diagnosis.csv: {cache: false}
    - reports/tables/r3_a3c_run_diagnosis.md: {cache: false}
    - reports/tables/r3_a3c_aggregates.csv: {cache: false}
    - reports/tables/r3_a3c_aggregates.md: {cache: false}
    - reports/tables/r3_a3c_variants_side_by_side.csv: {cache: false}
    - reports/tables/r3_a3c_variants_side_by_side.md: {cache: false}
    - reports/figures/r3_a3c_update_sizes.png: {cache: false}
    - reports/metrics/r3_70_a3c_runs.json: {cache: false}
    - reports/metrics/r3_70_a3c_runs_timing.json: {cache: false}
    metrics:
    - reports/metrics/r3_70_a3c_runs_headline.json: {cache: false}
  benchmarks:
    cmd:
    - python benchmarks/cartpole_rollout.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed}
    - python benchmarks/cmaes_population_rollout.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed} --depths 1
    - python benchmarks/a3c_workers.py --episodes-per-worker ${benchmarks.a3c_episodes_per_worker} --seed ${benchmarks.seed}
    - python benchmarks/lane_surrogate_speed.py --steps ${benchmarks.lane_steps} --repeats ${benchmarks.lane_repeats} --seed
      ${benchmarks.seed}
    - python benchmarks/reacher_batched_rollout.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed}
    - python benchmarks/lane_pose_speed.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed}
    deps:
    - benchmarks/cartpole_rollout.py
    - benchmarks/cmaes_population_rollout.py
    - benchmarks/a3c_workers.py
    - benchmarks/lane_surrogate_speed.py
    - benchmarks/reacher_batched_rollout.py
    - benchmarks/lane_pose_speed.py
    - src/reprolib/__init__.py
    - src/reprolib/common/__init__.py
    - src/reprolib/common/run_aggregates.py
    - src/reprolib/common/torch_training.py
    - src/reprolib/envs/__init__.py
    - src/reprolib/envs/arm_dynamics.py
    - src/reprolib/envs/assets/ackermann_car.urdf
    - src/reprolib/envs/assets/reacher3d.urdf
    - src/reprolib/envs/bullet.py
    - src/reprolib/envs/car.py
    - src/reprolib/envs/cartpole.py
    - src/reprolib/envs/mariner.py
    - src/reprolib/envs/path_following.py
    - src/reprolib/envs/reacher.py
    - src/reprolib/envs/registry.py
    - src/reprolib/experiments/__init__.py
    - src/reprolib/experiments/r2_lane_dataset.py
    - src/reprolib/experiments/r2_lane_surrogates.py
    - src/reprolib/experiments/r2_pose_agents.py
    - src/reprolib/experiments/r3_path_following.py
    - src/reprolib/experiments/r3_vehicles.py
    - src/reprolib/lane/__init__.py
    - src/reprolib/lane/assets/diff_drive_robot.urdf
    - src/reprolib/lane/baselines.py
    - src/reprolib/lane/behaviour.py
    - src/reprolib/lane/dataset.py
    - src/reprolib/lane/extensions.py
    - src/reprolib/lane/fast_inference.py
    - src/reprolib/lane/graphs.py
    - src/reprolib/lane/imitation.py
    - src/reprolib/lane/metrics.py
    - src/reprolib/lane/pose_env.py
    - src/reprolib/lane/pose_reward.py
    - src/reprolib/lane/rollout.py
    - src/reprolib/lane/simulator.py
    - src/reprolib/lane/surrogates.py
    - src/reprolib/lane/track.py
    - src/reprolib/lane/training.py
    - src/reprolib/lane/windows.py
    - src/reprolib/paths.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/benchmark.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/policies/__init__.py
    - src/reprolib/policies/cmaes.py
    - src/reprolib/policies/lqr.py
    - src/reprolib/policies/nn.py
    - src/reprolib/policies/trajectories.py
    - src/reprolib/rl/__init__.py
    - src/reprolib/rl/a3c.py
    - src/reprolib/rl/diagnostics.py
    - src/reprolib/rl/toy.py
    - data/paper_values
    - data/r2/surrogates
    - data/r2/lane_runs
    - data/r2/lane_preprocessing.npz
    params:
    - benchmarks
    outs:
    - reports/benchmarks/cartpole_batched_rollout.json: {cache: false}
    - reports/benchmarks/cmaes_population_rollout.json: {cache: false}
    - reports/benchmarks/r1_dataset_generation.json: {cache: false}
    - reports/benchmarks/a3c_workers_car.json: {cache: false}
    - reports/benchmarks/a3c_workers_ship.json: {cache: false}
    - reports/benchmarks/r3_env_step_cost.json: {cache: false}
    - reports/benchmarks/lane_surrogate_speed.json: {cache: false}
    - reports/benchmarks/reacher_batched_rollout.json: {cache: false}
    - reports/benchmarks/lane_pose_env_steps.json: {cache: false}
    - reports/benchmarks/lane_pose_ppo_throughput.json: {cache: false}
    - reports/benchmarks/lane_pose_policy_closed_loop.json: {cache: false}
  report:
    cmd: python -m reprolib.pipeline.report
    deps:
    - src/reprolib/pipeline/report.py
    - src/reprolib/__init__.py
    - src/reprolib/pipeline/__init__.py
    - src/reprolib/pipeline/artifacts.py
    - src/reprolib/pipeline/atomic.py
    - src/reprolib/pipeline/claims.py
    - src/reprolib/pipeline/deps.py
    - src/reprolib/pipeline/executor.py
    - src/reprolib/pipeline/npz.py
    - src/reprolib/pipeline/paper_values.py
    - src/reprolib/pipeline/params.py
    - src/reprolib/pipeline/provenance.py
    - src/reprolib/pipeline/stages.py
    - data/paper_values
    - data/claims/registry.csv
    - data/claims/beyond.csv
    - reports/tables/r1_fig04_poles_zeros.csv
    - reports/tables/r1_fig05a_lqr_states.csv
    - reports/figures/r1_fig04a_poles_open_loop.png
    - reports/figures/r1_fig04b_poles_lqr.png
    - reports/figures/r1_fig05a_lqr_states.png
    - reports/metrics/r1_10_cartpole_lqr.json
    - reports/metrics/r1_10_cartpole_lqr_headline.json
    - reports/metrics/r1_10_cartpole_lqr_timing.json
    - reports/tables/r1_cartpole_trajectory_datasets.csv
    - reports/tables/r1_fig05b_survival_objective.csv
    - reports/tables/r1_cartpole_trajectory_datasets_timing.csv
    - reports/figures/r1_cartpole_trajectory_datasets.png
    - reports/figures/r1_fig05b_survival_policy_states.png
    - reports/metrics/r1_20_cartpole_trajectories.json
    - reports/metrics/r1_20_cartpole_trajectories_headline.json
    - reports/metrics/r1_20_cartpole_trajectories_timing.json
    - reports/tables/r1_table1_model_comparison_cartpole.csv
    - reports/tables/r1_table2_depth_cartpole.csv
    - reports/tables/r1_table3_no_policy_cartpole.csv
    - reports/tables/r1_cartpole_training_variants.csv
    - reports/tables/r1_future_7_3_ensemble.csv
    - reports/tables/r1_mse_per_step.csv
    - reports/figures/r1_fig08_model_comparison.png
    - reports/figures/r1_fig09_depth_test.png
    - reports/figures/r1_fig10_depth_train.png
    - reports/figures/r1_fig11_no_policy.png
    - reports/metrics/r1_30_cartpole_models.json
    - reports/metrics/r1_30_cartpole_models_headline.json
    - reports/metrics/r1_30_cartpole_models_timing.json
    - reports/tables/r1_future_7_1_datasets.csv
    - reports/tables/r1_future_7_1_depth_more_data.csv
    - reports/tables/r1_future_7_1_datasets_timing.csv
    - reports/figures/r1_future_7_1_gap.png
    - reports/metrics/r1_40_cartpole_more_data.json
    - reports/metrics/r1_40_cartpole_more_data_headline.json
    - reports/metrics/r1_40_cartpole_more_data_timing.json
    - reports/tables/r1_protocol.csv
    - reports/tables/r1_ablation_lqr.csv
    - reports/tables/r1_ablation_metric_sources.csv
    - reports/tables/r1_ablation_nn.csv
    - reports/tables/r1_ablation_lqr_timing.csv
    - reports/figures/r1_ablation_lqr.png
    - reports/metrics/r1_50_cartpole_ablation.json
    - reports/metrics/r1_50_cartpole_ablation_headline.json
    - reports/metrics/r1_50_cartpole_ablation_timing.json
    - reports/tables/r1_reacher_trajectory_datasets.csv
    - reports/tables/r1_reacher_trajectory_datasets_timing.csv
    - reports/figures/r1_reacher_trajectory_datasets.png
    - reports/metrics/r1_60_reacher_trajectories.json
    - reports/metrics/r1_60_reacher_trajectories_headline.json
    - reports/metrics/r1_60_reacher_trajectories_timing.json
    - reports/tables/r1_reacher_search_budget.csv
    - reports/tables/r1_reacher_search_budget_timing.csv
    - reports/figures/r1_reacher_search_budget.png
    - reports/metrics/r1_62_reacher_search_budget.json
    - reports/metrics/r1_62_reacher_search_budget_headline.json
    - reports/metrics/r1_62_reacher_search_budget_timing.json
    - reports/tables/r1_table4_model_comparison_reacher.csv
    - reports/tables/r1_table5_depth_reacher.csv
    - reports/tables/r1_table6_no_policy_reacher.csv
    - reports/tables/r1_reacher_distance_from_origin.csv
    - reports/tables/r1_reacher_error_by_block.csv
    - reports/tables/r1_reacher_variants.csv
    - reports/tables/r1_reacher_one_step_seeds.csv
    - reports/figures/r1_fig12_model_comparison_reacher.png
    - reports/figures/r1_fig13_depth_test_reacher.png
    - reports/figures/r1_fig14_depth_train_reacher.png
    - reports/figures/r1_fig15_no_policy_reacher.png
    - reports/metrics/r1_65_reacher_models.json
    - reports/metrics/r1_65_reacher_models_headline.json
    - reports/metrics/r1_65_reacher_models_timing.json
    - reports/tables/r2_dataset_scenarios.csv
    - reports/tables/r2_table2_1_position_range.csv
    - reports/tables/r2_table2_2_velocity_range.csv
    - reports/tables/r2_dataset_class_balance.csv
    - reports/tables/r2_dataset_scenarios_timing.csv
    - reports/figures/r2_fig2_2_position_distribution.png
    - reports/figures/r2_fig2_3_delta_distribution.png
    - reports/figures/r2_lane_scenario.gif
    - reports/metrics/r2_10_lane_dataset.json
    - reports/metrics/r2_10_lane_dataset_headline.json
    - reports/metrics/r2_10_lane_dataset_timing.json
    - reports/tables/r2_surrogate_cv.csv
    - reports/tables/r2_surrogate_cv_summary.csv
    - reports/tables/r2_surrogate_metrics_per_seed.csv
    - reports/tables/r2_surrogate_training.csv
    - reports/tables/r2_surrogate_open_loop.csv
    - reports/tables/r2_surrogate_closed_loop.csv
    - reports/tables/r2_surrogate_extensions.csv
    - reports/tables/r2_surrogate_fix.csv
    - reports/tables/r2_error_growth.csv
    - reports/tables/r2_surrogate_cv_timing.csv
    - reports/tables/r2_surrogate_metrics_per_seed_timing.csv
    - reports/tables/r2_surrogate_training_timing.csv
    - reports/tables/r2_surrogate_fix_timing.csv
    - reports/tables/r2_surrogate_timing.csv
    - reports/tables/r2_table6_1_surrogates.csv
    - reports/figures/r2_surrogate_cv_heatmap.png
    - reports/figures/r2_surrogate_training_curves.png
    - reports/figures/r2_surrogate_error_growth.png
    - reports/figures/r2_surrogate_extensions.png
    - reports/figures/r2_fig3_3_open_loop_mlp_cnn_lstm.png
    - reports/figures/r2_fig3_4_closed_loop_mlp_cnn_lstm.png
    - reports/figures/r2_fig3_6_open_loop_gat.png
    - reports/figures/r2_fig3_7_closed_loop_gat.png
    - reports/figures/r2_surrogate_fix.png
    - reports/figures/r2_surrogate_fix_error_growth.png
    - reports/figures/r2_surrogate_timing.png
    - reports/metrics/r2_20_lane_surrogates.json
    - reports/metrics/r2_20_lane_surrogates_headline.json
    - reports/metrics/r2_20_lane_surrogates_timing.json
    - reports/tables/r2_fig4_2_reward_terms.csv
    - reports/tables/r2_rl_learning_curves.csv
    - reports/tables/r2_rl_evaluation_episodes.csv
    - reports/tables/r2_rl_evaluation.csv
    - reports/tables/r2_rl_closed_loop.csv
    - reports/tables/r2_rl_training_timing.csv
    - reports/tables/r2_rl_simulation_timing.csv
    - reports/figures/r2_fig4_2_reward_terms.png
    - reports/figures/r2_rl_learning_curves.png
    - reports/figures/r2_rl_evaluation.png
    - reports/figures/r2_fig4_9_ppo_closed_loop.png
    - reports/metrics/r2_30_rl_agents.json
    - reports/metrics/r2_30_rl_agents_headline.json
    - reports/metrics/r2_30_rl_agents_timing.json
    - reports/tables/r2_imitation_demonstrations.csv
    - reports/tables/r2_dagger_rounds.csv
    - reports/tables/r2_imitation_training_curves.csv
    - reports/tables/r2_imitation_evaluation_episodes.csv
    - reports/tables/r2_imitation_evaluation.csv
    - reports/tables/r2_imitation_closed_loop.csv
    - reports/tables/r2_imitation_training_timing.csv
    - reports/tables/r2_imitation_simulation_timing.csv
    - reports/tables/r2_table5_3_imitation_comparison.csv
    - reports/figures/r2_imitation_training_curves.png
    - reports/figures/r2_imitation_rewards.png
    - reports/figures/r2_fig5_1_bc_closed_loop.png
    - reports/figures/r2_fig5_2_dagger_closed_loop.png
    - reports/metrics/r2_40_imitation.json
    - reports/metrics/r2_40_imitation_headline.json
    - reports/metrics/r2_40_imitation_timing.json
    - reports/tables/r2_lanepose_setup.csv
    - reports/tables/r2_policies_open_loop.csv
    - reports/tables/r2_policies_closed_loop.csv
    - reports/tables/r2_table6_1_model_comparison.csv
    - reports/figures/r2_table6_1_model_comparison.png
    - reports/metrics/r2_50_model_comparison.json
    - reports/metrics/r2_50_model_comparison_headline.json
    - reports/metrics/r2_50_model_comparison_timing.json
    - reports/tables/r3_sec4_1_car.csv
    - reports/tables/r3_sec4_2_mariner_turn.csv
    - reports/tables/r3_sec4_10_start_draws.csv
    - reports/tables/r3_table1_a3c_hyperparameters.csv
    - reports/tables/r3_env_step_cost.csv
    - reports/figures/r3_sec4_1_car.png
    - reports/figures/r3_sec4_2_mariner_turn.png
    - reports/figures/r3_sec4_10_start_draws.png
    - reports/metrics/r3_10_vehicles.json
    - reports/metrics/r3_10_vehicles_headline.json
    - reports/metrics/r3_10_vehicles_timing.json
    - reports/tables/r3_car_training.csv
    - reports/tables/r3_car_performance.csv
    - reports/tables/r3_car_training_curves.csv
    - reports/tables/r3_car_training_timing.csv
    - reports/figures/r3_fig21_car_straight_training.png
    - reports/figures/r3_fig22_car_learning_progress.png
    - reports/figures/r3_fig23_car_straight_performance.png
    - reports/figures/r3_fig24_car_curved_training.png
    - reports/figures/r3_fig25_car_curved_performance.png
    - reports/metrics/r3_20_car_from_scratch.json
    - reports/metrics/r3_20_car_from_scratch_headline.json
    - reports/metrics/r3_20_car_from_scratch_timing.json
    - reports/tables/r3_ship_training.csv
    - reports/tables/r3_ship_performance.csv
    - reports/tables/r3_ship_training_curves.csv
    - reports/tables/r3_ship_training_timing.csv
    - reports/figures/r3_fig26_ship_training_10s.png
    - reports/figures/r3_fig29_ship_training_1s.png
    - reports/figures/r3_sec5_2_ship_narrow_gaussian_training.png
    - reports/figures/r3_sec5_reward_shape_training.png
    - reports/figures/r3_fig27_ship_straight_performance.png
    - reports/figures/r3_fig28_ship_curved_performance.png
    - reports/figures/r3_fig30_ship_straight_1s_performance.png
    - reports/figures/r3_sec5_2_ship_narrow_gaussian_performance.png
    - reports/metrics/r3_30_ship_from_scratch.json
    - reports/metrics/r3_30_ship_from_scratch_headline.json
    - reports/metrics/r3_30_ship_from_scratch_timing.json
    - reports/tables/r3_transfer_training.csv
    - reports/tables/r3_transfer_performance.csv
    - reports/tables/r3_results_facts.csv
    - reports/tables/r3_transfer_training_timing.csv
    - reports/tables/r3_results_facts_timing.csv
    - reports/tables/r3_table2_timing_per_step.csv
    - reports/tables/r3_transfer_learning_timing.csv
    - reports/figures/r3_fig31_finetune_training.png
    - reports/figures/r3_fig32_zero_shot_transfer.png
    - reports/figures/r3_fig33_finetuned_performance.png
    - reports/metrics/r3_40_transfer_and_timing.json
    - reports/metrics/r3_40_transfer_and_timing_headline.json
    - reports/metrics/r3_40_transfer_and_timing_timing.json
    - reports/tables/r3_penalty_training.csv
    - reports/tables/r3_penalty_performance.csv
    - reports/tables/r3_penalty_training_timing.csv
    - reports/figures/r3_fig34_steering_penalty_car.png
    - reports/figures/r3_fig35_penalty_circling_ship.png
    - reports/figures/r3_fig35_penalty_circling_ship_per_s.png
    - reports/metrics/r3_50_steering_penalty.json
    - reports/metrics/r3_50_steering_penalty_headline.json
    - reports/metrics/r3_50_steering_penalty_timing.json
    - reports/tables/r3_a3c_stability_runs.csv
    - reports/tables/r3_a3c_stability.csv
    - reports/tables/r3_a3c_stability_runs_timing.csv
    - reports/figures/r3_a3c_stability_curves.png
    - reports/metrics/r3_60_a3c_stability.json
    - reports/metrics/r3_60_a3c_stability_headline.json
    - reports/metrics/r3_60_a3c_stability_timing.json
    - reports/tables/r3_a3c_stability_runs_car.csv
    - reports/tables/r3_a3c_stability_car.csv
    - reports/tables/r3_a3c_stability_runs_timing_car.csv
    - reports/figures/r3_a3c_stability_curves_car.png
    - reports/metrics/r3_60_a3c_stability_car.json
    - reports/metrics/r3_60_a3c_stability_car_headline.json
    - reports/metrics/r3_60_a3c_stability_car_timing.json
    - reports/tables/r3_car_training_lr1e4.csv
    - reports/tables/r3_car_performance_lr1e4.csv
    - reports/tables/r3_car_training_curves_lr1e4.csv
    - reports/tables/r3_car_training_timing_lr1e4.csv
    - reports/figures/r3_fig21_car_straight_training_lr1e4.png
    - reports/figures/r3_fig22_car_learning_progress_lr1e4.png
    - reports/figures/r3_fig23_car_straight_performance_lr1e4.png
    - reports/figures/r3_fig24_car_curved_training_lr1e4.png
    - reports/figures/r3_fig25_car_curved_performance_lr1e4.png
    - reports/metrics/r3_20_car_from_scratch_lr1e4.json
    - reports/metrics/r3_20_car_from_scratch_lr1e4_headline.json
    - reports/metrics/r3_20_car_from_scratch_lr1e4_timing.json
    - reports/tables/r3_ship_training_lr1e4.csv
    - reports/tables/r3_ship_performance_lr1e4.csv
    - reports/tables/r3_ship_training_curves_lr1e4.csv
    - reports/tables/r3_ship_training_timing_lr1e4.csv
    - reports/figures/r3_fig26_ship_training_10s_lr1e4.png
    - reports/figures/r3_fig29_ship_training_1s_lr1e4.png
    - reports/figures/r3_sec5_2_ship_narrow_gaussian_training_lr1e4.png
    - reports/figures/r3_sec5_reward_shape_training_lr1e4.png
    - reports/figures/r3_fig27_ship_straight_performance_lr1e4.png
    - reports/figures/r3_fig28_ship_curved_performance_lr1e4.png
    - reports/figures/r3_fig30_ship_straight_1s_performance_lr1e4.png
    - reports/figures/r3_sec5_2_ship_narrow_gaussian_performance_lr1e4.png
    - reports/metrics/r3_30_ship_from_scratch_lr1e4.json
    - reports/metrics/r3_30_ship_from_scratch_lr1e4_headline.json
    - reports/metrics/r3_30_ship_from_scratch_lr1e4_timing.json
    - reports/tables/r3_transfer_training_lr1e4.csv
    - reports/tables/r3_transfer_performance_lr1e4.csv
    - reports/tables/r3_results_facts_lr1e4.csv
    - reports/tables/r3_transfer_training_timing_lr1e4.csv
    - reports/tables/r3_results_facts_timing_lr1e4.csv
    - reports/tables/r3_table2_timing_per_step_lr1e4.csv
    - reports/tables/r3_transfer_learning_timing_lr1e4.csv
    - reports/figures/r3_fig31_finetune_training_lr1e4.png
    - reports/figures/r3_fig32_zero_shot_transfer_lr1e4.png
    - reports/figures/r3_fig33_finetuned_performance_lr1e4.png
    - reports/metrics/r3_40_transfer_and_timing_lr1e4.json
    - reports/metrics/r3_40_transfer_and_timing_lr1e4_headline.json
    - reports/metrics/r3_40_transfer_and_timing_lr1e4_timing.json
    - reports/tables/r3_penalty_training_lr1e4.csv
    - reports/tables/r3_penalty_performance_lr1e4.csv
    - reports/tables/r3_penalty_training_timing_lr1e4.csv
    - reports/figures/r3_fig34_steering_penalty_car_lr1e4.png
    - reports/figures/r3_fig35_penalty_circling_ship_lr1e4.png
    - reports/figures/r3_fig35_penalty_circling_ship_per_s_lr1e4.png
    - reports/metrics/r3_50_steering_penalty_lr1e4.json
    - reports/metrics/r3_50_steering_penalty_lr1e4_headline.json
    - reports/metrics/r3_50_steering_penalty_lr1e4_timing.json
    - reports/tables/r3_a3c_run_diagnosis.csv
    - reports/tables/r3_a3c_aggregates.csv
    - reports/tables/r3_a3c_variants_side_by_side.csv
    - reports/figures/r3_a3c_update_sizes.png
    - reports/metrics/r3_70_a3c_runs.json
    - reports/metrics/r3_70_a3c_runs_headline.json
    - reports/metrics/r3_70_a3c_runs_timing.json
    - reports/benchmarks/cartpole_batched_rollout.json
    - reports/benchmarks/cmaes_population_rollout.json
    - reports/benchmarks/r1_dataset_generation.json
    - reports/benchmarks/a3c_workers_car.json
    - reports/benchmarks/a3c_workers_ship.json
    - reports/benchmarks/r3_env_step_cost.json
    - reports/benchmarks/lane_surrogate_speed.json
    - reports/benchmarks/reacher_batched_rollout.json
    - reports/benchmarks/lane_pose_env_steps.json
    - reports/benchmarks/lane_pose_ppo_throughput.json
    - reports/benchmarks/lane_pose_policy_closed_loop.json
    outs:
    - reports/README.md: {cache: false}
    - reports/r1.md: {cache: false}
    - reports/r2.md: {cache: false}
    - reports/r3.md: {cache: false}
    - reports/claims.csv: {cache: false}
    - reports/figures/summary_verdicts.png: {cache: false}
    metrics:
    - reports/metrics/report.json: {cache: false}
plots:
- r2_error_growth:
    x: t_s
    y:
      reports/tables/r2_error_growth.csv:
      - mlp_ade_m
      - cnn_ade_m
      - lstm_ade_m
      - gcn_ade_m
      - gat_ade_m
      - constant_velocity_ade_m
      - constant_turn_rate_ade_m
    title: 'R2: closed-loop error growth'
    x_label: closed-loop time (s)
    y_label: ADE (m)
    template: linear
- r1_mse_per_step:
    x: t_s
    y:
      reports/tables/r1_mse_per_step.csv:
      - mse_depth_0
      - mse_depth_1
      - mse_depth_3
      - mse_depth_5
    title: 'R1: trajectory-based model test MSE per step (Figure 9)'
    x_label: time (s)
    y_label: MSE (eq. 21, per step)
    template: linear
- r3_car_training_curves:
    x: episode
    y:
      reports/tables/r3_car_training_curves.csv:
      - car_straight_seed0
      - car_curved_seed0
    title: 'R3: car training (seed 0)'
    x_label: episode
    y_label: scaled episode reward (50-episode moving average)
    template: linear
- r3_ship_training_curves:
    x: episode
    y:
      reports/tables/r3_ship_training_curves.csv:
      - ship_straight_seed0
      - ship_curved_seed0
      - ship_straight_1s_seed0
    title: 'R3: Mariner training (seed 0)'
    x_label: episode
    y_label: scaled episode reward (50-episode moving average)
    template: linear
