# Gymnasium's humanoid in the point robot's fixed-obstacle arena scaled up 15x (upn_trl/envs/humanoid/):
# the paper's point robot -> humanoid transfer. Both images show the point robot: at the humanoid's
# centre of mass, and at the goal.
task: humanoid_fovg           # humanoid_vovg: the point robot's varying obstacle layouts
image_size: 84                # must match the reward encoder's images (the paper's 84x84)
renderer: opencv              # opencv (fast) | mujoco (MuJoCo's own renderer): the point robot's arena either way
max_episode_steps: 4000       # the paper's horizon for the humanoid
