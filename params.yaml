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
  n_train: 500   # section 7.1 suggests 1000 + 1000: set n_train 1000 and n_test 1000 for the full study (about 1 h more on 2 cores)
  n_test: 200
  popsize: 32
  max_iter: 100
  n_workers: 2
  n_seeds: 1
  trajectory_epochs: 30
  n_boot: 10000
