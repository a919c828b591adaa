# @package _global_
# python -m upn_trl.experiments.data_efficiency --config-name experiments/data_efficiency_full_point_vovg_equal_time
#     --multirun hydra/launcher=joblib shard.count=2 shard.index=0,1      (then once without, to gather)
#
# The point VOVG full-budget grid (data_efficiency_full_point_vovg.yaml) at equal wall time instead
# of equal updates: UPN keeps its 12,000 updates, and RIL and AIL train for as long as UPN does, in
# the updates that time buys them at each method's cost per update, measured in that grid's
# 3,000-demo cells (README, "Imitation at the full budget"). A fixed count, not a time limit, so
# that a seed still gives the same numbers on another machine.
# Its UPN cells and its expert cell (the expert, greedy and random) are data_efficiency_full_point_vovg's
# (the same settings): copy that run's cells here and they are skipped, e.g. from the kept ones:
#     mkdir -p outputs/experiments/data_efficiency_full_point_vovg_equal_time/cells/point_vovg
#     cp -r report/cells/data_efficiency_full_point_vovg/point_vovg/{upn,expert.json} \
#         outputs/experiments/data_efficiency_full_point_vovg_equal_time/cells/point_vovg/
# and this grid's own finished cells, kept the same way:
#     cp -r report/cells/data_efficiency_full_point_vovg_equal_time/. outputs/experiments/data_efficiency_full_point_vovg_equal_time/cells/
defaults:
  - data_efficiency_full_point_vovg
  - _self_

name: data_efficiency_full_point_vovg_equal_time
method_train:
  ril:
    trainer:
      total_updates: 22100   # 12,000 UPN updates' time at an RIL update's cost (0.54 of UPN's)
  ail:
    trainer:
      total_updates: 22900   # the same at an AIL update's cost (0.52 of UPN's)
