defaults:
  - upn_reacher
  - override env: reacher3_vovg
  - _self_
name: upn_reacher_vovg
