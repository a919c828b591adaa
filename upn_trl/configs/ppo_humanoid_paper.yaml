# python -m upn_trl.train_rl --config-name ppo_humanoid_paper reward=upn_point_humanoid   (the paper's sizes: for GPUs / many cores)
# The supplementary's humanoid PPO table (configs/ppo/humanoid_paper.yaml), horizon 4000, discount
# 0.99975, the point UPN's mixture reward with the decaying upright bonus (reward/upn_point_humanoid.yaml).
defaults:
  - ppo_humanoid
  - override ppo: humanoid_paper
  - override reward: upn_point_humanoid
  - _self_

name: ppo_humanoid_paper
env:
  max_episode_steps: 4000       # the paper's horizon for the humanoid
reward:
  curriculum:
    decay_frames: 100000000     # a tenth of the paper's 1e9 steps (ours: the paper gives no schedule)
