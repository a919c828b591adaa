# python -m upn_trl.envs.experts task=point_fovg num=200
# Expert and greedy success rates on held-out tasks, printed as one JSON line.
defaults:
  - experts_schema            # the typed config (upn_trl/config_checks/schemas.py): keys, types, ranges
  - override hydra/job_logging: stdout   # no job log file (see hydra: below)
  - _self_
task: ???                     # a task name (upn_trl.envs.TASK_NAMES)
num: 200                      # tasks
seed: 0
split: test                   # train | val | test
# No run folder (it prints its result): no .hydra/ record and no job log file in the working
# directory (the job's logging still reaches the console).
hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
