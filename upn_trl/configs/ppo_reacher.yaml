# python -m upn_trl.train_rl --config-name ppo_reacher                  (the goal's coordinates: spatial reward)
# python -m upn_trl.train_rl --config-name ppo_reacher_upn              (the reacher UPN's latent distance, sized for it)
#
# PPO's sanity task: the 3-link reacher with no obstacles and varying goals (env reacher3_free).
# Before the hard table means anything, PPO must solve this; the policy sees joint_state ++ the
# reward's goal feature. Sized for a 2-core CPU: two collector processes of one thread each.
defaults:
  - ppo_reacher_hard
  - override env: reacher3_free
  - override reward: spatial
  - _self_
name: ppo_reacher
ppo:                            # ppo_reacher_hard's (ppo/reacher_cpu.yaml), but:
  total_frames: 4500000
  lr: 3.0e-4                    # the rate this task was measured at (README, "The sanity task"); reacher_cpu's 1e-3 was not tried here
