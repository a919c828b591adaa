# python -m upn_trl.train --config-name upn_reacher     (3-link reacher, FOVG, CPU-sized)
#
# The main job's recipe (upn_point.yaml, trainer=cpu) plus the departures the reacher needs at CPU
# budgets (README, "The reacher"); the paper's settings are in upn_reacher_paper.yaml.
defaults:
  - upn_point
  - override env: reacher3_fovg
  - override trainer: cpu_reacher    # trainer=cpu with the reacher's update budget
  - override model: upn_pose_aux     # the pose read-outs and the first-action weight; model=ril|ail|vae swap it out
  - _self_
name: upn_reacher
planner:
  planning_horizon: 24
data:
  num_demos: 10000            # collected in about 2 minutes by two worker processes; with 3,000 the validation loss flattened after 8,000 updates
model:
  joint_velocities: false     # every model reads the arm's pose, not its joint velocities: with them, imitation continues the arm's motion instead of reading the goal
