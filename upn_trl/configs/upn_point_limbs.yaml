# python -m upn_trl.train --config-name upn_point_limbs
#
# The point robot UPN whose latent distance rewards the ant (the paper's "Point Robot to Ant
# Transfer"): point_fovg's tasks with the robot drawn in one of 40 limbed appearances per task
# (env=point_fovg_limbs, upn_trl/envs/limbs.py), so that the encoder follows the robot's centre
# whatever its shape. The fixed layout is the ant arena's (ant_fovg). CPU-sized like upn_point.
defaults:
  - upn_point
  - override env: point_fovg_limbs
  - _self_
name: upn_point_limbs
trainer:
  total_updates: 9000         # the budget it was measured at (README), trainer=cpu's before the main job's went to 7,500
data:
  num_demos: 10000            # 250 demos per appearance (the paper's: 40k trajectories over 40 appearances)
  num_val_demos: 500
model:
  pose_decoder: true          # a linear read-out of the robot's centre from each image's features (reward=upn_point_pose reads it)
loss:
  pose_weight: 3.0            # auxiliary: locate the centre whatever the limbs (upn_point_vovg's value; 0: the paper's recipe)
