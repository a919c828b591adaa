# @package _global_
# python -m upn_trl.experiments.transfer_rl --config-name experiments/transfer_reacher5   (3 + 4 links -> 5 links)
#
# The paper's "Transfer Across Robots" (Sec. 5.2): PPO on the 5-link reacher (ppo_reacher5: horizon
# 250, discount 0.995), rewarded by e^{-Huber} of the encoder a multi-robot model shares across the
# 3- and 4-link reachers: the UPN's (the claim), the multi-head RIL's and AIL's and the VAE's
# (each trained on both robots by upn_reacher_multi), beside the privileged spatial reward. The
# paper: UPN-RL beats the other feature spaces and the spatial reward. One cell per (row, training
# seed), resumable; a row whose encoder is missing is named with the command that makes it.
# Finished cells are kept in report/cells/transfer_reacher5/ (README, "Transfer across robots" says
# which); copied in, they are gathered without rerunning, their encoders present or not:
#     mkdir -p outputs/experiments/transfer_reacher5/cells
#     cp report/cells/transfer_reacher5/*.json outputs/experiments/transfer_reacher5/cells/
defaults:
  - /transfer_rl_schema      # the typed config (upn_trl/config_checks/experiment_schemas.py): keys, types, ranges
  - _self_

name: transfer_reacher5
out_dir: outputs/experiments/${name}    # runs/<row>-s<seed>/ (train_rl's folders), cells/, results.json, transfer_rl.png
train_config: ppo_reacher5
rows:
  upn_multi: [reward=upn_multi]   # the multi-robot UPN's shared encoder
  ril_multi: [reward=upn_multi, reward.name=ril_multi, reward.transform.checkpoint=outputs/upn_reacher_multi_ril-s0/checkpoints/best]
  ail_multi: [reward=upn_multi, reward.name=ail_multi, reward.transform.checkpoint=outputs/upn_reacher_multi_ail-s0/checkpoints/best]
  vae_multi: [reward=upn_multi, reward.name=vae_multi, reward.transform.checkpoint=outputs/upn_reacher_multi_vae-s0/checkpoints/best]
  spatial: [reward=spatial]       # exp(-sigma d) of the true end-effector distance (privileged)
overrides:                        # every cell's budget
  - ppo.total_frames=3000000      # ppo_reacher5's own: 188 iterations of 64 x 250 steps
seeds: [0, 1, 2]
encoders:
  upn_multi: python -m upn_trl.train --config-name upn_reacher_multi
  ril_multi: python -m upn_trl.train --config-name upn_reacher_multi model=ril name=upn_reacher_multi_ril
  ail_multi: python -m upn_trl.train --config-name upn_reacher_multi model=ail name=upn_reacher_multi_ail
  vae_multi: python -m upn_trl.train --config-name upn_reacher_multi model=vae name=upn_reacher_multi_vae
claim_row: upn_multi
compare_rows: [ril_multi, ail_multi, vae_multi, spatial]   # the paper: UPN-RL beats each, spatial (not obstacle-aware) included
num_threads: 1
shard:                            # --multirun shard.count=N shard.index=0,...,N-1; then once more without, to gather
  index: 0
  count: 1

hydra:
  run:
    dir: ${upn.run_dir:${out_dir}}
  sweep:
    dir: ${upn.run_dir:${out_dir}}/sweeps
    subdir: shard-${shard.index}-of-${shard.count}
  output_subdir: .hydra
  job:
    chdir: false
