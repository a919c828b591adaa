# python -m upn_trl.train_rl --config-name ppo_reacher5             (reward=spatial: the privileged baseline)
#
# Transfer across robots: PPO on the 5-link reacher around the same obstacles, rewarded by the
# latent distance of the UPN trained on the 3- and 4-link reachers (reward=upn_multi: its shared
# encoder; the paper's e^{-Huber}). Horizon 250, discount 0.995 (the paper's); otherwise the PPO
# that solves the sanity task (ppo_reacher.yaml): observation normalisation, PPO1's linear
# schedule, 64 envs in two collector processes.
defaults:
  - ppo_reacher_hard
  - override env: reacher5_fovg
  - override reward: upn_multi
  - _self_

name: ppo_reacher5
ppo:                          # ppo_reacher_hard's (ppo/reacher_cpu.yaml: 64 envs in two processes), but:
  gamma: 0.995                # the paper's for this experiment
  frames_per_batch: 16000     # one 250-step episode of every env an iteration
  total_frames: 3000000
  minibatch_size: 1600
  lr: 3.0e-4                  # measured so (README, "Transfer across robots")
