# The env's own reward, -distance to the goal, with the goal's coordinates given to the policy.
name: env
transform:
  _target_: upn_trl.rewards.SpatialDistanceReward
  form: negative_distance
  goal_feature_key: goal_feature
