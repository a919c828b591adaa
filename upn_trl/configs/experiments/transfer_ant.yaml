# @package _global_
# python -m upn_trl.experiments.transfer_rl                     (this config: point robot -> ant)
# python -m upn_trl.experiments.transfer_rl seeds=[0] 'rows={spatial_ant: [reward=spatial_ant]}'   (one row, one seed)
#
# The paper's point robot -> ant transfer (Sec. 5.3): PPO on the ant (ppo_ant), rewarded by the
# limbed point robot UPN's latent distance, beside the other rewards. One cell per (row, training
# seed), each a train_rl run that resumes where it stopped; rerun to resume or extend.
defaults:
  - /transfer_rl_schema      # the typed config (upn_trl/config_checks/experiment_schemas.py): keys, types, ranges
  - _self_

name: transfer_ant
out_dir: outputs/experiments/${name}    # runs/<row>-s<seed>/ (train_rl's folders), cells/, results.json, transfer_rl.png
train_config: ppo_ant        # the train_rl config every cell starts from
rows:                        # row -> train_rl overrides: the reward it trains on
  upn_point: [reward=upn_point]                  # the paper's: exp(-2.5 Huber(f(o_t), f(o_g)))
  upn_point_fitted:                              # the same latent, sigma fitted to its scale: the ant's start is 15-25 away in it, where e^{-2.5 H} is 0
    - reward=upn_point
    - reward.transform.form=null
    - +reward.transform.sigmas=[0.12]           # e^{-3} at a latent distance of 25
  upn_point_pose: [reward=upn_point_pose]        # the same encoder's centre read-out (not the paper's)
  ril_point: [reward=upn_point, reward.name=ril_point, reward.transform.checkpoint=outputs/upn_point_limbs_ril-s0/checkpoints/best]   # the paper's other feature spaces: RIL's, AIL's and the VAE's encoders, each trained on the same limbed demos, in the same reward form
  ail_point: [reward=upn_point, reward.name=ail_point, reward.transform.checkpoint=outputs/upn_point_limbs_ail-s0/checkpoints/best]
  vae_point: [reward=upn_point, reward.name=vae_point, reward.transform.checkpoint=outputs/upn_point_limbs_vae-s0/checkpoints/best]
  spatial_ant: [reward=spatial_ant]              # the ant's true distance to the goal (privileged)
overrides:                   # every cell's budget
  - ppo.total_frames=600000
seeds: [0, 1, 2]             # training seeds (the paper's 3); each is evaluated on its own test tasks
encoders:                    # row -> the command that makes its encoder checkpoint
  upn_point: python -m upn_trl.train --config-name upn_point_limbs
  upn_point_fitted: python -m upn_trl.train --config-name upn_point_limbs
  upn_point_pose: python -m upn_trl.train --config-name upn_point_limbs
  ril_point: python -m upn_trl.train --config-name upn_point_limbs model=ril name=upn_point_limbs_ril
  ail_point: python -m upn_trl.train --config-name upn_point_limbs model=ail name=upn_point_limbs_ail
  vae_point: python -m upn_trl.train --config-name upn_point_limbs model=vae model.pose_decoder=false loss.pose_weight=0 name=upn_point_limbs_vae   # the VAE has no pose read-out
claim_row: upn_point         # the row the paper's claims are about
compare_rows: [ril_point, ail_point, vae_point, spatial_ant]   # the rewards the claim row should beat (the paper: RIL's, AIL's, the VAE's, and the spatial distance, which "also performs poorly")
num_threads: 1               # torch threads of this process (each PPO run sets its own: ppo.num_threads)
shard:                       # this run's share of the cells (--multirun shard.count=N shard.index=0,...,N-1; then once more without, to gather)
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
