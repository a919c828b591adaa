# python -m upn_trl.collect --config-name collect_reacher3_vovg
# Demonstrations for reacher3_vovg; num_demos is the paper's dataset size (supplementary, "Demos").
task: reacher3_vovg
num_demos: 40000
num_val_demos: 2000      # held-out split for validation during training (the paper validates every 1e4 updates)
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
