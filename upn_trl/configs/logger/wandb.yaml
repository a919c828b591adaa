# Weights & Biases; offline here (WANDB_MODE=offline), sync later with `wandb sync`.
_target_: torchrl.record.loggers.WandbLogger
exp_name: ${name}
save_dir: ${out_dir}/logs
project: upn_trl
offline: true
