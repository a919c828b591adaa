# @package _global_
# The paper's sizes, for GPUs: its training configs (84x84, 40 planning steps, horizons 50 / 100,
# batch 128, 1e6 updates) on all four tasks, up to its dataset sizes (supplementary, "Hyperparameters
# for Imitation Learning Tasks": point FOVG 10k, point VOVG 20k, reacher FOVG 20k, reacher VOVG 40k
# demos), 3 seeds. The figure's x axis is not given in the text: the sizes below halve down from
# each maximum.
defaults:
  - data_efficiency
  - _self_

name: data_efficiency_paper
tasks: [point_fovg, point_vovg, reacher3_fovg, reacher3_vovg]
num_demos:
  point_fovg: [1250, 2500, 5000, 10000]
  point_vovg: [2500, 5000, 10000, 20000]
  reacher3_fovg: [2500, 5000, 10000, 20000]
  reacher3_vovg: [5000, 10000, 20000, 40000]
seeds: [0, 1, 2]
episodes: 200
num_threads: 8
train_configs:
  point_fovg: upn_point_paper
  point_vovg: upn_point_vovg_paper
  reacher3_fovg: upn_reacher_paper
  reacher3_vovg: upn_reacher_vovg_paper
train:                   # the paper's outer loop (replacing the CPU-sized values of data_efficiency.yaml)
  trainer:
    total_updates: 1000000
    val_every: 10000
  data:
    num_val_demos: 1000
  eval:
    gif_episodes: 0
method_train:            # the paper's curriculum (configs/trainer/paper.yaml) for UPN and AIL
  upn:
    trainer:
      curriculum_updates: 300000
  ail:
    trainer:
      curriculum_updates: 300000
