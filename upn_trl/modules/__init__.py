"""TensorDict modules of UPN: encoder, embodiment projection, latent dynamics, GDP planner."""

from upn_trl.modules.blocks import FCLayerNormSwish
from upn_trl.modules.dynamics import LatentDynamics, LatentDynamicsModule
from upn_trl.modules.embodiment import EmbodimentProjection
from upn_trl.modules.encoder import ConvEncoder, EncoderModule, conv_output_size, min_image_size
from upn_trl.modules.gdp import gdp_plan, planning_loss
from upn_trl.modules.latent_env import LatentPlanningEnv
from upn_trl.modules.planner import GDPPlannerModule
from upn_trl.modules.upn import UPN

__all__ = [
    "ConvEncoder",
    "EmbodimentProjection",
    "EncoderModule",
    "FCLayerNormSwish",
    "GDPPlannerModule",
    "LatentDynamics",
    "LatentDynamicsModule",
    "LatentPlanningEnv",
    "UPN",
    "conv_output_size",
    "gdp_plan",
    "min_image_size",
    "planning_loss",
]
