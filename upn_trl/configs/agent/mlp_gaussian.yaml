# Policy and value: 3 x 128 tanh MLPs, a Gaussian policy with a learned state-independent std
# (supplementary, "PPO Parameters"); see upn_trl/modules/actor_critic.py for Normal vs TanhNormal.
_target_: upn_trl.modules.actor_critic.build_actor_critic
hidden: [128, 128, 128]
init_log_std: 0.0
normalize_observations: false  # PPO1's running mean / std of the policy's and value's input (shared), updated after each batch
observation_clip: 5.0          # PPO1's bound of the normalised inputs
