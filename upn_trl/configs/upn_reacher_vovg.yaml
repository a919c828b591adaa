# python -m upn_trl.train --config-name upn_reacher_vovg     (3-link reacher, obstacle layouts vary)
# The reacher's recipe (upn_reacher.yaml) on layouts that vary: sized to the issue's 45 minutes on a
# 2-core CPU, collection included (each layout's C-space is planned anew, in two worker processes).
defaults:
  - upn_reacher
  - override env: reacher3_vovg
  - _self_
name: upn_reacher_vovg
data:
  num_demos: 10000            # 10,000 layouts (the paper's VOVG datasets: 20,000 and more)
trainer:
  total_updates: 18000        # the validation loss still falls slowly at the end
