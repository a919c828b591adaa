# @package _global_
# python -m upn_trl.experiments.planning_steps           (the paper's sizes: --config-name experiments/planning_steps_paper)
#
# Success vs test-time planning steps for a UPN trained with 40 planning updates, at two dataset
# sizes. Sized for a 2-core CPU, small: about 40 minutes on one idle core. Measured here (process
# CPU time, reacher3_fovg, 84 px, batch 64, plan horizon 24): 0.8 s per update with 40 planning
# steps -> 1,200 updates about 16 minutes per dataset size; the evaluation sweep on 100 test tasks
# about 2.5 minutes per size (7 s per 20 tasks at 40 steps); 4,000 reacher demos about 2 minutes.
# That is far from the paper's 1e6 updates: success rates may stay near 0, so the report also
# compares the final distance to the goal.
name: planning_steps
out_dir: outputs/experiments/${name}
seed: 0                  # the test tasks every evaluation meets
num_threads: 1
task: reacher3_fovg      # the paper's figure is on reacher VOVG (planning_steps_paper); FOVG is the one a CPU budget can learn
train_config: upn_reacher
num_demos: [1000, 3000]
seeds: [0]
test_plan_steps: [10, 20, 40, 80, 160]
episodes: 100
train:                   # merged into each training config
  planner:
    optim_steps: 40      # the paper's training value (the prototype trained with 5 gained nothing from more)
  trainer:
    total_updates: 1200
    val_every: 200
  data:
    num_val_demos: 100
  eval:
    gif_episodes: 0

hydra:
  run:
    dir: ${out_dir}
  output_subdir: .hydra
  job:
    chdir: false
