# python -m upn_trl.train                       (the README's main job: this config, no overrides)
# python -m upn_trl.train --config-name upn_point trainer.total_updates=500 ...
#
# Sized for a 2-core CPU: the paper's 84x84 images, plan horizon 16, 8 planning updates, batch 64.
# The paper's sizes are in upn_point_paper.yaml.
# The groups come in this order because a model config may set the loss and trainer values its
# method needs (configs/model/ril.yaml): what comes later in the list wins.
defaults:
  - train_schema            # the typed config (upn_trl/config_checks/schemas.py): keys, types, ranges
  - env: point_fovg
  - trainer: cpu
  - loss: imitation_cpu         # the imitation loss with the executed action weighed up (model=ril|ail|vae swap in their own)
  - model: upn
  - planner: gdp
  - logger: csv
  - _self_

name: upn_point

# Departures from the paper that make the most of a short CPU run, with the trainer=cpu settings
# (each measured on this job: see the README). The *_paper configs undo them.
planner:
  init_scale: 0.0               # plans start at zero actions, not U(-1, 1): less noise for the network to cancel
seed: 0
out_dir: outputs/${name}-s${seed}       # checkpoints, logs, eval results; rerun with the same folder to resume

data:
  num_demos: 3000
  num_val_demos: 200
  seed: ${seed}
  dir: data/${env.task}-n${data.num_demos}-s${data.seed}   # collected here if missing
  workers: 2                     # processes collecting demos side by side, one per core (the data do not depend on it)

eval:
  episodes: 200                  # held-out test tasks, run as one batched env
  seed: ${seed}                  # which test tasks (the experiment runners fix it: every cell meets the same tasks)
  max_episode_steps: ${env.max_episode_steps}
  plan_steps: ${planner.optim_steps}
  gif_episodes: 4                # rollouts saved as a GIF beside the JSON

hydra:
  run:
    dir: ${upn.run_dir:${out_dir}}
  output_subdir: .hydra/${now:%Y-%m-%d_%H-%M-%S_%f}   # one per start: a resumed or refused rerun never overwrites the first run's config record
  job:
    chdir: false
