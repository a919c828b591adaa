# python -m upn_trl.train_rl --config-name ppo_ant                      (spatial reward: the pipeline)
# python -m upn_trl.train_rl --config-name ppo_ant reward=upn_point     (a point UPN's latent distance)
#
# The paper's point robot -> ant transfer (Sec. 5.3): Gymnasium's ant walks to varying goals in the
# point robot's fixed-obstacle arena, scaled up 15x (env=ant_point_arena); the policy sees the ant's
# joint state and the goal feature. Episodes end when the ant falls. CPU-sized: a learning signal
# on 2 cores, not the paper's result; ppo_ant_paper.yaml has the paper's sizes.
defaults:
  - ppo_reacher_hard
  - override env: ant_point_arena
  - override reward: spatial_ant
  - override ppo: ant_cpu
  - _self_
name: ppo_ant
env:
  max_episode_steps: 500        # the paper's 1500 at ppo_ant_paper; a third keeps an iteration short here
agent:
  normalize_observations: true  # PPO1's running mean / std: the ant's 29 joint numbers differ in scale
eval:
  episodes: 50
