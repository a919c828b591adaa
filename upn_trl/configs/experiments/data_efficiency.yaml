# @package _global_
# python -m upn_trl.experiments.data_efficiency           (the paper's sizes: --config-name experiments/data_efficiency_paper)
#
# Success on test tasks vs number of demonstrations for UPN, RIL and AIL beside the expert.
# Sized for a 2-core CPU: the two point tasks in about an hour on one otherwise idle core (one
# torch thread). Measured here, process CPU time per cell of a 300-update check run (84 px, batch
# 64, plan horizon 16, 100 test tasks): UPN 52 s, RIL 23 s, AIL 24 s, i.e. about 0.16 s per UPN
# update (8 planning steps), 0.07 s per RIL or AIL update and 4 s per evaluation (under a second
# CPU job the per-update times rose to 0.21 / 0.11 / 0.08 s). 2,000 updates per cell -> about
# 10 minutes per (task, size) for the three methods, x 3 sizes x 2 tasks = about 60 minutes, plus
# under a minute of demo collection. More seeds: seeds=[0,1,2] adds an hour per seed and reruns
# nothing. UPN needs several thousand updates before its plans are usable (the README's main job
# trains 7,500), so at 2,000 updates a cell ranks the methods early in training;
# experiments/data_efficiency_equal_updates.yaml is one column of this grid at a larger budget.)
# Values under train / task_train / method_train are merged into the cells' training configs;
# a key the default does not list needs Hydra's '+', e.g. +train.trainer.batch_size=32.
defaults:
  - /data_efficiency_schema        # the typed config (upn_trl/config_checks/experiment_schemas.py): keys, types, ranges
  - _self_

name: data_efficiency
out_dir: outputs/experiments/${name}    # cells/, runs/, data/, results.json, data_efficiency.png; rerun to resume or extend
seed: 0                  # the test tasks every cell is evaluated on (each cell's eval.seed)
num_threads: 1           # torch threads (see configs/trainer/cpu.yaml)
shard:                   # this run's share of the cells, for Hydra's launchers (--multirun shard.count=N shard.index=0,...,N-1; then once more without, to gather)
  index: 0
  count: 1
tasks: [point_fovg, point_vovg]
methods: [upn, ril, ail] # model= choices; the expert, greedy and random run once per task
num_demos:               # training demonstrations per task (x axis)
  point_fovg: [300, 1000, 3000]
  point_vovg: [300, 1000, 3000]
  reacher3_fovg: [300, 1000, 3000]
  reacher3_vovg: [300, 1000, 3000]
seeds: [0]               # one run per (method, size) and seed (model init, batches and dataset)
episodes: 100            # held-out test tasks per cell
train_configs:           # the upn_trl.train config each task's cells start from
  point_fovg: upn_point
  point_vovg: upn_point_vovg
  reacher3_fovg: upn_reacher
  reacher3_vovg: upn_reacher_vovg
train:                   # merged into every cell's training config (after model= and the data size)
  trainer:
    total_updates: 2000
    val_every: 250
  data:
    num_val_demos: 100
  eval:
    gif_episodes: 0
task_train: {}           # task -> more of the same for that task's cells only
method_train:            # method -> more of the same for that method's cells only (merged last)
  upn:
    trainer:
      curriculum_updates: 500   # Poisson-short horizons for the first quarter of the cell's updates
  ail:
    trainer:
      curriculum_updates: 500   # AIL takes UPN's curriculum (the paper); RIL keeps model=ril's uniform sampling

hydra:
  run:
    dir: ${upn.run_dir:${out_dir}}
  sweep:                 # --multirun: each launched job's .hydra/ record under the experiment's folder
    dir: ${upn.run_dir:${out_dir}}/sweeps
    subdir: shard-${shard.index}-of-${shard.count}
  output_subdir: .hydra
  job:
    chdir: false
