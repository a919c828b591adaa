# @package _global_
# python -m upn_trl.experiments.transfer_rl --config-name experiments/transfer_humanoid   (point robot -> humanoid)
#
# The paper's point robot -> humanoid transfer (Sec. 5.4): PPO on Gymnasium's humanoid in the point
# robot's arena (ppo_humanoid), rewarded by the main job's point UPN reading the point robot drawn at
# the humanoid's centre of mass, plus the decaying upright bonus (after Bansal et al. 2017). The
# paper shows the humanoid walking around the obstacles to the goal (1e9 PPO steps; no number, no
# other reward compared). At a CPU budget it cannot walk to goals; the cells measure what it reaches
# instead: how long it stays up, and whether its centre of mass drifts toward the goal. One cell per
# (row, training seed), resumable, as transfer_ant.yaml.
defaults:
  - /transfer_rl_schema      # the typed config (upn_trl/config_checks/experiment_schemas.py): keys, types, ranges
  - _self_

name: transfer_humanoid
out_dir: outputs/experiments/${name}    # runs/<row>-s<seed>/ (train_rl's folders), cells/, results.json, transfer_rl.png
train_config: ppo_humanoid
rows:
  upn_point_humanoid: [reward=upn_point_humanoid]   # the paper's: 0.6 e^{-H} + 0.4 e^{-2.5 H} + the upright bonus
  upn_point_humanoid_fitted:                        # the same latent, sigmas fitted to its scale (a start is about 25 away in it, where e^{-H} is 0)
    - reward=upn_point_humanoid
    - reward.transform.form=null
    - +reward.transform.sigmas=[0.12,0.3]           # the paper's 1 and 2.5, scaled so that a start reads about e^-3
    - +reward.transform.weights=[0.6,0.4]
  spatial_humanoid: [reward=spatial_humanoid]       # exp(-0.5 d) of the centre of mass's true distance (privileged) + the same bonus
overrides:                   # every cell's budget
  - ppo.total_frames=1000000 # the upright bonus's decay; ppo_humanoid's own is 2M
seeds: [0, 1, 2]
encoders:                    # row -> the command that makes its encoder checkpoint: the main job at the 9,000 updates seed 0's cells read (it trains 7,500 now)
  upn_point_humanoid: python -m upn_trl.train trainer.total_updates=9000
  upn_point_humanoid_fitted: python -m upn_trl.train trainer.total_updates=9000
claim_row: upn_point_humanoid
compare_rows: []             # the paper compares no other reward on the humanoid
reference_row: spatial_humanoid   # the privileged reward: what this budget lets PPO reach at all
num_threads: 1
shard:                       # --multirun shard.count=N shard.index=0,...,N-1; then once more without, to gather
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
