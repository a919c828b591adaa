# python -m upn_trl.evaluate checkpoint=outputs/upn_point-s0/checkpoints/best plan_steps=40 episodes=200
# python -m upn_trl.evaluate checkpoint=outputs/upn_point-s0/checkpoints/best planner=cem   # TorchRL's CEM on the same latent model
defaults:
  - evaluate_schema           # the typed config (upn_trl/config_checks/schemas.py): keys, types, ranges
  - planner: null             # null: the checkpoint's own planner, as trained; planner=gdp | cem | mppi | <yours>: configs/planner/<name>.yaml on the checkpoint's latent model
  - override hydra/job_logging: stdout   # no job log file (see hydra: below)
  - _self_
checkpoint: ???               # a checkpoint directory written by upn_trl.train
plan_steps: null              # test-time planning updates (null: the planner's; sets optim_steps)
restarts: null                # GDP plans from different initial plans at each MPC step, the nearest to the goal executed (null: the planner's)
plan_bound: null              # GDP clamps its plan to [-plan_bound, plan_bound] after each update, 1.0 the action box (null: the planner's; the paper's: unconstrained)
impl: null                    # implementation override of a GDP planner: reference | fast | fused
episodes: 200
split: test
seed: 0
max_episode_steps: null       # null: the task's episode length from training
baselines: true               # also run the expert, the greedy controller and a random policy
gif_episodes: 4
out_dir: null                 # null: <checkpoint>/../eval
# No run folder (results go to out_dir): no .hydra/ record and no job log file in the working
# directory (the job's logging still reaches the console).
hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
