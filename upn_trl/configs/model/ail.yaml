# @package _global_
# The autoregressive imitation learner (supplementary, "Autoregressive Imitation Learner"): UPN's
# conv encoder and the joint state give the initial hidden state of a vanilla RNN (128) that emits
# one action per step; trained with UPN's horizon curriculum, executed like UPN by MPC (plan,
# execute the first action, re-plan). `model=ail` also selects its loss (the global package lets
# one config line do both, as for ril.yaml). image_size, joint_state_dim and action_dim come from
# the task; the planner group does not apply, apart from the plan length it shares with UPN.
defaults:
  - override /loss: ail

model:
  _target_: upn_trl.modules.AutoregressiveImitationPolicy
  planning_horizon: ${planner.planning_horizon}   # the plan length UPN's planner uses at test time
  latent_dim: 128
  hidden_dim: 128
  coord_channels: false
  pose_decoder: false           # a linear head f(o) -> the robot's pose, trained by loss.pose_weight (not in the paper)
  joint_velocities: true        # read the joint velocities with the pose (the paper's); false: the pose only (README: the reacher)
