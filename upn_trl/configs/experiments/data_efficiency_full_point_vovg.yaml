# @package _global_
# python -m upn_trl.experiments.data_efficiency --config-name experiments/data_efficiency_full_point_vovg
#     --multirun hydra/launcher=joblib shard.count=2 shard.index=0,1      (then once without, to gather)
#
# data_efficiency_full's grid on point VOVG: every method at upn_point_vovg's 12,000 updates, two
# training seeds, in its own folder, so that data_efficiency_full's point FOVG cells and report
# section stand as they are. A UPN cell costs about twice a RIL or AIL cell (README, "Imitation at
# the full budget": the measured cell times).
# The grid outlasts a 2-core session: finished cells are kept in git under report/cells/${name}/
# (their keys hold settings only), and copied back before a rerun, which then skips them:
#     mkdir -p outputs/experiments/data_efficiency_full_point_vovg/cells
#     cp -r report/cells/data_efficiency_full_point_vovg/. outputs/experiments/data_efficiency_full_point_vovg/cells/
defaults:
  - data_efficiency_full
  - _self_

name: data_efficiency_full_point_vovg
tasks: [point_vovg]
