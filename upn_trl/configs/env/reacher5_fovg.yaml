# The 5-link reacher around the 3- and 4-link reachers' fixed obstacles; goals vary. The robot the
# multi-robot UPN (upn_reacher_multi: 3 + 4 links) never saw, rewarded by its shared encoder.
task: reacher5_fovg
image_size: 84
renderer: opencv
max_episode_steps: 250        # the paper's horizon for the 5-link transfer (supplementary, its RL set-up)
