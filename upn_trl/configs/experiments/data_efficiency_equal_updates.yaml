# @package _global_
# python -m upn_trl.experiments.data_efficiency --config-name experiments/data_efficiency_equal_updates
#
# The default data-efficiency grid gives every method 2,000 updates, enough for RIL and AIL to reach
# most of what they reach but not for UPN, which needs several thousand more. This is one column of
# the grid at 6,300 updates (the main job's budget when report/ was measured; configs/upn_point.yaml has its budget now):
# point_fovg, 3,000 demos, UPN with the main job's curriculum. About 17 min (UPN) + 2 x 8 min (RIL, AIL)
# on one core; the methods can run as separate processes into the same out_dir (methods=[upn] and
# methods=[ril,ail]), and a last rerun with all three (every cell skipped) writes results.json.
defaults:
  - data_efficiency
  - _self_

name: data_efficiency_equal_updates
tasks: [point_fovg]
num_demos:
  point_fovg: [3000]
  point_vovg: [3000]
  reacher3_fovg: [3000]
  reacher3_vovg: [3000]
train:
  trainer:
    total_updates: 6300        # equal for every method
    val_every: 250
  data:
    num_val_demos: 100
  eval:
    gif_episodes: 0
method_train:
  upn:
    trainer:
      curriculum_updates: 1000  # the main job's
  ail:
    trainer:
      curriculum_updates: 1000
