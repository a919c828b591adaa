# Latent-distance reward on a trained UPN encoder: exp(-Huber(f(o_t), f(o_g))), the paper's form for
# the reacher (supplementary, "Exponential of distance metrics for rewards"). The encoder is trained
# on the reacher VOVG demonstrations and transferred to the hard layout.
name: upn
transform:
  _target_: upn_trl.rewards.latent_reward_from_checkpoint
  checkpoint: outputs/upn_reacher_vovg-s0/checkpoints/best
  form: sigma1                # or sigma2.5 / mixture (0.6 e^{-H} + 0.4 e^{-2.5 H}), or sigmas=[...] weights=[...]
  huber_delta: 0.85           # the planner's
  distance: huber             # huber: the planner's summed Huber (the paper's) | l2: ||f(o_t) - f(o_g)||_2, a cusp at the goal (huber_delta unused)
  distance_power: 1.0         # p of exp(-sigma d^p): 1 the paper's; 2 keeps the reward changing where the latent distance saturates, far from the goal
  goal_feature_key: goal_feature
  policy_goal: reward          # the goal the policy sees: the reward's f(o_g) (the paper's) | pose: the pose read out of f(o_g) (needs model.pose_decoder)
