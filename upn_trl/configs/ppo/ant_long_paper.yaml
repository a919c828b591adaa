# The supplementary's "PPO hyperparameters used for long-horizon ant RL experiment": 65536 timesteps
# per actor batch, Adam 5e-5, 1e10 simulation steps, 3 epochs, GAE lambda 0.95, minibatch 1024; the
# discount is its environment table's (Ant (hard): 0.999875). Not in the table, and ours: 16 envs,
# no gradient clip (PPO1 has none), constant schedule. For GPUs / many cores.
defaults:
  - paper
  - _self_
frames_per_batch: 65536       # 16 envs x 4096 steps
total_frames: 10000000000
epochs: 3
minibatch_size: 1024
gamma: 0.999875
