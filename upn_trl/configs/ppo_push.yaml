# python -m upn_trl.train_rl --config-name ppo_push                       (Gymnasium's shaped reward, privileged)
# python -m upn_trl.train_rl --config-name ppo_push reward=upn_poke       (the poke UPN's latent distance, from images)
# python -m upn_trl.train_rl --config-name ppo_push reward=vae_poke       (a VAE's, trained on the same pokes)
#
# The paper's poking -> pushing transfer (Sec. 5.5): the 7-DoF arm pushes the object to one fixed
# goal, beside a distractor, seen from a perspective camera (env=push). Success: the object within
# 0.08 m of the goal. The policy sees the arm's joints and what the reward config names
# (reward.policy_observation_keys): the positions for the shaped reward, f(o_t) for a learned one.
defaults:
  - ppo_reacher_hard
  - override env: push
  - override reward: shaped
  - override ppo: push_cpu
  - _self_
name: ppo_push
goal_conditioned: false       # one fixed goal: the paper does not give f(o_g) to the pushing policy
agent:
  normalize_observations: true  # PPO1's running mean / std: joint angles, velocities and positions differ in scale
eval:
  episodes: 50
