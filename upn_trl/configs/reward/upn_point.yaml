# A point robot UPN's latent distance as the ant's reward (the paper's point robot -> ant transfer):
# exp(-2.5 Huber(f(o_t), f(o_g))) (supplementary, "Exponential of distance metrics": sigma 2.5 for the
# ant). f is the encoder of the point UPN trained on 40 randomised limbed appearances
# (--config-name upn_point_limbs), so that it follows the robot's centre, not its shape; o_t shows
# the ant, o_g the point robot at the goal. checkpoint=outputs/upn_point-s0/checkpoints/best: the
# main job's UPN (one appearance) instead.
name: upn_point
transform:
  _target_: upn_trl.rewards.latent_reward_from_checkpoint
  checkpoint: outputs/upn_point_limbs-s0/checkpoints/best
  form: sigma2.5
  huber_delta: 0.85           # the planner's
  goal_feature_key: goal_feature
