# The paper's full sizes (supplementary tables): 84x84, 40 planning updates, horizon 50,
# batch 128, Adam 3e-4, 1e6 updates, 10000 demos. For GPUs.
defaults:
  - upn_point
  - override trainer: paper
  - override model: upn_paper   # the paper's uniform imitation mean
  - _self_
name: upn_point_paper
env:
  image_size: 84
planner:
  planning_horizon: 50
  optim_steps: 40
  init_scale: 1.0             # the paper's U(-1, 1) initial plan (the CPU configs start from zeros)
data:
  num_demos: 10000
  num_val_demos: 1000
eval:
  plan_steps: 40
