# Policy and value: 3 x 128 tanh MLPs, a Gaussian policy with a learned state-independent std
# (supplementary, "PPO Parameters"); see upn_trl/modules/actor_critic.py for Normal vs TanhNormal.
_target_: upn_trl.modules.actor_critic.build_actor_critic
hidden: [128, 128, 128]
init_log_std: 0.0
