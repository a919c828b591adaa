# python -m upn_trl.collect --config-name collect_reacher3_vovg
# Demonstrations for reacher3_vovg; num_demos is the paper's dataset size (supplementary, "Demos").
task: reacher3_vovg
num_demos: 40000
num_val_demos: 2000      # held-out split for validation during training (the paper validates every 1e4 updates)
seed: 0
out_dir: data/${task}-n${num_demos}-s${seed}   # relative to the working directory
chunk_size: 256         # demos per expert_rollout call; part of what the seed determines
