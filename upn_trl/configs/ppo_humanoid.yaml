# python -m upn_trl.train_rl --config-name ppo_humanoid                          (spatial reward: the pipeline)
# python -m upn_trl.train_rl --config-name ppo_humanoid reward=upn_point_humanoid (the point UPN's reward + the upright bonus)
#
# The paper's point robot -> humanoid transfer (Sec. 5.4): Gymnasium's humanoid walks to varying
# goals in the point robot's fixed-obstacle arena, scaled up 15x (env=humanoid_point_arena), seen as
# the point robot at its centre of mass; the policy sees its joint state and the goal feature.
# Episodes end when it falls. CPU-sized: the pipeline on 2 cores, not the paper's result (the paper
# ran 1e9 steps); ppo_humanoid_paper.yaml has the paper's sizes.
defaults:
  - ppo_reacher_hard
  - override env: humanoid_point_arena
  - override reward: spatial_ant
  - override ppo: humanoid_cpu
  - _self_

name: ppo_humanoid
env:
  max_episode_steps: 1000       # the paper's 4000 at ppo_humanoid_paper; a quarter keeps an iteration short here
agent:
  normalize_observations: true  # PPO1's running mean / std: the humanoid's 47 joint numbers differ in scale
eval:
  episodes: 50
