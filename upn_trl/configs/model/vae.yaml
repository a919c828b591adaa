# @package _global_
# A VAE on the demonstration images (supplementary, "VAE Architecture Details"): UPN's conv encoder,
# a 128-d Gaussian posterior, a deconvolutional decoder with a sigmoid output. A feature space for
# the RL comparisons (its posterior mean, upn_trl.checkpoint.load_encoder); it has no policy, so
# upn_trl.train skips the MPC evaluation for it. `model=vae` also selects its loss (the global
# package lets one config line do both, as for ril.yaml).
defaults:
  - override /loss: vae

model:
  _target_: upn_trl.modules.VAE
  latent_dim: 128
  coord_channels: false
