# The point robot with varying obstacle layouts (VOVG), CPU-sized like upn_point.
defaults:
  - upn_point
  - override env: point_vovg
  - _self_
name: upn_point_vovg
trainer:
  total_updates: 12000        # sized for about 20 minutes at 2 threads on the faster hosts (the README gives the measured wall times)
  final_goal_fraction: 0.8    # samples whose goal is the demo's end (the main job's 0.5): most test goals here lie beyond the plan and behind an obstacle
data:
  num_demos: 20000            # the paper's VOVG dataset (collected in about 2 minutes): with 3,000 layouts the validation loss rose after 3,500 updates
model:
  pose_decoder: true          # a linear read-out of the robot's pose from each image's features, for the auxiliary loss below
loss:
  pose_weight: 3.0            # auxiliary: the encoder must locate the robot in images whose obstacles vary (0: the paper's recipe)
eval:
  plan_steps: 16              # test-time planning updates of each MPC step (trained with 8): chosen on the val split's tasks (README)
