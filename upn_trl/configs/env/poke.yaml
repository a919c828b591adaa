# The poking task (upn_trl/envs/pusher/poke_tasks.py): the pushing scene (env/push.yaml), each task
# one random poke of the object by the arm, its goal where the poke left the scene. The poke UPN's
# training data and MPC test tasks; its encoder then rewards pushing (configs/ppo_push.yaml).
task: poke
image_size: 48                # what the poke encoder sees; env/push.yaml must match it
renderer: mujoco              # the only one: MuJoCo draws the perspective camera (EGL here)
max_episode_steps: 60         # a poke's length (PokePhases: 20 approach, 8 down, 24 push, 8 hold)
