# @package _global_
# The paper's figure, for GPUs: reacher VOVG at its full training sizes (40 planning updates,
# horizon 100, 1e6 updates), 20k and 40k demos.
defaults:
  - planning_steps
  - _self_

name: planning_steps_paper
task: reacher3_vovg
train_config: upn_reacher_vovg_paper
num_demos: [20000, 40000]
episodes: 200
num_threads: 8
train:                   # the paper's outer loop (replacing the CPU-sized values of planning_steps.yaml)
  planner:
    optim_steps: 40
  trainer:
    total_updates: 1000000
    val_every: 10000
  data:
    num_val_demos: 1000
  eval:
    gif_episodes: 0
