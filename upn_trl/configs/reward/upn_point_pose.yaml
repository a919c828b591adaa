# The limbed point UPN's centre read-out as the ant's reward: exp(-7.5 Huber(p(f(o_t)), p(f(o_g)))),
# p the linear pose head upn_point_limbs trains beside the latent (model.pose_decoder: true), in the
# point robot's metres. Not the paper's reward (reward=upn_point is): reward=upn_pose's counterpart
# for the ant. sigma 7.5 per point metre is spatial_ant's 0.5 per ant metre (ARENA_SCALE 15), so
# that the two compare. The policy is conditioned on the goal's read-out (2 numbers), from pixels.
name: upn_point_pose
transform:
  _target_: upn_trl.rewards.latent_reward_from_checkpoint
  checkpoint: outputs/upn_point_limbs-s0/checkpoints/best
  readout: pose               # the centre read-out after f (latent: f itself, reward=upn_point)
  form: null
  sigmas: [7.5]
  huber_delta: 0.85           # the planner's
  goal_feature_key: goal_feature
