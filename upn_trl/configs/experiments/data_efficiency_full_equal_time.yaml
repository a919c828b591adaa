# @package _global_
# python -m upn_trl.experiments.data_efficiency --config-name experiments/data_efficiency_full_equal_time
#     --multirun hydra/launcher=joblib shard.count=2 shard.index=0,1      (then once without, to gather)
#
# The full-budget grid (data_efficiency_full.yaml) at equal wall time instead of equal updates:
# UPN keeps data_efficiency_full's 9,000 updates, and RIL and AIL train for as long as UPN does, in the
# updates that time buys them. Measured in data_efficiency_full's 3,000-demo cells (two cells side
# by side, one thread each, nothing else running): UPN 1,665 s for 9,000 updates, RIL 795-804 s, so
# an RIL update costs 0.48 of a UPN update and 9,000 UPN updates' time is 18,700 RIL updates. AIL's
# took 922 s for its 9,000 there (1.16x RIL's), so 9,000 UPN updates' time is 16,250 AIL updates.
# A fixed count, not a time limit, so that a seed still gives the same numbers on another machine.
# Its UPN cells are data_efficiency_full's (the same settings): copy that run's cells/<task>/upn/
# here and they are skipped.
defaults:
  - data_efficiency_full
  - _self_

name: data_efficiency_full_equal_time
method_train:
  ril:
    trainer:
      total_updates: 18700   # 9,000 x 1,665 / 800 s
  ail:
    trainer:
      total_updates: 16250   # 9,000 x 1,665 / 922 s
