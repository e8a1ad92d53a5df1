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

  r2_10_lane_dataset:
    cmd: >-
      mkdir -p reports/executed/r2 && papermill notebooks/r2/10_lane_dataset.ipynb reports/executed/r2/10_lane_dataset.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r2_10_lane_dataset.seed}
      -p n_scenarios ${r2_10_lane_dataset.n_scenarios}
      -p n_steps ${r2_10_lane_dataset.n_steps}
      -p n_robots ${r2_10_lane_dataset.n_robots}
      -y "lane_changes: ${r2_10_lane_dataset.lane_changes}"
    deps:
      - notebooks/r2/10_lane_dataset.ipynb
      - src/reprolib/experiments/r2_lane_dataset.py
      - src/reprolib/lane
      - src/reprolib/envs/bullet.py
      - src/reprolib/pipeline/artifacts.py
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
      - reports/figures/r2_fig2_2_position_distribution.png: {cache: false}
      - reports/figures/r2_fig2_3_delta_distribution.png: {cache: false}
      - reports/figures/r2_lane_scenario.gif: {cache: false}
    metrics:
      - reports/metrics/r2_10_lane_dataset.json: {cache: false}

  r2_20_lane_surrogates:
    cmd: >-
      mkdir -p reports/executed/r2 && papermill notebooks/r2/20_lane_surrogates.ipynb reports/executed/r2/20_lane_surrogates.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r2_20_lane_surrogates.seed}
      -p n_seeds ${r2_20_lane_surrogates.n_seeds}
      -p epochs ${r2_20_lane_surrogates.epochs}
      -p batch_size ${r2_20_lane_surrogates.batch_size}
      -p lr ${r2_20_lane_surrogates.lr}
      -p train_stride ${r2_20_lane_surrogates.train_stride}
      -p cv_n_past ${r2_20_lane_surrogates.cv_n_past}
      -p cv_n_future ${r2_20_lane_surrogates.cv_n_future}
      -p cv_folds ${r2_20_lane_surrogates.cv_folds}
      -p cv_epochs ${r2_20_lane_surrogates.cv_epochs}
      -p cv_model ${r2_20_lane_surrogates.cv_model}
      -p cv_steps ${r2_20_lane_surrogates.cv_steps}
      -p closed_loop_steps ${r2_20_lane_surrogates.closed_loop_steps}
      -p closed_loop_starts ${r2_20_lane_surrogates.closed_loop_starts}
      -p fix_noise_std ${r2_20_lane_surrogates.fix_noise_std}
      -p fix_rollout_steps ${r2_20_lane_surrogates.fix_rollout_steps}
      -p fix_n_seeds ${r2_20_lane_surrogates.fix_n_seeds}
      -p timing_steps ${r2_20_lane_surrogates.timing_steps}
      -p timing_scenes ${r2_20_lane_surrogates.timing_scenes}
      -p timing_repeats ${r2_20_lane_surrogates.timing_repeats}
    deps:
      - notebooks/r2/20_lane_surrogates.ipynb
      - data/r2/lane_runs
      - data/r2/lane_preprocessing.npz
      - src/reprolib/experiments/r2_lane_surrogates.py
      - src/reprolib/experiments/r2_lane_dataset.py
      - src/reprolib/lane
      - src/reprolib/envs/bullet.py
      - src/reprolib/models/one_step.py
      - src/reprolib/pipeline/artifacts.py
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
      - reports/tables/r2_surrogate_closed_loop.csv: {cache: false}
      - reports/tables/r2_surrogate_closed_loop.md: {cache: false}
      - reports/tables/r2_surrogate_fix.csv: {cache: false}
      - reports/tables/r2_surrogate_fix.md: {cache: false}
      - reports/tables/r2_surrogate_timing.csv: {cache: false}
      - reports/tables/r2_surrogate_timing.md: {cache: false}
      - reports/tables/r2_table6_1_model_comparison.csv: {cache: false}
      - reports/tables/r2_table6_1_model_comparison.md: {cache: false}
      - reports/figures/r2_surrogate_cv_heatmap.png: {cache: false}
      - reports/figures/r2_surrogate_training_curves.png: {cache: false}
      - reports/figures/r2_surrogate_error_growth.png: {cache: false}
      - reports/figures/r2_fig3_3_open_loop_mlp_cnn_lstm.png: {cache: false}
      - reports/figures/r2_fig3_4_closed_loop_mlp_cnn_lstm.png: {cache: false}
      - reports/figures/r2_fig3_6_open_loop_gat.png: {cache: false}
      - reports/figures/r2_fig3_7_closed_loop_gat.png: {cache: false}
      - reports/figures/r2_surrogate_fix.png: {cache: false}
      - reports/figures/r2_surrogate_timing.png: {cache: false}
    metrics:
      - reports/metrics/r2_20_lane_surrogates.json: {cache: false}

  r3_10_vehicles:
    cmd: >-
      mkdir -p reports/executed/r3 && papermill notebooks/r3/10_vehicles.ipynb reports/executed/r3/10_vehicles.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r3_10_vehicles.seed}
      -p drive_seconds ${r3_10_vehicles.drive_seconds}
      -p ship_seconds ${r3_10_vehicles.ship_seconds}
      -p n_resets ${r3_10_vehicles.n_resets}
      -p cost_steps ${r3_10_vehicles.cost_steps}
    deps:
      - notebooks/r3/10_vehicles.ipynb
      - src/reprolib/experiments/r3_vehicles.py
      - src/reprolib/experiments/r3_path_following.py
      - src/reprolib/rl/a3c.py
      - src/reprolib/envs/path_following.py
      - src/reprolib/envs/car.py
      - src/reprolib/envs/assets/ackermann_car.urdf
      - src/reprolib/envs/mariner.py
      - src/reprolib/envs/bullet.py
      - src/reprolib/paths.py
      - src/reprolib/plotting.py
    params:
      - r3_10_vehicles
    outs:
      - reports/tables/r3_sec4_1_car.csv: {cache: false}
      - reports/tables/r3_sec4_1_car.md: {cache: false}
      - reports/tables/r3_sec4_2_mariner_turn.csv: {cache: false}
      - reports/tables/r3_sec4_2_mariner_turn.md: {cache: false}
      - reports/tables/r3_sec4_10_start_draws.csv: {cache: false}
      - reports/tables/r3_sec4_10_start_draws.md: {cache: false}
      - reports/tables/r3_env_step_cost.csv: {cache: false}
      - reports/tables/r3_env_step_cost.md: {cache: false}
      - reports/tables/r3_table1_a3c_hyperparameters.csv: {cache: false}
      - reports/tables/r3_table1_a3c_hyperparameters.md: {cache: false}
      - reports/figures/r3_sec4_1_car.png: {cache: false}
      - reports/figures/r3_sec4_2_mariner_turn.png: {cache: false}
      - reports/figures/r3_sec4_10_start_draws.png: {cache: false}
    metrics:
      - reports/metrics/r3_10_vehicles.json: {cache: false}

  r3_20_car_from_scratch:
    cmd: >-
      mkdir -p reports/executed/r3 && papermill notebooks/r3/20_car_from_scratch.ipynb reports/executed/r3/20_car_from_scratch.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r3_20_car_from_scratch.seed}
      -p n_seeds ${r3_20_car_from_scratch.n_seeds}
      -p episodes_straight ${r3_20_car_from_scratch.episodes_straight}
      -p episodes_curved ${r3_20_car_from_scratch.episodes_curved}
      -p n_workers ${r3_20_car_from_scratch.n_workers}
      -p snapshot_every ${r3_20_car_from_scratch.snapshot_every}
    deps:
      - notebooks/r3/20_car_from_scratch.ipynb
      - src/reprolib/experiments/r3_path_following.py
      - src/reprolib/rl/a3c.py
      - src/reprolib/envs/path_following.py
      - src/reprolib/envs/car.py
      - src/reprolib/envs/assets/ackermann_car.urdf
      - src/reprolib/envs/mariner.py
      - src/reprolib/envs/bullet.py
      - src/reprolib/paths.py
      - src/reprolib/plotting.py
    params:
      - r3_20_car_from_scratch
    outs:
      - data/r3/car_straight
      - data/r3/car_curved
      - reports/tables/r3_car_training.csv: {cache: false}
      - reports/tables/r3_car_training.md: {cache: false}
      - reports/tables/r3_car_performance.csv: {cache: false}
      - reports/tables/r3_car_performance.md: {cache: false}
      - reports/figures/r3_fig21_car_straight_training.png: {cache: false}
      - reports/figures/r3_fig22_car_learning_progress.png: {cache: false}
      - reports/figures/r3_fig23_car_straight_performance.png: {cache: false}
      - reports/figures/r3_fig24_car_curved_training.png: {cache: false}
      - reports/figures/r3_fig25_car_curved_performance.png: {cache: false}
    metrics:
      - reports/metrics/r3_20_car_from_scratch.json: {cache: false}

  r3_30_ship_from_scratch:
    cmd: >-
      mkdir -p reports/executed/r3 && papermill notebooks/r3/30_ship_from_scratch.ipynb reports/executed/r3/30_ship_from_scratch.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r3_30_ship_from_scratch.seed}
      -p n_seeds ${r3_30_ship_from_scratch.n_seeds}
      -p episodes ${r3_30_ship_from_scratch.episodes}
      -p n_workers ${r3_30_ship_from_scratch.n_workers}
      -p snapshot_every ${r3_30_ship_from_scratch.snapshot_every}
    deps:
      - notebooks/r3/30_ship_from_scratch.ipynb
      - src/reprolib/experiments/r3_path_following.py
      - src/reprolib/rl/a3c.py
      - src/reprolib/envs/path_following.py
      - src/reprolib/envs/car.py
      - src/reprolib/envs/assets/ackermann_car.urdf
      - src/reprolib/envs/mariner.py
      - src/reprolib/envs/bullet.py
      - src/reprolib/paths.py
      - src/reprolib/plotting.py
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
      - reports/figures/r3_fig26_ship_training_10s.png: {cache: false}
      - reports/figures/r3_fig29_ship_training_1s.png: {cache: false}
      - reports/figures/r3_sec5_2_ship_narrow_gaussian_training.png: {cache: false}
      - reports/figures/r3_sec5_reward_shape_training.png: {cache: false}
      - reports/figures/r3_fig27_ship_straight_performance.png: {cache: false}
      - reports/figures/r3_fig28_ship_curved_performance.png: {cache: false}
      - reports/figures/r3_fig30_ship_straight_1s_performance.png: {cache: false}
      - reports/figures/r3_sec5_2_ship_narrow_gaussian_performance.png: {cache: false}
    metrics:
      - reports/metrics/r3_30_ship_from_scratch.json: {cache: false}

  r3_40_transfer_and_timing:
    cmd: >-
      mkdir -p reports/executed/r3 && papermill notebooks/r3/40_transfer_and_timing.ipynb reports/executed/r3/40_transfer_and_timing.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r3_40_transfer_and_timing.seed}
      -p n_seeds ${r3_40_transfer_and_timing.n_seeds}
      -p episodes ${r3_40_transfer_and_timing.episodes}
      -p n_workers ${r3_40_transfer_and_timing.n_workers}
      -p snapshot_every ${r3_40_transfer_and_timing.snapshot_every}
      -p timing_episodes ${r3_40_transfer_and_timing.timing_episodes}
    deps:
      - notebooks/r3/40_transfer_and_timing.ipynb
      - data/r3/ship_straight
      - data/r3/car_straight
      - data/r3/car_curved
      - data/r3/ship_curved
      - data/r3/ship_straight_1s
      - data/r3/ship_straight_narrow
      - data/r3/ship_straight_uniform
      - data/paper_values/r3_transfer_learning_timing.csv
      - data/paper_values/r3_results_facts.csv
      - src/reprolib/experiments/r3_results.py
      - src/reprolib/experiments/r3_path_following.py
      - src/reprolib/rl/a3c.py
      - src/reprolib/envs/path_following.py
      - src/reprolib/envs/car.py
      - src/reprolib/envs/assets/ackermann_car.urdf
      - src/reprolib/envs/mariner.py
      - src/reprolib/envs/bullet.py
      - src/reprolib/paths.py
      - src/reprolib/plotting.py
    params:
      - r3_40_transfer_and_timing
    outs:
      - data/r3/car_finetune
      - reports/tables/r3_transfer_training.csv: {cache: false}
      - reports/tables/r3_transfer_training.md: {cache: false}
      - reports/tables/r3_transfer_performance.csv: {cache: false}
      - reports/tables/r3_transfer_performance.md: {cache: false}
      - reports/tables/r3_table2_timing_per_step.csv: {cache: false}
      - reports/tables/r3_table2_timing_per_step.md: {cache: false}
      - reports/tables/r3_transfer_learning_timing.csv: {cache: false}
      - reports/tables/r3_transfer_learning_timing.md: {cache: false}
      - reports/tables/r3_results_facts.csv: {cache: false}
      - reports/tables/r3_results_facts.md: {cache: false}
      - reports/tables/r3_a3c_run_diagnosis.csv: {cache: false}
      - reports/tables/r3_a3c_run_diagnosis.md: {cache: false}
      - reports/figures/r3_fig31_finetune_training.png: {cache: false}
      - reports/figures/r3_fig32_zero_shot_transfer.png: {cache: false}
      - reports/figures/r3_fig33_finetuned_performance.png: {cache: false}
    metrics:
      - reports/metrics/r3_40_transfer_and_timing.json: {cache: false}

  r3_50_steering_penalty:
    cmd: >-
      mkdir -p reports/executed/r3 && papermill notebooks/r3/50_steering_penalty.ipynb reports/executed/r3/50_steering_penalty.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r3_50_steering_penalty.seed}
      -p episodes_car ${r3_50_steering_penalty.episodes_car}
      -p episodes_ship ${r3_50_steering_penalty.episodes_ship}
      -p n_workers ${r3_50_steering_penalty.n_workers}
      -p snapshot_every ${r3_50_steering_penalty.snapshot_every}
    deps:
      - notebooks/r3/50_steering_penalty.ipynb
      - data/r3/car_straight
      - data/r3/ship_curved
      - src/reprolib/experiments/r3_path_following.py
      - src/reprolib/rl/a3c.py
      - src/reprolib/envs/path_following.py
      - src/reprolib/envs/car.py
      - src/reprolib/envs/assets/ackermann_car.urdf
      - src/reprolib/envs/mariner.py
      - src/reprolib/envs/bullet.py
      - src/reprolib/paths.py
      - src/reprolib/plotting.py
    params:
      - r3_50_steering_penalty
    outs:
      - data/r3/car_straight_beta01
      - data/r3/ship_curved_beta04
      - reports/tables/r3_penalty_training.csv: {cache: false}
      - reports/tables/r3_penalty_training.md: {cache: false}
      - reports/tables/r3_penalty_performance.csv: {cache: false}
      - reports/tables/r3_penalty_performance.md: {cache: false}
      - reports/figures/r3_fig34_steering_penalty_car.png: {cache: false}
      - reports/figures/r3_fig35_penalty_circling_ship.png: {cache: false}
    metrics:
      - reports/metrics/r3_50_steering_penalty.json: {cache: false}

  r3_60_a3c_stability:
    cmd: >-
      mkdir -p reports/executed/r3 && papermill notebooks/r3/60_a3c_stability.ipynb reports/executed/r3/60_a3c_stability.ipynb
      -k python3 --log-level WARNING --no-progress-bar
      -p output_root .
      -p seed ${r3_60_a3c_stability.seed}
      -p n_seeds ${r3_60_a3c_stability.n_seeds}
      -p episodes ${r3_60_a3c_stability.episodes}
      -p n_workers ${r3_60_a3c_stability.n_workers}
    deps:
      - notebooks/r3/60_a3c_stability.ipynb
      - src/reprolib/experiments/r3_a3c_stability.py
      - src/reprolib/experiments/r3_results.py
      - src/reprolib/experiments/r3_path_following.py
      - src/reprolib/rl/a3c.py
      - src/reprolib/envs/path_following.py
      - src/reprolib/envs/mariner.py
      - src/reprolib/paths.py
      - src/reprolib/plotting.py
    params:
      - r3_60_a3c_stability
    outs:
      - data/r3/a3c_stability
      - reports/tables/r3_a3c_stability_runs.csv: {cache: false}
      - reports/tables/r3_a3c_stability_runs.md: {cache: false}
      - reports/tables/r3_a3c_stability.csv: {cache: false}
      - reports/tables/r3_a3c_stability.md: {cache: false}
      - reports/figures/r3_a3c_stability_curves.png: {cache: false}
    metrics:
      - reports/metrics/r3_60_a3c_stability.json: {cache: false}

  benchmarks:
    cmd:
      - python benchmarks/cartpole_rollout.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed}
      - python benchmarks/cmaes_population_rollout.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed} --depths 1
      - python benchmarks/a3c_workers.py --episodes-per-worker ${benchmarks.a3c_episodes_per_worker} --seed ${benchmarks.seed}
      - python benchmarks/lane_surrogate_speed.py --steps ${benchmarks.lane_steps} --seed ${benchmarks.seed}
    deps:
      - benchmarks/cartpole_rollout.py
      - benchmarks/cmaes_population_rollout.py
      - benchmarks/a3c_workers.py
      - benchmarks/lane_surrogate_speed.py
      - data/r2/surrogates
      - src/reprolib/experiments/r2_lane_surrogates.py
      - src/reprolib/lane
      - src/reprolib/rl/a3c.py
      - src/reprolib/envs/path_following.py
      - src/reprolib/envs/car.py
      - src/reprolib/envs/mariner.py
      - src/reprolib/experiments/r3_vehicles.py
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
      - reports/benchmarks/a3c_workers_car.json: {cache: false}
      - reports/benchmarks/a3c_workers_ship.json: {cache: false}
      - reports/benchmarks/r3_env_step_cost.json: {cache: false}
      - reports/benchmarks/lane_surrogate_speed.json: {cache: false}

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
      - reports/tables/r2_dataset_scenarios.csv
      - reports/tables/r2_table2_1_position_range.csv
      - reports/tables/r2_table2_2_velocity_range.csv
      - reports/tables/r2_dataset_class_balance.csv
      - reports/figures/r2_fig2_2_position_distribution.png
      - reports/figures/r2_fig2_3_delta_distribution.png
      - reports/metrics/r2_10_lane_dataset.json
      - reports/tables/r3_sec4_1_car.csv
      - reports/tables/r3_sec4_2_mariner_turn.csv
      - reports/tables/r3_sec4_10_start_draws.csv
      - reports/tables/r3_env_step_cost.csv
      - reports/tables/r3_table1_a3c_hyperparameters.csv
      - reports/tables/r3_results_facts.csv
      - reports/tables/r3_a3c_run_diagnosis.csv
      - reports/figures/r3_sec4_1_car.png
      - reports/figures/r3_sec4_2_mariner_turn.png
      - reports/figures/r3_sec4_10_start_draws.png
      - reports/metrics/r3_10_vehicles.json
      - reports/tables/r3_car_training.csv
      - reports/tables/r3_car_performance.csv
      - reports/figures/r3_fig21_car_straight_training.png
      - reports/figures/r3_fig22_car_learning_progress.png
      - reports/figures/r3_fig23_car_straight_performance.png
      - reports/figures/r3_fig24_car_curved_training.png
      - reports/figures/r3_fig25_car_curved_performance.png
      - reports/metrics/r3_20_car_from_scratch.json
      - reports/tables/r3_ship_training.csv
      - reports/tables/r3_ship_performance.csv
      - reports/figures/r3_fig26_ship_training_10s.png
      - reports/figures/r3_fig29_ship_training_1s.png
      - reports/figures/r3_sec5_2_ship_narrow_gaussian_training.png
      - reports/figures/r3_sec5_reward_shape_training.png
      - reports/figures/r3_fig27_ship_straight_performance.png
      - reports/figures/r3_fig28_ship_curved_performance.png
      - reports/figures/r3_fig30_ship_straight_1s_performance.png
      - reports/figures/r3_sec5_2_ship_narrow_gaussian_performance.png
      - reports/metrics/r3_30_ship_from_scratch.json
      - reports/tables/r3_transfer_training.csv
      - reports/tables/r3_transfer_performance.csv
      - reports/tables/r3_table2_timing_per_step.csv
      - reports/tables/r3_transfer_learning_timing.csv
      - reports/figures/r3_fig31_finetune_training.png
      - reports/figures/r3_fig32_zero_shot_transfer.png
      - reports/figures/r3_fig33_finetuned_performance.png
      - reports/metrics/r3_40_transfer_and_timing.json
      - reports/tables/r3_penalty_training.csv
      - reports/tables/r3_penalty_performance.csv
      - reports/figures/r3_fig34_steering_penalty_car.png
      - reports/figures/r3_fig35_penalty_circling_ship.png
      - reports/metrics/r3_50_steering_penalty.json
      - reports/tables/r3_a3c_stability_runs.csv
      - reports/tables/r3_a3c_stability.csv
      - reports/figures/r3_a3c_stability_curves.png
      - reports/metrics/r3_60_a3c_stability.json
      - reports/benchmarks/a3c_workers_car.json
      - reports/benchmarks/a3c_workers_ship.json
      - reports/benchmarks/r3_env_step_cost.json
      - reports/tables/r2_surrogate_cv.csv
      - reports/tables/r2_surrogate_cv_summary.csv
      - reports/tables/r2_surrogate_metrics_per_seed.csv
      - reports/tables/r2_surrogate_closed_loop.csv
      - reports/tables/r2_surrogate_fix.csv
      - reports/tables/r2_surrogate_timing.csv
      - reports/tables/r2_table6_1_model_comparison.csv
      - reports/figures/r2_surrogate_cv_heatmap.png
      - reports/figures/r2_surrogate_training_curves.png
      - reports/figures/r2_surrogate_error_growth.png
      - reports/figures/r2_fig3_3_open_loop_mlp_cnn_lstm.png
      - reports/figures/r2_fig3_4_closed_loop_mlp_cnn_lstm.png
      - reports/figures/r2_fig3_6_open_loop_gat.png
      - reports/figures/r2_fig3_7_closed_loop_gat.png
      - reports/figures/r2_surrogate_fix.png
      - reports/figures/r2_surrogate_timing.png
      - reports/metrics/r2_20_lane_surrogates.json
      - reports/benchmarks/lane_surrogate_speed.json
    outs:
      - reports/README.md: {cache: false}
      - reports/claims.csv: {cache: false}
    metrics:
      - reports/metrics/report.json: {cache: false}
