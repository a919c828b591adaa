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
agent:
  normalize_observations: true  # PPO1's running mean / std of the networks' input
ppo:
  num_envs: 64                  # 32 in each of the two collector processes
  workers: 2
  frames_per_batch: 6400        # one 100-step episode of every env an iteration
  total_frames: 4500000
  minibatch_size: 640
  schedule: linear              # PPO1's: lr and clip range fall linearly to 0
  checkpoint_every: 20
