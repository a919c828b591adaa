# The UPN networks (supplementary, "UPN Architecture details"). image_size, joint_state_dim and
# action_dim are filled from the task by upn_trl.builders.build_planner.
_target_: upn_trl.modules.UPN
latent_dim: 128
action_embed_dim: 64
bias_transform_dim: 20
coord_channels: false         # CoordConv x/y channels for the encoder (not in the paper)
pose_decoder: false           # a linear head f(o) -> the robot's pose, trained by loss.pose_weight (not in the paper)
joint_velocities: true        # read the joint velocities with the pose (the paper's); false: the pose only (README: the reacher)
