# The poking task with the paper's plan length in reach (upn_trl/envs/pusher/poke_tasks.py): the same
# pokes made slower, 100 steps each, at the paper's 84 px. For configs/upn_poke_paper.yaml.
task: poke_paper
image_size: 84
renderer: mujoco              # the only one: MuJoCo draws the perspective camera
max_episode_steps: 100        # a poke's length: the paper's planning horizon for 3D poking
