# PPO for the pusher on a 2-core CPU (configs/ppo_push.yaml): a learning signal, not the paper's
# result (configs/ppo/paper.yaml: its table for the transfer experiments, pushing included).
# The rest as configs/ppo/cpu.yaml says (whose each value is).
defaults:
  - cpu
  - _self_
num_envs: 16                  # 8 in each of the two collector processes
workers: 2
frames_per_batch: 3200        # one 200-step episode of every env an iteration
total_frames: 1000000
minibatch_size: 640
gamma: 0.99                   # the paper's discount for pushing
schedule: linear              # PPO1's option: lr and the clip range fall linearly to 0
checkpoint_every: 10
