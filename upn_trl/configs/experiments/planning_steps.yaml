# @package _global_
# python -m upn_trl.experiments.planning_steps           (the paper's sizes: --config-name experiments/planning_steps_paper)
#
# Success vs test-time planning steps for a UPN trained with 40 planning updates (the paper's
# training value; the main job trains with 8). Sized for a 2-core CPU, on the task where a CPU
# budget learns (point FOVG): 9,000 updates per seed (the main job's when it ran; 7,500 now) at 40 planning steps, then the
# sweep on 200 test tasks. Each seed is one process on one core; the two run side by side as two
# shards (--multirun hydra/launcher=joblib shard.count=2 shard.index=0,1), and a last run without
# them (every cell skipped) writes results.json. The reacher: task=reacher3_fovg train_config=upn_reacher.
defaults:
  - /planning_steps_schema        # the typed config (upn_trl/config_checks/experiment_schemas.py): keys, types, ranges
  - _self_

name: planning_steps
out_dir: outputs/experiments/${name}
seed: 0                  # the test tasks every evaluation meets
num_threads: 1
shard:                   # this run's share of the cells, for Hydra's launchers (--multirun shard.count=N shard.index=0,...,N-1; then once more without, to gather)
  index: 0
  count: 1
task: point_fovg         # the paper's figure is on reacher VOVG (planning_steps_paper)
train_config: upn_point
num_demos: [3000]
seeds: [0, 1]
test_plan_steps: [10, 20, 40, 80, 160]
episodes: 200
train:                   # merged into each training config
  planner:
    optim_steps: 40      # the paper's training value (the prototype trained with 5 gained nothing from more)
  trainer:
    total_updates: 9000   # the main job's budget when these cells ran (it trains 7,500 now: configs/trainer/cpu.yaml)
    num_threads: 1        # one core per seed: two seeds run side by side
    adapt_threads: false
    val_every: 250
  data:
    num_val_demos: 100
  eval:
    gif_episodes: 0

hydra:
  run:
    dir: ${upn.run_dir:${out_dir}}
  sweep:                 # --multirun: each launched job's .hydra/ record under the experiment's folder
    dir: ${upn.run_dir:${out_dir}}/sweeps
    subdir: shard-${shard.index}-of-${shard.count}
  output_subdir: .hydra
  job:
    chdir: false
