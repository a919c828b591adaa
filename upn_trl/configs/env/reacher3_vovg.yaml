# The 3-link reacher with obstacle layouts and goals that vary (the paper's "VOVG").
task: reacher3_vovg
image_size: 84
renderer: opencv
max_episode_steps: 100        # the paper's horizon for the reacher
