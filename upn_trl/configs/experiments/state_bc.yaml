# @package _global_
# python -m upn_trl.experiments.state_bc                       (reacher3_fovg, 3,000 demos: the reacher UPN's earlier recipe; upn_reacher takes 10,000)
# python -m upn_trl.experiments.state_bc angles=raw             (raw hinge angles instead of (cos, sin))
# python -m upn_trl.experiments.state_bc relative=false batch_size=64 updates=3000   (what RIL's sampler gives it)
# python -m upn_trl.experiments.state_bc velocities=false   (the pose without the joint velocities, as model.joint_velocities=false)
#
# Behaviour cloning from the exact joint state (no images): an upper reference for how well the
# task's expert can be imitated reactively. About 2 minutes of training on one core at the default
# sizes, plus the closed-loop evaluation (200 tasks x 100 steps per test seed).
name: state_bc
task: reacher3_fovg
out_dir: outputs/experiments/${name}/${task}-${angles}-rel${relative}-vel${velocities}-b${batch_size}-u${updates}-s${seed}
seed: 0                 # initialisation and minibatches
num_threads: 1
data:
  num_demos: 3000
  num_val_demos: 200
  seed: 0
  dir: data/${task}-n${data.num_demos}-s${data.seed}   # the train configs' datasets (collected here if missing)
angles: sincos          # sincos: hinges as (cos q, sin q), as the networks' joint state | raw: the simulator's angles
relative: true          # also give the goal relative to the robot ((cos, sin)(g - q); g - q for raw / the point robot)
velocities: true        # give the robot's joint velocities with its pose; false: the pose only
hold_steps: 5           # pairs after each demo's end (settled at the goal, zero action), like trainer.hold_fraction
hidden: 256
layers: 3               # hidden ReLU layers
lr: 1.0e-3
lr_drop_at: 0.7         # the learning rate drops to lr * lr_drop for the last 30% of the updates
lr_drop: 0.3
batch_size: 512
updates: 6000
test_seeds: [0, 1]      # held-out test tasks of each seed
episodes: 200           # per test seed
max_episode_steps: 100  # the reacher's (point robot: 50)

hydra:
  run:
    dir: ${upn.run_dir:${out_dir}}
  output_subdir: .hydra
  job:
    chdir: false
