# @package _global_
# python -m upn_trl.experiments.transfer_probe
#
# Does a point robot's encoder read the ant? Each robot moved along start -> goal lines of test
# tasks: the latent distance to the goal image at each stop, its rank correlation with the true
# distance, and the pose read-out's error. One cell per (checkpoint, robot): its own point task,
# then each ant task.
defaults:
  - /transfer_probe_schema    # the typed config (upn_trl/config_checks/experiment_schemas.py): keys, types, ranges
  - _self_

name: transfer_probe
out_dir: outputs/experiments/${name}
checkpoints:             # point robot UPNs: the limbed one reward=upn_point reads, and the main job's (one appearance)
  - outputs/upn_point_limbs-s0/checkpoints/best
  - outputs/upn_point-s0/checkpoints/best
ant_tasks:               # ant_fovg draws the torso as the point robot's disc, ant_fovg_true_size at its own size
  - ant_fovg
  - ant_fovg_true_size
num_tasks: 64            # test tasks of the checkpoint's point task (the ant's: its footprint's distribution)
seed: 0
fractions: [0.0, 0.25, 0.5, 0.75, 0.9, 1.0]   # stops along each task's start -> goal line
huber_delta: 0.85        # the planner's Huber delta (the paper's)
num_threads: 1
shard:                   # this run's share of the cells (--multirun shard.count=N shard.index=0,...,N-1; then once more without, to gather)
  index: 0
  count: 1

hydra:
  run:
    dir: ${upn.run_dir:${out_dir}}
  sweep:
    dir: ${upn.run_dir:${out_dir}}/sweeps
    subdir: shard-${shard.index}-of-${shard.count}
  output_subdir: .hydra
  job:
    chdir: false
