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

  benchmarks:
    cmd:
      - python benchmarks/cartpole_rollout.py --repeats ${benchmarks.repeats} --seed ${benchmarks.seed}
    deps:
      - benchmarks/cartpole_rollout.py
      - src/reprolib/envs/cartpole.py
      - src/reprolib/pipeline/benchmark.py
    params:
      - benchmarks
    outs:
      - reports/benchmarks/cartpole_batched_rollout.json: {cache: false}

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
      - reports/benchmarks/cartpole_batched_rollout.json
    outs:
      - reports/README.md: {cache: false}
      - reports/claims.csv: {cache: false}
    metrics:
      - reports/metrics/report.json: {cache: false}
