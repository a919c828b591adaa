# @package _global_
# python -m upn_trl.experiments.plan_fidelity checkpoint=<a UPN checkpoint> [task=<a task of its robot>]
#
# What a UPN's plans promise in latent space against what the robot reaches with them, at each
# number of test-time planning updates: the planning loss the model predicts, the one the reached
# frame's encoding gives, the model's prediction error, the plan's share of out-of-bounds actions,
# and MPC success. Tells a model the planner exploits from a latent distance that misleads.
defaults:
  - /plan_fidelity_schema     # the typed config (upn_trl/config_checks/experiment_schemas.py): keys, types, ranges
  - _self_

name: plan_fidelity
out_dir: outputs/experiments/${name}
checkpoint: outputs/upn_reacher_vovg_tip_metric-s0/checkpoints/best   # the RL table's reacher UPN (rl_table.yaml's encoders.upn)
task: reacher3_hard_fg   # the task planned on: null, the checkpoint's own; or one of its robot (the RL table's fixed goal here, where more updates hurt)
plan_steps: [8, 16, 40, 80, 160]   # test-time planning updates, one cell each (0: the initial plan itself)
episodes: 200            # held-out tasks of the test split
seed: 0                  # the test tasks' split seed and the initial plans'
mpc: true                # also evaluate MPC at each update count over the whole episode (the costly part: about a minute a cell at 160 updates)
start: task              # task: each test task's own start; goal: every task starts at its goal pose (does the planner hold a goal it has reached?)
num_threads: 2
shard:                   # this run's share of the cells, for Hydra's launchers (--multirun shard.count=N shard.index=0,...,N-1; then once more without, to gather)
  index: 0
  count: 1

hydra:
  run:
    dir: ${upn.run_dir:${out_dir}}
  sweep:                 # --multirun: each launched job's .hydra/ record under the experiment's folder
    dir: ${upn.run_dir:${out_dir}}/sweeps
    subdir: shard-${shard.index}-of-${shard.count}
  output_subdir: .hydra
  job:
    chdir: false
