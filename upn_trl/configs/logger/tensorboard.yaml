_target_: torchrl.record.loggers.TensorboardLogger
exp_name: ${name}
log_dir: ${out_dir}/logs
