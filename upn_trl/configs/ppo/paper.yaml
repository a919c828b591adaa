# The paper's PPO (supplementary, Table "PPO hyperparameters used for simpler RL experiments"):
# 4096 timesteps per actor batch, Adam 5e-5, 1e8 simulation steps, 1 epoch, GAE lambda 0.95,
# minibatch 256. The discount for the 3-link reacher is not given (5-link reacher: 0.995 at
# horizon 250); 0.99 at our horizon of 100. For GPUs / many cores.
num_envs: 16
frames_per_batch: 4096        # 16 envs x 256 steps
total_frames: 100000000
epochs: 1
minibatch_size: 256
lr: 5.0e-5
max_grad_norm: null
gamma: 0.99
gae_lambda: 0.95
checkpoint_every: 20
num_threads: 1
