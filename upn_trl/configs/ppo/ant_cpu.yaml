# PPO for the ant on a 2-core CPU (configs/ppo_ant.yaml): a learning signal, not the paper's result.
# The rest as configs/ppo/cpu.yaml says (whose each value is).
defaults:
  - cpu
  - _self_
num_envs: 16                  # 8 in each of the two collector processes
workers: 2
frames_per_batch: 8000        # one 500-step episode of every env an iteration (more, shorter ones where ants fall)
total_frames: 2000000
minibatch_size: 800
gamma: 0.999                  # the paper's discount for the ant (Appendix, "Point Robot to Ant Transfer")
schedule: linear              # PPO1's option: lr and the clip range fall linearly to 0
checkpoint_every: 10
