# python -m upn_trl.train_rl --config-name ppo_ant_long_paper   (the paper's sizes: for GPUs / many cores)
# The long-horizon ant at the paper's horizon (8000) and its second PPO table (configs/ppo/ant_long_paper.yaml).
defaults:
  - ppo_ant_long
  - override ppo: ant_long_paper
  - _self_
name: ppo_ant_long_paper
env:
  max_episode_steps: 8000       # the paper's horizon for the long-horizon ant ("Ant (hard)")
