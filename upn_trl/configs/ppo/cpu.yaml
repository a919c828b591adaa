# Sized for a 2-core CPU: 200,000 environment steps (the paper ran 1e8). With a budget 500x smaller,
# 4 epochs at lr 3e-4 instead of the paper's 1 epoch at 5e-5, so a short run learns something.
# Whose each value is: the paper's (configs/ppo/paper.yaml): gae_lambda. PPO1's (OpenAI baselines'
# pposgd_simple, which the paper's table names follow): clip 0.2, no entropy bonus, standardised
# advantages, value loss weight 1 (configs/loss/clip_ppo.yaml), and the options schedule=linear and
# agent.normalize_observations. TorchRL's defaults / ours: everything else (the envs, the batch, the
# epochs, lr 3e-4, the gradient clip 0.5, gamma 0.99).
num_envs: 8
frames_per_batch: 1600        # 8 envs x 200 steps: two 100-step episodes each
total_frames: 200000
epochs: 4
minibatch_size: 320
schedule: constant            # constant | linear: lr and the clip range fall linearly to 0 (PPO1's option)
lr: 3.0e-4
max_grad_norm: 0.5
gamma: 0.99
gae_lambda: 0.95
checkpoint_every: 5           # iterations between resumable checkpoints (and at the end)
num_threads: 1
workers: 1                    # collector processes (1: TorchRL's Collector here; N: its MultiSyncCollector, num_envs / N envs each)
