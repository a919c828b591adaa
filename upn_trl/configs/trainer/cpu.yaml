# Sized to finish the README's main job (collection, training, evaluation) in under 15 minutes on a
# 2-core CPU. Each value that departs from the paper (configs/trainer/paper.yaml) is listed, with
# its measured effect, in the README's "departures" paragraph.
batch_size: 64
lr: 3.0e-4                     # the paper's; 5e-4 diverged once here
lr_schedule: constant          # constant (the paper's) | cosine (to final_lr_ratio * lr at total_updates)
warmup_updates: 0              # linear warm-up of the learning rate
final_lr_ratio: 0.0
ema_decay: 0.995               # moving average of the weights (validated, kept, evaluated); null: off (the paper's)
max_grad_norm: 1.0            # outer gradient-norm clip; without it a prototype diverged (DESIGN.md)
total_updates: 7500            # what fits the main job's 15 minutes at 2 threads on the slower hosts too; the validation loss is still falling at the end
val_every: 250                # validate on held-out demos and keep the best checkpoint
val_batches: 4
curriculum_updates: 1000      # Poisson-skewed short horizons for these updates, then uniform
poisson_rate: 3.0
final_goal_fraction: 0.5      # samples whose goal is the demo's end, beyond the 16-step horizon, as MPC meets it at test time
hold_fraction: 0.3            # of those, the share starting after the demo's end (settled at the goal, expert holding still): MPC reached the goal and drifted off it without them
log_every: 25
checkpoint_every_s: 300        # 'latest' also written this often between validations (seconds)
max_skipped_updates: 20       # consecutive non-finite updates (skipped, no optimiser step) before the run stops
num_threads: 2                # torch intra-op threads: one per core of an idle 2-core machine
adapt_threads: true           # fewer threads while other processes keep cores busy (not a VM's steal time: upn_trl/training/threads.py); false: num_threads throughout, bit-for-bit reruns on a shared machine too
