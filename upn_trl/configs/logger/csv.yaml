# CSV files under ${out_dir}/logs (the default: no network needed).
_target_: torchrl.record.loggers.CSVLogger
exp_name: ${name}
log_dir: ${out_dir}/logs
