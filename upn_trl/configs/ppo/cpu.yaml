# Sized for a 2-core CPU: 200,000 environment steps (the paper ran 1e8). With a budget 500x smaller,
# 4 epochs at lr 3e-4 instead of the paper's 1 epoch at 5e-5, so a short run learns something.
num_envs: 8
frames_per_batch: 1600        # 8 envs x 200 steps: two 100-step episodes each
total_frames: 200000
epochs: 4
minibatch_size: 320
lr: 3.0e-4
max_grad_norm: 0.5
gamma: 0.99
gae_lambda: 0.95
checkpoint_every: 5           # iterations between resumable checkpoints (and at the end)
num_threads: 1
