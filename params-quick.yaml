# Quick profile: the same stages with small budgets (`make repro-quick`, a temporary DVC experiment).
# Only values that differ from params.yaml are listed. A3C runs use one worker here, so the quick
# profile is deterministic end to end (several asynchronous workers are not; the tests cover them).
r1_10_cartpole_lqr:
  n_rollouts: 20

benchmarks:
  repeats: 1
  a3c_episodes_per_worker: 2
  lane_steps: 200
  lane_repeats: 1

r1_20_cartpole_trajectories:
  n_train: 8
  n_test: 8
  max_iter: 40
  n_survival_runs: 8

r1_30_cartpole_models:
  n_seeds: 2
  trajectory_epochs: 3
  one_step_epochs: 3
  ensemble_size: 2
  n_boot: 1000

r1_40_cartpole_more_data:
  n_train: 10
  n_test: 10
  max_iter: 40
  n_seeds: 1
  trajectory_epochs: 3
  n_boot: 1000

r1_50_cartpole_ablation:
  trajectory_epochs: 3
  n_train_more: 80
  anchor_epochs: 2
  nn_anchor_maxfevals: 800
  n_boot: 1000

r1_60_reacher_trajectories:
  n_train: 3
  n_test: 3
  max_iter: 4
  chunk_size: 2      # two CMA-ES chunks per dataset: executor tasks (tests/test_quick_pipeline.py reruns it on ray)

r1_62_reacher_search_budget:
  n_train: 3
  n_test: 3
  max_iter: 2

r1_65_reacher_models:
  n_seeds: 1
  trajectory_epochs: 3
  one_step_epochs: 3
  n_boot: 2000

r2_10_lane_dataset:
  n_scenarios: 3
  n_steps: 200

r2_20_lane_surrogates:
  n_seeds: 1
  epochs: 2
  patience: 1
  gat_epochs: 2
  gat_lr_step_epochs: 1
  gat_n_seeds: 1
  train_stride: 1
  cv_n_past: [1, 4]
  cv_n_future: [1, 3]
  cv_epochs: 2
  cv_steps: 30
  closed_loop_steps: 60
  closed_loop_starts: 2
  fix_noise_m: [0.02]
  fix_noise_rad: [0.05]
  fix_horizons: [2, 3]
  fix_epochs: 1
  fix_ramp_epochs: 0
  fix_train_stride: 1
  fix_n_seeds: 1
  timing_steps: 100

r2_30_rl_agents:
  n_seeds: 1
  ppo_timesteps: 8192
  a2c_timesteps: 8192
  n_envs: 4
  episode_length: 150
  checkpoint_every: 4096
  eval_episodes: 20
  closed_loop_steps: 150
  closed_loop_starts: 1
  timing_steps: 100
  n_boot: 1000

r2_40_imitation:
  n_seeds: 1
  episode_length: 150
  bc_epochs: 5
  rl_expert_episodes: 20
  dagger_rounds: 3
  dagger_episodes_per_round: 10
  dagger_epochs: 2
  eval_episodes: 20
  closed_loop_steps: 150
  closed_loop_starts: 1
  timing_steps: 100
  n_boot: 1000

r2_50_model_comparison:
  closed_loop_steps: 150
  closed_loop_starts: 1

r3_10_vehicles:
  drive_seconds: 6.0
  n_resets: 50
  cost_steps: 200

r3_20_car_from_scratch:
  n_workers: 1
  n_seeds: 1
  episodes_straight: 12
  episodes_curved: 12
  snapshot_every: 6

r3_30_ship_from_scratch:
  n_workers: 1
  n_seeds: 1
  episodes: 12
  snapshot_every: 6

r3_40_transfer_and_timing:
  n_workers: 1
  n_seeds: 1
  episodes: 12
  snapshot_every: 6
  timing_episodes: 4

r3_50_steering_penalty:
  n_workers: 1
  episodes_car: 12
  episodes_ship: 12
  snapshot_every: 6

r3_60_a3c_stability:
  n_workers: 1
  n_seeds: 1
  episodes: 12

r3_60_a3c_stability_car:
  n_workers: 1
  n_seeds: 1
  episodes: 12

r3_20_car_from_scratch_lr1e4:
  n_workers: 1
  n_seeds: 1
  n_seeds_curved: 1
  episodes_straight: 12
  episodes_curved: 12
  snapshot_every: 6

r3_30_ship_from_scratch_lr1e4:
  n_workers: 1
  n_seeds: 1
  n_seeds_other: 1
  episodes: 12
  snapshot_every: 6

r3_40_transfer_and_timing_lr1e4:
  n_workers: 1
  n_seeds: 1
  episodes: 12
  snapshot_every: 6
  timing_episodes: 4

r3_50_steering_penalty_lr1e4:
  n_workers: 1
  n_seeds: 1
  episodes_car: 12
  episodes_ship: 12
  snapshot_every: 6

r3_70_a3c_runs:
  bootstrap_reps: 200
