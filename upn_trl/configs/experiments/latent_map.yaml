# @package _global_
# python -m upn_trl.experiments.latent_map checkpoints=[<a point checkpoint>,<a reacher checkpoint>]
#
# The latent distance from a fixed initial pose to random final poses, on the arena image, beside
# the Euclidean distance and the obstacle-aware path length. One cell per checkpoint (its own task).
defaults:
  - /latent_map_schema        # the typed config (upn_trl/config_checks/experiment_schemas.py): keys, types, ranges
  - _self_

name: latent_map
out_dir: outputs/experiments/${name}
checkpoints:             # the main job's UPN and the RL table's reacher UPN encoder (rl_table.yaml's encoders.upn) by default
  - outputs/upn_point-s0/checkpoints/best
  - outputs/upn_reacher_vovg_tip_metric-s0/checkpoints/best
task: null               # the task probed: null, each checkpoint's own; or one of the checkpoints' robot (e.g. reacher3_hard_fg, the RL table's fixed goal, for reacher checkpoints; then one checkpoint a run)
from_pose: start         # whose image the distances are measured from: start, the layout's initial pose (the planner's view, the paper's figure); goal, its goal pose, the marker kept at its goal (a fixed-goal reward's view)
num_poses: 150           # the paper's
seed: 0                  # the test layout's split seed and the random poses'
layout_index: 0          # which test task's layout and initial pose
huber_delta: 0.85        # the planner's Huber delta (the paper's)
num_threads: 1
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
