# python -m upn_trl.train_rl --config-name ppo_reacher5             (reward=spatial: the privileged baseline)
#
# Transfer across robots: PPO on the 5-link reacher around the same obstacles, rewarded by the
# latent distance of the UPN trained on the 3- and 4-link reachers (reward=upn_multi: its shared
# encoder; the paper's e^{-Huber}). Horizon 250, discount 0.995 (the paper's); CPU-sized PPO
# otherwise (configs/ppo/cpu.yaml).
defaults:
  - ppo_reacher_hard
  - override env: reacher5_fovg
  - override reward: upn_multi
  - _self_

name: ppo_reacher5
ppo:
  gamma: 0.995                # the paper's for this experiment
  frames_per_batch: 4000      # 8 envs x 500 steps: two 250-step episodes each
  minibatch_size: 800
