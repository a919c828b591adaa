# The paper's full sizes (supplementary tables): 84x84, 40 planning updates, horizon 50,
# batch 128, Adam 3e-4, 1e6 updates, 20000 demos. For GPUs. (upn_point_paper on the VOVG task:
# upn_point_vovg's CPU-sized update count stays out.)
defaults:
  - upn_point_paper
  - override env: point_vovg
  - _self_
name: upn_point_vovg_paper
data:
  num_demos: 20000
  num_val_demos: 1000
