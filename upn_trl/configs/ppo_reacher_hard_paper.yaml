# python -m upn_trl.train_rl --config-name ppo_reacher_hard_paper  (the paper's PPO sizes: for GPUs / many cores)
defaults:
  - ppo_reacher_hard
  - override ppo: paper
  - _self_
name: ppo_reacher_hard_paper
agent:
  normalize_observations: false # the supplementary's PPO table says nothing of it; the CPU cells take PPO1's normalisation
