# point_vovg with the point robot drawn in one of 40 limbed appearances per task (visual only: the
# same tasks, physics and expert; upn_trl/envs/limbs.py).
task: point_vovg_limbs
image_size: 84
renderer: opencv              # opencv (fast, what the networks see) | mujoco (MuJoCo's own renderer)
max_episode_steps: 50         # the paper's horizon for the point robot
