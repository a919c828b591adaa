# The supplementary's PPO table for the humanoid ("PPO hyperparameters used for humanoid RL
# experiment"): 16,384 steps a batch, Adam 5e-5, 1e9 steps, 3 epochs, GAE lambda 0.95, minibatch
# 512; horizon 4000 and discount 0.99975 from its environment table. What the paper does not give
# is TorchRL's default or ours, as configs/ppo/paper.yaml says.
defaults:
  - paper
  - _self_
num_envs: 16                  # not in the paper; 16 x 1024 = 16,384 steps a batch
frames_per_batch: 16384
total_frames: 1000000000
epochs: 3
minibatch_size: 512
lr: 5.0e-5
gae_lambda: 0.95
gamma: 0.99975
