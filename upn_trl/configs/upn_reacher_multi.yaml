# python -m upn_trl.train --config-name upn_reacher_multi
#
# One UPN for two robots (the paper's "Transfer Across Robots"): the 3-link and the 4-link reacher
# around the same obstacles, one image encoder shared by both and, per robot, its own embodiment
# projection and latent dynamics (model.robots: upn_trl/modules/multi_robot.py), trained jointly: each batch
# holds half of each robot's samples, each through its own robot's head, and the two robots'
# losses are averaged. The reacher recipe (upn_reacher.yaml) otherwise. The shared encoder's
# latent distance then rewards a 5-link reacher that neither head was trained on.
defaults:
  - upn_reacher
  - _self_

name: upn_reacher_multi
model:
  robots: [reacher3_fovg, reacher4_fovg]   # the tasks whose demonstrations train it, one head each (model=ril|ail: the multi-head baselines; model=vae: one VAE on both robots' images); env.task must be one of them (its images' size and renderer)
data:
  dir: data/reacher34_fovg-n${data.num_demos}-s${data.seed}   # one dataset per robot in it (<dir>/<robot>), data.num_demos each
