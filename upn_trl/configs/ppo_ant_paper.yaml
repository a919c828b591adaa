# python -m upn_trl.train_rl --config-name ppo_ant_paper reward=upn_point   (the paper's sizes: for GPUs / many cores)
# The supplementary's PPO table for "2D point robot to ant transfer (shorter horizons)" (configs/ppo/paper.yaml),
# horizon 1500, discount 0.999, the point UPN's reward exp(-2.5 Huber) (reward/upn_point.yaml: sigma2.5).
defaults:
  - ppo_ant
  - override ppo: paper
  - _self_
name: ppo_ant_paper
env:
  max_episode_steps: 1500       # the paper's horizon for the ant
ppo:
  gamma: 0.999                  # the paper's discount for the ant
