# @package _global_
# python -m upn_trl.experiments.transfer_rl --config-name experiments/transfer_push   (poking -> pushing)
#
# The paper's "3D 7-DoF control from a non-orthographic view" (Sec. 5.5): PPO pushes the object to
# the fixed goal (ppo_push), rewarded by the poke UPN's latent distance, beside a VAE's on the same
# pokes and Gymnasium's hand-shaped reward with the positions known. The paper: UPN-RL approaches
# the shaped reward's success. One cell per (row, training seed), resumable, as transfer_ant.yaml.
defaults:
  - /transfer_rl_schema      # the typed config (upn_trl/config_checks/experiment_schemas.py): keys, types, ranges
  - _self_

name: transfer_push
out_dir: outputs/experiments/${name}    # runs/<row>-s<seed>/ (train_rl's folders), cells/, results.json, transfer_rl.png
train_config: ppo_push
rows:
  upn_poke: [reward=upn_poke]  # the paper's: 0.6 e^{-H} + 0.4 e^{-2.5 H} of the poke UPN's f
  vae_poke: [reward=vae_poke]  # the same on a VAE trained on the same pokes
  shaped: [reward=shaped]      # Gymnasium Pusher-v5's shaped reward, positions known (privileged)
overrides:                     # every cell's budget
  - ppo.total_frames=300000
seeds: [0, 1, 2]
encoders:
  upn_poke: python -m upn_trl.train --config-name upn_poke
  vae_poke: python -m upn_trl.train --config-name upn_poke model=vae name=vae_poke
claim_row: upn_poke
compare_rows: [vae_poke]
reference_row: shaped         # the privileged reward the paper's UPN-RL "approaches"
num_threads: 1
shard:                         # --multirun shard.count=N shard.index=0,...,N-1; then once more without, to gather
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
