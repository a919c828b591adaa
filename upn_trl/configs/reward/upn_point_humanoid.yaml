# A point robot UPN's latent distance as the humanoid's reward (the paper's point robot -> humanoid
# transfer): 0.6 e^{-H} + 0.4 e^{-2.5 H} of H = Huber(f(o_t), f(o_g)) (supplementary, its humanoid
# row), o_t the point robot drawn at the humanoid's centre of mass, o_g the point robot at the goal,
# f the main job's point UPN (the images show the point robot itself, so no limbed appearances are
# needed); plus the decaying "stay on your feet" bonus the paper adds (Bansal et al. 2017).
name: upn_point_humanoid
transform:
  _target_: upn_trl.rewards.latent_reward_from_checkpoint
  checkpoint: outputs/upn_point-s0/checkpoints/best
  form: mixture
  huber_delta: 0.85           # the planner's
  goal_feature_key: goal_feature
curriculum:
  _target_: upn_trl.rewards.StayUprightCurriculum
  bonus: 1.0                  # per step up at the start of training, as much as the latent reward's best (ours: the paper gives no value)
  decay_frames: 1000000       # env steps over which it falls to 0: half the CPU config's budget (ours)
