# point_fovg with the point robot drawn in one of 40 limbed appearances per task (visual only: the
# same tasks, physics and expert); the paper's training data for the point robot UPN whose latent
# distance rewards the ant ("Point Robot to Ant Transfer", upn_trl/envs/limbs.py).
task: point_fovg_limbs
image_size: 84                # the paper's; at 84 px the limbs are 1 to 2 px wide
renderer: opencv              # opencv (fast, what the networks see) | mujoco (MuJoCo's own renderer)
max_episode_steps: 50         # the paper's horizon for the point robot
