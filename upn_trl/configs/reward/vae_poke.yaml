# Pushing rewarded by a VAE trained on the same pokes (python -m upn_trl.train --config-name upn_poke model=vae):
# the paper's mixture 0.6 e^{-H} + 0.4 e^{-2.5 H} (supplementary, its pushing row). The policy sees
# the current image through the same frozen encoder, f(o_t), and not f(o_g) (the goal is fixed).
name: vae_poke
transform:
  _target_: upn_trl.rewards.latent_reward_from_checkpoint
  checkpoint: outputs/vae_poke-s0/checkpoints/best
  form: mixture
  huber_delta: 0.85           # the planner's
  goal_feature_key: goal_feature
  observation_feature_key: observation_feature
policy_observation_keys: [joint_state, observation_feature]
