# python -m upn_trl.envs.show task=point_fovg num=8 out=show_point_fovg.png
# A PNG grid of random tasks: each task's observation beside its goal image.
defaults:
  - show_schema               # the typed config (upn_trl/config_checks/schemas.py): keys, types, ranges
  - override hydra/job_logging: stdout   # no job log file (see hydra: below)
  - _self_
task: ???                     # a task name (upn_trl.envs.ENV_NAMES: the planar tasks, the ant's, push and poke)
num: 8                        # tasks
seed: 0
split: train                  # train | val | test
image_size: 84
backend: opencv               # opencv | mujoco
scale: 2                      # nearest-neighbour upscaling of the PNG
out: null                     # null: show_<task>.png in the working directory
# No run folder (it writes only the PNG): no .hydra/ record and no job log file in the working
# directory (the job's logging still reaches the console).
hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
