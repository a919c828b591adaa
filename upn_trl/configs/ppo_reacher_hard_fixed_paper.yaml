# python -m upn_trl.train_rl --config-name ppo_reacher_hard_fixed_paper  (the paper's PPO sizes: for GPUs / many cores)
defaults:
  - ppo_reacher_hard_fixed
  - override ppo: paper
  - _self_
name: ppo_reacher_hard_fixed_paper
agent:
  normalize_observations: false # the supplementary's PPO table says nothing of it; the CPU cells take PPO1's normalisation
