# Paper-scale parameters of every DVC stage (`dvc repro`). Each notebook stage passes its section to its
# notebook through papermill as YAML values (reprolib.pipeline.run_notebook); `dvc params diff` tracks
# them. The quick profile is params-quick.yaml.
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
  lane_steps: 5625          # steps of the lane_surrogate_speed scenario (180 s)
  lane_repeats: 3           # its rounds (best of 3, in rounds: the VM drifts over minutes)

r1_20_cartpole_trajectories:
  seed: 0
  n_train: 100
  n_test: 100
  popsize: 32
  max_iter: 100
  n_survival_runs: 50
  n_workers: 2
  lqr_gain_low: 0.5    # LQR gain factors U(0.5, 1.5): our choice (the reference code: U(1, 1.5); "chaotic" U(0, 0.75))
  lqr_gain_high: 1.5

r1_30_cartpole_models:
  seed: 0
  n_seeds: 3
  trajectory_epochs: 30
  one_step_epochs: 60
  ensemble_size: 5
  n_boot: 10000

r1_40_cartpole_more_data:
  seed: 0
  n_train: 1000  # section 7.1: 1000 + 1000 trajectories per NN depth (about 1 h on 2 cores; 500 + 200 took 22 min)
  n_test: 1000
  popsize: 32
  max_iter: 100
  n_workers: 2
  n_seeds: 1
  trajectory_epochs: 30
  n_boot: 10000

# Issue 12, LQR side: 12 protocol variants x 3 seeds. Cost estimated from the quick run (37 s) and from paper-size
# timings of one model per recipe, both measured here at load ~2.5 on the 2 cores: a gradient step costs ~3.3 ms at
# batch 256 and ~2 ms at batch 32. Per model: today's recipe 2940 steps (~10 s), all pairs 5880 (~20 s), 1000
# trajectories 29310 (~100 s), the anchor recipe 62500 (~125 s); 21 models (7 data x recipe pairs x 3 seeds) take
# ~1200 s to train, new LQR datasets ~1 min, evaluations ~2 min: ~25 min in one process, ~15 min on 2 cores (executor tasks)
# (about twice that if the cores are shared). The NN side (nn_anchor): ~1.3 s per search at the 3200 cap, 16-search
# samples stable at depths 0 and 1 ~0.69 (~145 draws per split), depth 5 0 of 16 (recorded unbuildable after its
# 4 x 100 draws): ~800 searches, ~10 min on 2 cores; its CMA-ES chunks are resumable (data/.partial/r1_ablation).
r1_50_cartpole_ablation:
  seed: 0
  n_seeds: 3
  trajectory_epochs: 30    # r1/30's
  n_train_more: 1000       # R1 6.2's suggestion
  all_pairs_samples: 50000
  anchor_epochs: 50        # conf/models/t.yaml @ 6d92882 of natolambert/continuousprediction
  anchor_batch_size: 32
  anchor_lr: 0.0004
  anchor_samples: 40000    # its max_size 50000 x split 0.8
  nn_anchor_maxfevals: 3200  # anchor-style NN searches: our searches' budget (32 x 100) as the stated cap
  n_boot: 10000

r1_60_reacher_trajectories:
  seed: 0
  n_train: 100             # R1 5.2.1
  n_test: 100
  popsize: 32              # the cartpole stage's CMA-ES budget (32 x 100 = 3200 rollouts per policy, a cap)
  max_iter: 100
  chunk_size: 50
  n_workers: 2
  extra_classes: true      # declared extra rows: pid_cos_q (the lineage's quirk), nn5_d1 (five outputs)

r1_62_reacher_search_budget:
  seed: 0                  # r1/60's (checked: the same draws)
  n_train: 100             # r1/60's (checked)
  n_test: 100
  popsize: 32              # the lowered budget: a quarter of r1/60's generations (32 x 25 = 800 rollouts per policy);
                           # 32 x 50 (commit bdbe71b, run beside a test job) kept the stable share, its 1600 s missed the goal
  max_iter: 25
  chunk_size: 50
  n_workers: 2

r1_65_reacher_models:
  seed: 0
  n_seeds: 5               # >= 5 where a verdict reads a CI (issue 10); the one-step rows spread over orders of magnitude
  trajectory_epochs: 30    # the cartpole stage's (r1/30)
  one_step_epochs: 60
  n_boot: 10000

r2_10_lane_dataset:
  seed: 0
  n_scenarios: 16  # ~22 s each at real-time factor ~5.5: ~6 min on 2 shared cores (paper: one 3712-step run)
  n_steps: 3712    # 3712 steps of 32 ms = 118.8 s per scenario, as R2's dataset
  n_robots: 20
  lane_changes: true

# Paper profile (issue 13: the thesis's training budget, the extension rows, the fix grid), sized to ~45 min typical,
# ~55 min worst case on the 2 shared cores. Costs measured here on 2026-12-16 at load ~5 (a paper-scale stage was
# running beside; an idle machine is ~1.6x faster: the committed idle run had MLP 0.057 ms per scene-epoch), per
# training scene (20 robots) and epoch with the validation pass: MLP 0.08, CNN 0.14, LSTM (matrix) 0.23, LSTM
# (per robot) 0.21, GCN 0.11, GAT 0.24, residual MLP 0.11-0.14, kNN residual MLP 0.16 ms; a rollout-loss step
# 0.084 (MLP) and 0.21 (GAT) ms per scene; a 2500-step closed loop with its metrics 6-10 s per model.
# With r2_10's 16 scenarios x 3712 steps (split 11/3/2), train_stride 8 gives 5.1k training scenes (R2: 3712):
#   CV 24 MLP fits ~ 110 s;
#   training, 3 seeds: MLP, CNN, both LSTMs, GCN and the two extensions 5.3 s per epoch together, early-stopped
#     (patience 8) at <= 60 epochs: ~400 s at a typical 25 epochs, 950 s if all run 60; the GAT's 200 epochs
#     1.2 s each = 240 s per seed, 730 s for 3 (fits: no seed bound needed, gat_n_seeds 3);
#   evaluation of 24 models (open loop on 7.4k test scenes, 2500-step closed loops on 8 test + 12 val scenes) ~ 200 s;
#   fix grid, 2 models x 2 noise levels x 2 horizons x 2 seeds = 16 fine-tunings of 6 epochs on 2.6k scenes
#     (fix_train_stride 16), curriculum horizons 7, 13, 20, 20, 20, 20 (h20) and 13, 27, 40, 40, 40, 40 (h40):
#     MLP ~ 60 s per noise level and seed (both horizons), GAT ~ 160 s: ~ 890 s, evaluation ~ 130 s;
#   perturbed simulator ~ 25 s; timing of 6 models (simulator 5625 steps, alone and batched x 100) ~ 225 s;
#   imports and figures ~ 30 s.  Total ~ 2700 s (45 min) typical, ~ 3300 s (55 min) if every model runs 60 epochs.
r2_20_lane_surrogates:
  seed: 0
  n_seeds: 3
  epochs: 60                # at most; MLP, CNN, LSTMs, GCN and the extensions stop early on the validation scenarios
  patience: 8               # epochs without a validation improvement before stopping (best weights restored)
  min_rel_improvement: 0.001
  batch_size: 64
  lr: 0.001
  gat_epochs: 200           # R2 3.3
  gat_lr: 0.001             # R2 states no starting rate: the others' rate
  gat_lr_step_epochs: 40    # "lr = 0.1 t / 40" read as StepLR(step_size=40, gamma=0.1), t in epochs (the literal
  gat_lr_gamma: 0.1         #   formula grows without bound); the module docstring says why
  gat_n_seeds: 3
  knn_k: 4                  # nearest robots of the neighbour-aware extension
  train_stride: 8           # windows every 8th step (0.26 s): 5.1k training scenes, R2's 3712-scene scale
  cv_n_past: [1, 2, 4, 8]   # R2 sweeps n = 1..10; a coarser grid
  cv_n_future: [1, 3, 5]    # R2 sweeps m = 1..5
  cv_folds: 2               # scenario-level folds over the 14 train + val scenarios
  cv_epochs: 10
  cv_model: mlp
  cv_steps: 500             # 16 s closed loop per CV score
  closed_loop_steps: 2500   # 80 s of the 118.8 s runs (R2: the whole scenario)
  closed_loop_starts: 4     # per test scenario: 8 scenes x 20 robots
  fix_models: [mlp, gat]    # the fix grid: 2 models x 2 noise levels x 2 horizons x fix_n_seeds
  fix_noise_m: [0.02, 0.05]   # m on x, y (a tenth to a quarter of the 0.2 m lane width) ...
  fix_noise_rad: [0.05, 0.1]  # ... paired with rad on the heading
  fix_horizons: [20, 40]    # rollout-loss steps (0.64 s, 1.28 s)
  fix_epochs: 6             # fine-tuning epochs from the trained model
  fix_ramp_epochs: 3        # curriculum: the horizon grows to the cell's over the first 3 epochs
  fix_lr: 0.001
  fix_train_stride: 16      # every 16th training step (2.6k scenes): rollouts of 20-40 steps overlap anyway
  fix_n_seeds: 2
  timing_steps: 5625        # 180 s, R2's "3-minute simulation"
  timing_scenes: 100
  timing_repeats: 1

r2_30_rl_agents:
  seed: 0
  n_seeds: 3
  ppo_timesteps: 1000000     # R2's "1 million epochs", read as timesteps (an inference)
  a2c_timesteps: 1000000
  n_envs: 8
  log_std_init: 0.0          # SB3's default
  n_history: 5
  episode_length: 288        # inferred from R2 5.1's x/288 scores
  checkpoint_every: 100000
  resume: false
  eval_episodes: 100
  eval_seed: 0
  closed_loop_steps: 2500    # as r2_20
  closed_loop_starts: 4
  timing_steps: 5625         # 20 robots x 180 s at 32 ms
  n_boot: 2000

r2_40_imitation:
  seed: 0
  n_seeds: 3
  n_history: 5
  episode_length: 288
  bc_epochs: 10
  bc_batch_size: 256
  bc_lr: 0.001
  simulator_stride: 1
  rl_expert_episodes: 500
  dagger_rounds: 10          # R2 5.2: about 10 rounds
  dagger_episodes_per_round: 50
  dagger_beta_start: 1.0
  dagger_beta_end: 0.0
  dagger_epochs: 5
  eval_episodes: 100
  eval_seed: 0
  closed_loop_steps: 2500
  closed_loop_starts: 4
  timing_steps: 5625
  n_boot: 2000

r2_50_model_comparison:
  seed: 0
  n_history: 5
  open_loop_stride: 8        # r2/20's train_stride
  closed_loop_steps: 2500    # as r2_30 / r2_40
  closed_loop_starts: 4

r3_10_vehicles:
  seed: 0
  drive_seconds: 15.0
  ship_seconds: 600.0
  n_resets: 1000
  cost_steps: 1500

r3_20_car_from_scratch:
  seed: 0
  n_seeds: 3
  n_seeds_curved: 1
  profile: table1
  episodes_straight: 600   # the report's car converged after ~400 episodes (section 5.5)
  episodes_curved: 1000    # "almost twice as long" as straight (section 5.1)
  n_workers: 2
  snapshot_every: 100

r3_30_ship_from_scratch:
  seed: 0
  n_seeds: 3
  n_seeds_other: 1
  profile: table1
  episodes: 600            # the report's Mariner converged after ~500 episodes (section 5.5)
  n_workers: 2
  snapshot_every: 100

r3_40_transfer_and_timing:
  seed: 0
  n_seeds: 3
  profile: table1
  episodes: 300            # the report fine-tuned for 100 episodes (section 5.3)
  n_workers: 2
  snapshot_every: 50
  timing_episodes: 40

r3_50_steering_penalty:
  seed: 0
  n_seeds: 1
  profile: table1
  episodes_car: 600
  episodes_ship: 600
  n_workers: 2
  snapshot_every: 100

r3_60_a3c_stability:
  seed: 0
  n_seeds: 5
  episodes: 600      # as r3/30's Mariner runs; 4 variants x 5 seeds, about 27 min on 2 cores
  n_workers: 2
  base_run: ship_straight
  variants: [table1, actor_lr_1e-4, lock_updates, one_worker]

# r3_60 on the car (r3/20's car_straight): the single-worker declared variant at Table 1's lr, 5 seeds
r3_60_a3c_stability_car:
  seed: 0
  n_seeds: 5
  episodes: 600
  n_workers: 2
  base_run: car_straight
  variants: [one_worker]

# Declared variant profile: R3 at actor lr 1e-4, everything else Table 1 (issue 11); 5 seeds on the
# straight paths, 3 on the other runs
r3_20_car_from_scratch_lr1e4:
  seed: 0
  n_seeds: 5
  n_seeds_curved: 3
  profile: actor_lr_1e-4
  episodes_straight: 600
  episodes_curved: 1000
  n_workers: 2
  snapshot_every: 100

r3_30_ship_from_scratch_lr1e4:
  seed: 0
  n_seeds: 5
  n_seeds_other: 3
  profile: actor_lr_1e-4
  episodes: 600
  n_workers: 2
  snapshot_every: 100

r3_40_transfer_and_timing_lr1e4:
  seed: 0
  n_seeds: 5
  profile: actor_lr_1e-4
  episodes: 300
  n_workers: 2
  snapshot_every: 50
  timing_episodes: 40

r3_50_steering_penalty_lr1e4:
  seed: 0
  n_seeds: 3
  profile: actor_lr_1e-4
  episodes_car: 600
  episodes_ship: 600
  n_workers: 2
  snapshot_every: 100

r3_70_a3c_runs:
  bootstrap_reps: 2000
  seed: 0
