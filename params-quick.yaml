# Quick profile: the same stages with small budgets (`make repro-quick`, a temporary DVC experiment).
# Only values that differ from params.yaml are listed.
r1_10_cartpole_lqr:
  n_rollouts: 20

benchmarks:
  repeats: 1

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
