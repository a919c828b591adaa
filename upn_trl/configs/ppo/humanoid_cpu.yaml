# PPO for the humanoid on a 2-core CPU (configs/ppo_humanoid.yaml): the pipeline, not the paper's result.
# The rest as configs/ppo/cpu.yaml says (whose each value is).
defaults:
  - cpu
  - _self_
num_envs: 16                  # 8 in each of the two collector processes
workers: 2
frames_per_batch: 8000        # 500 steps of every env an iteration (many short episodes: the humanoid falls)
total_frames: 2000000
minibatch_size: 800
gamma: 0.99975                # the paper's discount for the humanoid
schedule: linear              # PPO1's option: lr and the clip range fall linearly to 0
checkpoint_every: 10
