"""upn_trl: Universal Planning Networks on TorchRL.

Learns plannable latent spaces from pixels (Srinivas et al., ICML 2018): an encoder and a latent
dynamics model trained end to end *through* a gradient-descent planner by imitation.
"""

import os

# Headless OpenGL for MuJoCo's renderer (the pusher's camera, the reference renderer of the planar
# tasks), unless the user chose another: MuJoCo reads MUJOCO_GL once, when it is first imported, and
# torchrl.collectors imports it, so this must come before any torchrl import, not in upn_trl.envs.
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
