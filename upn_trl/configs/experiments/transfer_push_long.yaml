# @package _global_
# python -m upn_trl.experiments.transfer_rl --config-name experiments/transfer_push_long
#
# transfer_push.yaml at five times its PPO budget: 1,500,000 env steps a cell, where PPO on the
# privileged shaped reward starts to push (20% of the test tasks at 1.5M, 0% at 300,000; README,
# "3D control"), so that the UPN and VAE rewards can be compared with it. The same rows, encoders
# and seeds; each latent cell takes about 40 minutes on a 2-core CPU (MuJoCo renders every step).
defaults:
  - transfer_push
  - _self_

name: transfer_push_long
overrides:                     # every cell's budget
  - ppo.total_frames=1500000
