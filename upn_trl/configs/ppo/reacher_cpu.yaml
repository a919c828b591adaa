# PPO for the 3-link reacher on a 2-core CPU (configs/ppo_reacher_hard.yaml: the hard-reacher table's
# cells; ppo_reacher.yaml: the sanity task). The rest as configs/ppo/cpu.yaml says (whose each value is).
defaults:
  - cpu
  - _self_
num_envs: 64                  # 32 in each of the two collector processes
workers: 2
frames_per_batch: 6400        # one 100-step episode of every env an iteration
total_frames: 2000000         # the issue's budget for a table cell (the paper's: 1e8)
minibatch_size: 640
schedule: linear              # PPO1's: lr and the clip range fall linearly to 0
lr: 1.0e-3                    # ours, above cpu.yaml's 3e-4 on the hard reacher (README, "Twenty minutes", has both)
checkpoint_every: 20
