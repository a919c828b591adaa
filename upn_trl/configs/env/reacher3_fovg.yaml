# The 3-link reacher with one fixed obstacle layout; goals vary (the paper's "FOVG").
task: reacher3_fovg
image_size: 84
renderer: opencv
max_episode_steps: 100        # the paper's horizon for the reacher
