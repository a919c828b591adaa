# The paper's PPO table (supplementary, "PPO hyperparameters used for simpler RL experiments"):
# 4096 timesteps per actor batch, Adam 5e-5, 1e8 simulation steps, 1 epoch, GAE lambda 0.95,
# minibatch 256. The paper gives this table for its transfer experiments (reacher morphology
# transfer, point robot -> ant, poking -> pushing), not for the hard reacher; the hard-reacher
# *_paper configs borrow it, as no other is given. Its discount for the 3-link reacher is not given
# (5-link reacher: 0.995 at horizon 250); 0.99 at our horizon of 100. Not in the table, and ours:
# 16 envs, no gradient clip (PPO1 has none), constant schedule. For GPUs / many cores.
num_envs: 16
frames_per_batch: 4096        # 16 envs x 256 steps
total_frames: 100000000
epochs: 1
minibatch_size: 256
schedule: constant            # constant | linear: lr and the clip range fall linearly to 0 (PPO1's option)
lr: 5.0e-5
max_grad_norm: null
gamma: 0.99
gae_lambda: 0.95
checkpoint_every: 20
num_threads: 1
workers: 1                    # collector processes (1: TorchRL's Collector here; N: its MultiSyncCollector, num_envs / N envs each)
