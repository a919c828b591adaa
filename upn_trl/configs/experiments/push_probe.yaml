# @package _global_
# python -m upn_trl.experiments.push_probe
#
# Does a poke encoder's reward follow a push? The arm's scripted controller pushes the object
# straight at the goal on test tasks of the pushing task; along the pushes that succeed, each
# reward is scored state by state: the poke UPN's and the VAE's latent reward (as reward=upn_poke
# and reward=vae_poke compute it) and Gymnasium's shaped one. One cell per reward.
defaults:
  - /push_probe_schema       # the typed config (upn_trl/config_checks/experiment_schemas.py): keys, types, ranges
  - _self_

name: push_probe
out_dir: outputs/experiments/${name}
checkpoints:             # poke encoders (python -m upn_trl.train --config-name upn_poke [model=vae name=vae_poke])
  - outputs/upn_poke-s0/checkpoints/best
  - outputs/vae_poke-s0/checkpoints/best
num_tasks: 64            # pushing test tasks tried; the pushes that end within 0.08 m of the goal are scored
seed: 0
shorten: 0.03            # metres the push stops short of the goal: the object slides on after the hand stops
phases: [20, 8, 40, 12]  # control steps: approach above, descend, push, hold (a poke's are 20, 8, 24, 8)
form: mixture            # the paper's 0.6 e^{-H} + 0.4 e^{-2.5 H}, as reward=upn_poke has it
huber_delta: 0.85        # the planner's
num_threads: 1
shard:                   # this run's share of the cells (--multirun shard.count=N shard.index=0,...,N-1; then once more without, to gather)
  index: 0
  count: 1

hydra:
  run:
    dir: ${upn.run_dir:${out_dir}}
  sweep:
    dir: ${upn.run_dir:${out_dir}}/sweeps
    subdir: shard-${shard.index}-of-${shard.count}
  output_subdir: .hydra
  job:
    chdir: false
