# The spatial baseline: exp(-sigma * distance to the goal), the goal's coordinates given to the
# policy; not obstacle-aware. sigma is not in the paper: 5 per metre spreads the reward over the
# reacher's 0.84 m workspace (exp(-5 * 0.4) = 0.14).
name: spatial
transform:
  _target_: upn_trl.rewards.SpatialDistanceReward
  sigma: 5.0
  form: exp
  goal_feature_key: goal_feature
