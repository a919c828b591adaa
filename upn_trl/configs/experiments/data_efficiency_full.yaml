# @package _global_
# python -m upn_trl.experiments.data_efficiency --config-name experiments/data_efficiency_full
#     --multirun hydra/launcher=joblib shard.count=2 shard.index=0,1      (then once without, to gather)
#
# The data-efficiency grid at each task's full training budget: every cell trains for as many
# updates as its task's main job had when it ran (upn_point: 9,000, 7,500 now; upn_point_vovg: 12,000), equal for every method,
# with two training seeds. The default grid (2,000 updates a cell) ranks the methods early in
# UPN's training. The baselines get UPN's tuning where it applies to them: the weight average and
# schedule of trainer=cpu (every method), the horizon curriculum (AIL, as the paper has it) and the
# first action weighed 4x in AIL's sequence loss (RIL is scored on the first action alone).
# One thread per process; cost per (size, seed) on one core: UPN about 25 min, RIL and AIL about
# 11 min each (the per-update times in data_efficiency.yaml's header).
defaults:
  - data_efficiency
  - _self_

name: data_efficiency_full
tasks: [point_fovg]      # point VOVG (12,000 updates a cell): experiments/data_efficiency_full_point_vovg.yaml
seeds: [0, 1]
episodes: 200            # held-out test tasks per cell, as the main jobs evaluate
train:
  trainer:
    val_every: 250
task_train:              # each task's main-job budget (configs/upn_point*.yaml)
  point_fovg:
    trainer:
      total_updates: 9000
  point_vovg:
    trainer:
      total_updates: 12000
method_train:
  upn:
    trainer:
      curriculum_updates: 1000  # the main job's
  ail:
    trainer:
      curriculum_updates: 1000
    loss:
      first_action_weight: 4.0  # UPN's (configs/loss/imitation_cpu.yaml)
