# Quick profile: the same stages with small budgets (`make repro-quick`, a temporary DVC experiment).
# Only values that differ from params.yaml are listed.
r1_10_cartpole_lqr:
  n_rollouts: 20

benchmarks:
  repeats: 1
