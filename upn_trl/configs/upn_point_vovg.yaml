# The point robot with varying obstacle layouts (VOVG), CPU-sized like upn_point.
defaults:
  - upn_point
  - override env: point_vovg
  - _self_
name: upn_point_vovg
