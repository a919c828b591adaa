# python -m upn_trl.train_rl --config-name ppo_reacher_hard_paper  (the paper's PPO sizes: for GPUs / many cores)
defaults:
  - ppo_reacher_hard
  - override ppo: paper
  - _self_
name: ppo_reacher_hard_paper
