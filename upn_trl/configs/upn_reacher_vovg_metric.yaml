# python -m upn_trl.train --config-name upn_reacher_vovg_metric     (the encoder of ppo_reacher_upn's reward)
# The reacher VOVG recipe plus the metric term: pairwise latent distances of the batch's frames kept
# proportional to their poses' distances, so the latent distance stays graded far from the goal,
# where a latent reward needs it. It plans as the recipe does (README, "What bound the latent reward").
defaults:
  - upn_reacher_vovg
  - _self_
name: upn_reacher_vovg_metric
loss:
  metric_weight: 1.0          # 0: the recipe (and the paper)
