"""upn_trl: Universal Planning Networks on TorchRL.

Learns plannable latent spaces from pixels (Srinivas et al., ICML 2018): an encoder and a latent
dynamics model trained end to end *through* a gradient-descent planner by imitation.
"""

__version__ = "0.1.0"
