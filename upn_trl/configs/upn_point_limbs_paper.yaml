# The paper's point robot UPN for the ant transfer at the paper's sizes (upn_point_paper's), on its
# 40k trajectories of 40 limbed appearances ("Point Robot to Ant Transfer"). For GPUs.
defaults:
  - upn_point_paper
  - override env: point_fovg_limbs
  - _self_
name: upn_point_limbs_paper
data:
  num_demos: 40000
