# TorchRL's clipped PPO objective (the paper's PPO is OpenAI baselines' PPO1: clip 0.2, no entropy
# bonus, standardised advantages, value loss weight 1).
_target_: torchrl.objectives.ClipPPOLoss
clip_epsilon: 0.2
entropy_coeff: 0.0
critic_coeff: 1.0
loss_critic_type: l2
normalize_advantage: true
