# The point robot with obstacle layouts and goals that vary (the paper's "VOVG").
task: point_vovg
image_size: 84
renderer: opencv              # opencv (fast, what the networks see) | mujoco (MuJoCo's own renderer)
max_episode_steps: 50         # the paper's horizon for the point robot
