# Key and metric columns of each published table, so the report can put paper beside ours.
# A reproduced table reports/tables/<name>.csv has the same key and metric columns (plus extras).
r1_table1_model_comparison_cartpole: {keys: [type, n_params], metrics: [mse]}
r1_table2_depth_cartpole: {keys: [depth, n_params, eval_set], metrics: [mse]}
r1_table3_no_policy_cartpole: {keys: [policy, no_policy, n_params], metrics: [mse]}
r1_table4_model_comparison_reacher: {keys: [type, n_params], metrics: [mse]}
r1_table5_depth_reacher: {keys: [depth, n_params, eval_set], metrics: [mse]}
r1_table6_no_policy_reacher: {keys: [policy, no_policy, n_params], metrics: [mse]}
r2_table2_1_position_range: {keys: [variable], metrics: [min, max, range]}
r2_table2_2_velocity_range: {keys: [variable], metrics: [min, max, range]}
r2_table5_3_imitation_comparison: {keys: [model], metrics: [mean_reward, max_reward, training_time_min]}
r2_table6_1_model_comparison: {keys: [model], metrics: [open_loop, closed_loop, training_time_min, simulation_time_s]}
r3_results_facts: {keys: [fact], metrics: [value]}
r3_table1_a3c_hyperparameters: {keys: [parameter], metrics: [value]}
r3_table2_timing_per_step: {keys: [model, threads], metrics: [total_s, algorithm_s, simulation_s, action_s, sensors_s]}
r3_transfer_learning_timing: {keys: [scenario], metrics: [episodes, steps_per_thread, seconds_per_step, total_time_s]}
