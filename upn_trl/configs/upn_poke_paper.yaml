# python -m upn_trl.train --config-name upn_poke_paper     (the paper's sizes: for GPUs / many cores)
# The paper's poking UPN (Sec. 5.5, supplementary tables): 20,000 pokes, planning horizon 100 (its
# "Planning Horizon (3D Poking)"), 40 planning updates, 84x84, batch 128, 1e6 updates. Its encoder
# rewards pushing at 84 px: env.image_size=84 for ppo_push(_paper).
defaults:
  - upn_point_paper
  - override env: poke_paper
  - _self_
name: upn_poke_paper
planner:
  planning_horizon: 100
data:
  num_demos: 20000
  num_val_demos: 1000
