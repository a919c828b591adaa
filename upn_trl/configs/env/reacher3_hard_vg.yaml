# The 3-link reacher around the hard fixed pinwheel of obstacles (the paper's RL table), varying goals.
task: reacher3_hard_vg
image_size: 84                # must match the reward encoder's images (the paper's 84x84)
renderer: opencv
max_episode_steps: 100        # the paper's horizon for the reacher
