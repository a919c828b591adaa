# python -m upn_trl.experiments.rl_table        (the paper's table "Average Success Rate % in solving
# the task described in Figure 2d for fixed and varying goals")
#
# Each cell is one JSON under ${out_dir}/cells/ (written atomically); a rerun skips finished cells and
# resumes an interrupted PPO run from its checkpoint. CPU budget: ppo.total_frames env steps per RL
# cell (10 RL cells). Cells whose encoder checkpoint is missing are reported with the command that
# makes it.
seed: 0
out_dir: outputs/rl_table-s${seed}
variants:                       # column -> train_rl config
  fixed: ppo_reacher_hard_fixed
  varying: ppo_reacher_hard
rl_rows: [ril, ail, vae, spatial, upn]   # reward= groups
rl_overrides:                   # applied to every RL cell (the CPU budget)
  - ppo.total_frames=200000
  - eval.episodes=200
encoders:                       # the command that makes each reward's encoder checkpoint
  upn: python -m upn_trl.train --config-name upn_reacher_vovg
  ril: python -m upn_trl.train --config-name upn_reacher_vovg model=ril name=ril_reacher_vovg
  ail: python -m upn_trl.train --config-name upn_reacher_vovg model=ail name=ail_reacher_vovg
  vae: python -m upn_trl.train --config-name upn_reacher_vovg model=vae name=vae_reacher_vovg
imitation:                      # UPN imitation by MPC with 160 planning steps at test time, on the upn encoder's run (trained with its config's planner.optim_steps, 8; the paper's 40: add planner.optim_steps=40 to encoders.upn)
  checkpoint: outputs/upn_reacher_vovg-s0/checkpoints/best
  plan_steps: 160
  episodes: 200
expert_episodes: 200

# The run's folder: Hydra's config record and the job log (rl_table.log) go there, not into the
# working directory.
hydra:
  run:
    dir: ${upn.run_dir:${out_dir}}
  output_subdir: .hydra
  job:
    chdir: false
