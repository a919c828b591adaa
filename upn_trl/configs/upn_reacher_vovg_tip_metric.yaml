# python -m upn_trl.train --config-name upn_reacher_vovg_tip_metric
# upn_reacher_vovg_metric with the metric term on the end effector's positions instead of the
# arm's poses: the batch's pairwise latent distances kept proportional to how far apart the tip
# is, not the joints. From one goal image a 3-link arm reaches the goal point from many joint
# configurations; a latent that measures joint space pays for the goal's configuration only
# (README, "RL: the hard-reacher table").
defaults:
  - upn_reacher_vovg_metric
  - _self_
name: upn_reacher_vovg_tip_metric
loss:
  metric_reference: position  # pose: upn_reacher_vovg_metric
