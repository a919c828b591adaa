# The paper's outer loop (supplementary, "Outer Loop Loss and Training"), for GPUs.
batch_size: 128
lr: 3.0e-4
lr_schedule: constant
warmup_updates: 0
final_lr_ratio: 0.0
ema_decay: null                # moving average of the weights (validated, kept, evaluated); null: off
max_grad_norm: null
total_updates: 1000000
val_every: 10000
val_batches: 8
curriculum_updates: 300000
poisson_rate: 10.0
final_goal_fraction: 0.0      # the paper's horizons cover whole demos
hold_fraction: 0.0            # of those, the share starting after the demo's end (settled at the goal, expert holding still)
log_every: 100
checkpoint_every_s: 600        # 'latest' also written this often between validations (seconds)
max_skipped_updates: 20       # consecutive non-finite updates (skipped, no optimiser step) before the run stops
num_threads: 8
adapt_threads: true           # fewer threads while other processes keep cores busy (upn_trl/training/threads.py)
