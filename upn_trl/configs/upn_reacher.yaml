# python -m upn_trl.train --config-name upn_reacher     (3-link reacher, FOVG, CPU-sized)
defaults:
  - upn_point
  - override env: reacher3_fovg
  - _self_
name: upn_reacher
planner:
  planning_horizon: 24
