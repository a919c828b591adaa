# python -m upn_trl.train_rl --config-name ppo_ant_long        (the limbed point UPN's reward)
#
# The paper's long-horizon ant (Sec. 5.3, "Using UPN rewards for long horizon tasks"): a goal 10.5 to
# 15.5 m away, always behind an obstacle (task ant_long), rewarded by the point UPN's latent distance
# in the paper's form for it, 0.6 exp(-H) + 0.4 exp(-2.5 H). CPU-sized: the pipeline and what 2 cores
# reach, with a quarter of the paper's horizon; ppo_ant_long_paper.yaml has the paper's sizes.
defaults:
  - ppo_ant
  - override reward: upn_point
  - override ppo: ant_long_cpu
  - _self_
name: ppo_ant_long
env:
  task: ant_long
  max_episode_steps: 2000       # the paper's 8000 at ppo_ant_long_paper
reward:
  transform:
    form: mixture               # 0.6 exp(-H) + 0.4 exp(-2.5 H), the paper's for the long-horizon ant
eval:
  episodes: 16
