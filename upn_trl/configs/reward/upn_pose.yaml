# The reacher UPN's pose read-out as a reward: exp(-sigma * Huber(p(f(o_t)), p(f(o_g)))), where p is
# the linear pose head the reacher's recipe trains beside the latent (model.pose_decoder: true). Not
# the paper's reward (that is reward=upn, the latent itself): f's latent distance is flat for arm
# poses far from the goal's (README, "RL"), the read-out's is smooth in joint space everywhere. The
# policy is conditioned on the goal pose read out of f(o_g) ((cos q, sin q): 6 numbers), also from pixels alone.
name: upn_pose
transform:
  _target_: upn_trl.rewards.latent_reward_from_checkpoint
  checkpoint: outputs/upn_reacher_vovg-s0/checkpoints/best
  readout: pose               # the pose read-out after f (latent: f itself, reward=upn)
  form: sigma1                # exp(-H), H summed over the read-out's (cos q, sin q)
  huber_delta: 0.85           # the planner's
  goal_feature_key: goal_feature
