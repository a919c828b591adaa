# The 3-link reacher with no obstacles and varying goals: PPO's sanity task (configs/ppo_reacher.yaml).
task: reacher3_free
image_size: 84                # must match the reward encoder's images (the paper's 84x84)
renderer: opencv
max_episode_steps: 100        # the paper's horizon for the reacher
