# @package _global_
# The reactive imitation learner (supplementary, "Reactive Imitation Learner"): UPN's conv encoder
# on the current and goal images, two hidden layers of 128 fusing them with the joint state, one
# action out, executed without planning. `model=ril` also selects its loss and, as the paper's
# RIL/AIL table says ("Batch Sampling (RIL): Uniform"), turns the horizon curriculum off; this file
# is in the global package so that one config line can set all three (a command-line
# trainer.curriculum_updates=... still wins). The planner group does not apply to it.
defaults:
  - override /loss: ril

model:
  _target_: upn_trl.modules.ReactiveImitationPolicy
  latent_dim: 128
  hidden_dim: 128
  coord_channels: false
  pose_decoder: false           # a linear head f(o) -> the robot's pose, trained by loss.pose_weight (not in the paper)
  joint_velocities: true        # read the joint velocities with the pose (the paper's); false: the pose only (README: the reacher)

trainer:
  curriculum_updates: 0
