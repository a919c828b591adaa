# The pusher's privileged baseline: Gymnasium Pusher-v5's hand-shaped reward (-|object - goal|
# - 0.5 |object - fingertip| - 0.1 |torque|^2), the one the paper compares UPN-RL with. Its policy
# knows the positions, as the paper's does ("assuming the object and goal positions are known"):
# Pusher-v5's observation less the goal, which is fixed.
name: shaped
transform:
  _target_: upn_trl.rewards.ShapedPushReward
  dist_weight: 1.0
  near_weight: 0.5
  control_weight: 0.1
  action_scale: 2.0           # the push env's action in [-1, 1] is Pusher-v5's torque in [-2, 2], halved
policy_observation_keys: [joint_state, fingertip_position, object_position]
