# The paper's full sizes (supplementary tables): 84x84, 40 planning updates, horizon 100,
# batch 128, Adam 3e-4, 1e6 updates, 20000 demos. For GPUs.
defaults:
  - upn_reacher
  - override trainer: paper
  - override model: upn_paper   # the paper's UPN: no pose read-outs, the uniform imitation mean
  - _self_
name: upn_reacher_paper
env:
  image_size: 84
model:
  joint_velocities: true      # the paper's embodiment: joint angles and velocities
planner:
  planning_horizon: 100
  optim_steps: 40
  init_scale: 1.0             # the paper's U(-1, 1) initial plan (the CPU configs start from zeros)
data:
  num_demos: 20000
  num_val_demos: 1000
eval:
  plan_steps: 40
