# python -m upn_trl.train_rl --config-name ppo_reacher_hard_fixed      (one fixed goal, varying starts)
# For a single goal f(o_g) is the same in every episode: the policy sees joint_state only (paper, Sec. 4.2).
defaults:
  - ppo_reacher_hard
  - override env: reacher3_hard_fg
  - _self_
name: ppo_reacher_hard_fixed
goal_conditioned: false
