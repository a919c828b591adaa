# python -m upn_trl.collect --config-name collect_point_vovg_limbs
# Demonstrations for point_vovg_limbs: point_vovg's tasks and expert, the robot drawn in one of 40
# limbed appearances per task (its layout's robot_appearance); num_demos as for point_vovg.
task: point_vovg_limbs
num_demos: 20000
num_val_demos: 1000      # held-out split for validation during training (the paper validates every 1e4 updates)
seed: 0
out_dir: data/${task}-n${num_demos}-s${seed}   # relative to the working directory
chunk_size: 256         # demos per expert_rollout call; part of what the seed determines
workers: 2              # processes collecting chunks side by side, one per core (the data do not depend on it)

# No run folder: no .hydra/ record and no job log file in the working directory (the job's
# logging still reaches the console).
defaults:
  - collect_schema   # the typed config (upn_trl/config_checks/schemas.py): keys, types, ranges
  - override hydra/job_logging: stdout
  - _self_
hydra:
  run:
    dir: .
  output_subdir: null
  job:
    chdir: false
