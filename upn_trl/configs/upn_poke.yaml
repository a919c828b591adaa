# python -m upn_trl.train --config-name upn_poke     (the pusher's random pokes, perspective camera)
#
# The paper's poking UPN (Sec. 5.5: 20,000 pokes, planning horizon 100) at CPU size: the main job's
# recipe (upn_point.yaml, trainer=cpu) on the poking task, whose encoder then rewards pushing
# (python -m upn_trl.train_rl --config-name ppo_push reward=upn_poke). The sampler renders every
# stored frame once at the start (MuJoCo's renderer; data/sampler.py, prerender).
defaults:
  - upn_point
  - override env: poke
  - _self_
name: upn_poke
planner:
  planning_horizon: 20        # a third of a poke; the paper plans over whole 100-step pokes
data:
  num_demos: 1000             # each a 60-step poke: 61,000 frames to render at the start
  num_val_demos: 100
model:
  joint_velocities: false     # the pose only, as the reacher's recipe: a damped arm's velocity shows its next action (README)
trainer:
  total_updates: 4000
eval:
  episodes: 100               # drawing a test task runs its poke (about 0.3 s)
