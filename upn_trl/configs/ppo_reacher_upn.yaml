# python -m upn_trl.train_rl --config-name ppo_reacher_upn      (after: python -m upn_trl.train --config-name upn_reacher_vovg_metric)
#
# PPO's sanity task (ppo_reacher.yaml) with the latent reward of a trained reacher UPN instead of
# the goal's coordinates: the policy sees joint_state ++ the goal pose read out of f(o_g), both
# from pixels. The encoder runs on every frame and sets the pace on a 2-core CPU: twice the envs a
# step (the per-step costs spread over more frames), fewer env steps, and a larger learning rate so
# that those steps teach as much.
defaults:
  - ppo_reacher
  - override reward: upn
  - _self_
name: ppo_reacher_upn
reward:
  transform:
    checkpoint: outputs/upn_reacher_vovg_metric-s0/checkpoints/best
    sigmas: [0.05]            # exp(-0.05 H), in place of form (the paper's sigma1 reads about e^-30 at an
                              # episode's start on this encoder: flat); e^-1.5 there (median H 30.4), 1 at the goal
    policy_goal: pose         # the goal pose read out of f(o_g) ((cos q, sin q): 6 numbers; the paper's: f(o_g) itself, 'reward')
ppo:
  num_envs: 128               # 64 in each of the two collector processes
  frames_per_batch: 12800     # one 100-step episode of every env an iteration
  minibatch_size: 640         # 80 updates an iteration: as many per env step as ppo_reacher's
  total_frames: 2800000
  lr: 1.0e-3                  # ours; linearly to 0 (schedule: linear)
