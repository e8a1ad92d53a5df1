# Paper-scale parameters of every DVC stage (`dvc repro`). Each stage passes its section to its
# notebook with papermill -p; `dvc params diff` tracks them. The quick profile is params-quick.yaml.
r1_10_cartpole_lqr:
  seed: 0
  n_rollouts: 1000
  horizon: 250
  init_scale: 0.2
  integrator: rk4

benchmarks:
  seed: 0
  repeats: 5
  a3c_episodes_per_worker: 20

r1_20_cartpole_trajectories:
  seed: 0
  n_train: 100
  n_test: 100
  popsize: 32
  max_iter: 100
  n_survival_runs: 50
  n_workers: 2

r1_30_cartpole_models:
  seed: 0
  n_seeds: 3
  trajectory_epochs: 30
  one_step_epochs: 60
  ensemble_size: 5
  n_boot: 10000

r1_40_cartpole_more_data:
  seed: 0
  n_train: 1000  # section 7.1: 1000 training and 1000 test trajectories per class
  n_test: 1000
  popsize: 32
  max_iter: 100
  n_workers: 2
  n_seeds: 1
  trajectory_epochs: 30
  n_boot: 10000

r2_10_lane_dataset:
  seed: 0
  n_scenarios: 16  # ~22 s each at real-time factor ~5.5: ~6 min on 2 shared cores (paper: one 3712-step run)
  n_steps: 3712    # 3712 steps of 32 ms = 118.8 s per scenario, as R2's dataset
  n_robots: 20
  lane_changes: true

r3_10_vehicles:
  seed: 0
  drive_seconds: 15.0
  ship_seconds: 600.0
  n_resets: 1000
  cost_steps: 1500

r3_20_car_from_scratch:
  seed: 0
  n_seeds: 3
  episodes_straight: 600   # the report's car converged after ~400 episodes (section 5.5)
  episodes_curved: 1000    # "almost twice as long" as straight (section 5.1)
  n_workers: 2
  snapshot_every: 100

r3_30_ship_from_scratch:
  seed: 0
  n_seeds: 3
  episodes: 600            # the report's Mariner converged after ~500 episodes (section 5.5)
  n_workers: 2
  snapshot_every: 100

r3_40_transfer_and_timing:
  seed: 0
  n_seeds: 3
  episodes: 300            # the report fine-tuned for 100 episodes (section 5.3)
  n_workers: 2
  snapshot_every: 50
  timing_episodes: 40

r3_50_steering_penalty:
  seed: 0
  episodes_car: 600
  episodes_ship: 600
  n_workers: 2
  snapshot_every: 100
