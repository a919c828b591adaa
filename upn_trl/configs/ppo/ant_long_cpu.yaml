# PPO for the long-horizon ant on a 2-core CPU (configs/ppo_ant_long.yaml): the pipeline, not the
# paper's result. The rest as configs/ppo/ant_cpu.yaml says.
defaults:
  - ant_cpu
  - _self_
frames_per_batch: 32000       # one 2000-step episode of each of the 16 envs an iteration
minibatch_size: 3200
gamma: 0.999875               # the paper's discount for the long-horizon ant ("Ant (hard)")
