# @package _global_
# python -m upn_trl.experiments.transfer_rl --config-name experiments/transfer_push_long
#
# transfer_push.yaml at five times its PPO budget, where PPO on the privileged shaped reward starts
# to push the object (README, "3D control": the measured rows and wall times), so that the UPN and
# VAE rewards can be compared with a reference that learns. The same rows, encoders and seeds.
# The report's cells (seeds 0-2) are kept in report/cells/transfer_push_long/; copied in, they
# rebuild the results without rerunning, encoders or not:
#     mkdir -p outputs/experiments/transfer_push_long/cells
#     cp report/cells/transfer_push_long/*.json outputs/experiments/transfer_push_long/cells/
defaults:
  - transfer_push
  - _self_

name: transfer_push_long
overrides:                     # every cell's budget: PPO env steps
  - ppo.total_frames=1500000
