# Gymnasium's ant in the point robot's fixed-obstacle arena scaled up 15x (upn_trl/envs/ant_tasks.py):
# the paper's point robot -> ant transfer. The goal image shows the point robot at the goal.
task: ant_fovg                # ant_vovg: the point robot's varying obstacle layouts
image_size: 84                # must match the reward encoder's images (the paper's 84x84)
renderer: opencv              # opencv (fast, what the networks see) | mujoco (MuJoCo's own renderer)
max_episode_steps: 1500       # the paper's horizon for the ant ("Ant (simple)")
