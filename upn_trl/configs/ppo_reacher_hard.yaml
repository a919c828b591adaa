# python -m upn_trl.train_rl --config-name ppo_reacher_hard            (varying goals, UPN reward)
# python -m upn_trl.train_rl --config-name ppo_reacher_hard reward=spatial   (or ril / ail / vae / env)
#
# PPO on the hard reacher layout with a reward from a frozen encoder; the policy sees joint_state ++
# f(o_g). CPU-sized (ppo=reacher_cpu: 2M env steps, 64 envs in two processes); the paper's sizes are
# ppo_reacher_hard_paper.yaml.
defaults:
  - train_rl_schema   # the typed config (upn_trl/config_checks/schemas.py): keys, types, ranges
  - env: reacher3_hard_vg
  - reward: upn
  - agent: mlp_gaussian
  - loss: clip_ppo
  - ppo: reacher_cpu
  - logger: csv
  - _self_

name: ppo_reacher_hard
seed: 0
out_dir: outputs/${name}-${reward.name}-s${seed}   # checkpoints, logs, eval.json; rerun with the same folder to resume
goal_conditioned: true        # the policy sees f(o_g); false drops it (enough for one fixed goal)
policy_goal_key: goal_feature # the goal the policy sees: the reward's feature (f(o_g)); goal_position: the goal's
                              # coordinates whatever the reward (for a latent reward: is the goal or the reward hard?)

agent:
  normalize_observations: true  # PPO1's running mean / std of the networks' input

eval:
  episodes: 100               # held-out test tasks (test split), one batched env, mean action
  max_episode_steps: ${env.max_episode_steps}
  gif_episodes: 4             # rollouts saved as eval_rollouts.gif beside eval.json and logged as a video

# The run's folder: Hydra's config record and the job log (train_rl.log) go there, not into the
# working directory.
hydra:
  run:
    dir: ${upn.run_dir:${out_dir}}
  output_subdir: .hydra/${now:%Y-%m-%d_%H-%M-%S_%f}   # one per start: a resumed rerun keeps the first run's record
  job:
    chdir: false
