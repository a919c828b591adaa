# @package _global_
# The UPN (model/upn.yaml) with a linear read-out of the robot's pose and the two auxiliary terms
# that train it, and the executed action weighted up: the reacher's recipe at CPU budgets (README,
# "The reacher"; none of it is in the paper). In the global package, like ril.yaml, so that
# `model=ril|ail|vae` on a config that selects it swaps all of it out for that model's own recipe.
defaults:
  - upn@model
  - _self_

model:
  pose_decoder: true            # a linear read-out of the pose from the latents, for the two terms below

loss:
  pose_weight: 1.0              # read the pose back from f(o_t) and f(o_g)
  rollout_pose_weight: 1.0      # read the expert's next poses back from the dynamics' rollout under the expert's actions
  first_action_weight: 50.0     # the executed action dominates the imitation mean (later plan steps count 1/50 each)
