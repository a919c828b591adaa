# python -m upn_trl.experiments.rl_table        (the paper's table "Average Success Rate % in solving
# the task described in Figure 2d for fixed and varying goals")
#
# Each cell is one JSON under ${out_dir}/cells/ (written atomically); a rerun skips finished cells and
# resumes an interrupted PPO run from its checkpoint. Cells whose encoder checkpoint is missing are
# reported with the command that makes it. The PPO of every cell is ppo_reacher_hard's
# (ppo/reacher_cpu.yaml: 2M env steps). The report's cells (seeds 0-2, every row) are kept in
# report/cells/rl_table/: copy them in and the table rebuilds without rerunning them, encoders or not:
#     mkdir -p outputs/rl_table/cells && cp report/cells/rl_table/*.json outputs/rl_table/cells/
#     python -m upn_trl.experiments.rl_table 'seeds=[0,1,2]'
seeds: [0]                      # PPO seeds, each also the seed of its test tasks (the paper's table: 3; seeds=[0,1,2] adds two)
out_dir: outputs/rl_table
shard:                          # this run's share of the cells that run, for Hydra's launchers (--multirun shard.count=N shard.index=0,...,N-1; then once more without, to tabulate)
  index: 0
  count: 1
variants:                       # column -> train_rl config
  fixed: ppo_reacher_hard_fixed
  varying: ppo_reacher_hard
rl_rows: [ril, ail, vae, spatial, upn]   # reward= groups run, in this order within a column; a row left out is still tabulated from the cells on disk
rl_overrides:                   # applied to every RL cell
  - eval.episodes=200
row_overrides:                  # applied to one row's cells, after rl_overrides
  # Each latent reward's one sigma is set so that the median episode start reads e^-1.5 (0.22) on its own
  # encoder, since the latents' scales differ (upn_trl/rewards/calibration.py). The paper's exp(-Huber):
  # reward.start_reward=null for every row.
  ril: [reward.start_reward=0.22]
  ail: [reward.start_reward=0.22]
  vae: [reward.start_reward=0.22]
  upn:
    - reward.start_reward=0.22
    - reward.transform.checkpoint=outputs/upn_reacher_vovg_tip_metric-s0/checkpoints/best   # its latent follows the end effector (upn_reacher_vovg_metric's follows the joints; README, the RL table, compares the two)
    - reward.transform.policy_goal=pose   # the policy reads the goal pose read out of f(o_g) (the paper's: f(o_g))
encoders:                       # the command that makes each reward's encoder checkpoint
  upn: python -m upn_trl.train --config-name upn_reacher_vovg_tip_metric
  ril: python -m upn_trl.train --config-name upn_reacher_vovg model=ril name=ril_reacher_vovg
  ail: python -m upn_trl.train --config-name upn_reacher_vovg model=ail name=ail_reacher_vovg
  vae: python -m upn_trl.train --config-name upn_reacher_vovg model=vae name=vae_reacher_vovg
imitation:                      # UPN imitation by MPC with 160 planning steps at test time, on the upn encoder's run (trained with its config's planner.optim_steps, 8; the paper's 40: add planner.optim_steps=40 to encoders.upn)
  checkpoint: outputs/upn_reacher_vovg_tip_metric-s0/checkpoints/best
  plan_steps: 160
  episodes: 200
expert_episodes: 200

# The run's folder: Hydra's config record and the job log (rl_table.log) go there, not into the
# working directory.
hydra:
  run:
    dir: ${upn.run_dir:${out_dir}}
  sweep:                        # --multirun: each launched shard's .hydra/ record and log under the table's folder
    dir: ${upn.run_dir:${out_dir}}/sweeps
    subdir: shard-${shard.index}-of-${shard.count}
  output_subdir: .hydra
  job:
    chdir: false
