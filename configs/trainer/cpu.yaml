# Sized to finish the README's main job in about ten minutes on 2 CPU cores.
batch_size: 64
lr: 5.0e-4
max_grad_norm: 1.0            # outer gradient-norm clip; without it a prototype diverged (DESIGN.md)
total_updates: 3000
val_every: 250                # validate on held-out demos and keep the best checkpoint
val_batches: 4
curriculum_updates: 1000      # Poisson-skewed short horizons for these updates, then uniform
poisson_rate: 3.0
final_goal_fraction: 0.5      # samples whose goal is the demo's end, beyond the 16-step horizon, as MPC meets it at test time
log_every: 25
max_skipped_updates: 20       # consecutive non-finite updates (skipped, no optimiser step) before the run stops
