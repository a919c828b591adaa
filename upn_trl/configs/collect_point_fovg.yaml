# python -m upn_trl.collect --config-name collect_point_fovg
# Demonstrations for point_fovg; num_demos is the paper's dataset size (supplementary, "Demos").
task: point_fovg
num_demos: 10000
num_val_demos: 500      # held-out split for validation during training (the paper validates every 1e4 updates)
seed: 0
out_dir: data/${task}-n${num_demos}-s${seed}   # relative to the working directory
chunk_size: 256         # demos per expert_rollout call; part of what the seed determines
