# python -m upn_trl.train_rl --config-name ppo_push_paper                  (the shaped reward; the paper's sizes: for GPUs)
# python -m upn_trl.train_rl --config-name ppo_push_paper reward=upn_poke reward.transform.checkpoint=outputs/upn_poke_paper-s0/checkpoints/best
# The supplementary's PPO table for the transfer experiments, poking -> pushing among them
# (configs/ppo/paper.yaml: 4096 steps a batch, Adam 5e-5, 1e8 steps, 1 epoch), horizon 200, discount
# 0.99, the paper's mixture reward on the poke UPN's encoder (at its 84 px: upn_poke_paper).
defaults:
  - ppo_push
  - override ppo: paper
  - _self_
name: ppo_push_paper
env:
  image_size: 84
ppo:
  gamma: 0.99                   # the paper's discount for pushing
