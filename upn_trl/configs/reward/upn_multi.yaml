# The multi-robot UPN's shared encoder (python -m upn_trl.train --config-name upn_reacher_multi,
# trained on the 3- and 4-link reachers): exp(-Huber(f(o_t), f(o_g))), the paper's form for the
# 5-link transfer. The policy sees f(o_g).
name: upn_multi
transform:
  _target_: upn_trl.rewards.latent_reward_from_checkpoint
  checkpoint: outputs/upn_reacher_multi-s0/checkpoints/best
  form: sigma1
  huber_delta: 0.85           # the planner's
  goal_feature_key: goal_feature
