# Gymnasium's Pusher-v5 arm with a distractor, seen from a perspective camera (upn_trl/envs/pusher/):
# the paper's "3D 7-DoF control from a non-orthographic view". One fixed goal; tasks vary where the
# object and the distractor start.
task: push
image_size: 48                # must match the reward encoder's images (the poke UPN's, configs/upn_poke.yaml)
renderer: mujoco              # the only one: MuJoCo draws the perspective camera (EGL here)
max_episode_steps: 200        # the paper's horizon for pushing
