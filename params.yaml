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
