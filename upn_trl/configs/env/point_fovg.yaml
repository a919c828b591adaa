# The point robot with one fixed obstacle layout; goals vary (the paper's "FOVG").
task: point_fovg
image_size: 84                # the paper's; at 64 px the 4 cm robot is a 2-pixel blob
renderer: opencv              # opencv (fast, what the networks see) | mujoco (MuJoCo's own renderer)
max_episode_steps: 50         # the paper's horizon for the point robot
