# The paper's full sizes (supplementary tables): 84x84, 40 planning updates, horizon 100,
# batch 128, Adam 3e-4, 1e6 updates, 40000 demos. For GPUs. (upn_reacher_paper on the VOVG task:
# upn_reacher_vovg's CPU-sized update count stays out.)
defaults:
  - upn_reacher_paper
  - override env: reacher3_vovg
  - _self_
name: upn_reacher_vovg_paper
data:
  num_demos: 40000
  num_val_demos: 1000
