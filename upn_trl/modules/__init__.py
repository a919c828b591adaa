"""TensorDict modules of UPN (encoder, embodiment projection, latent dynamics, GDP planner) and of
the paper's comparisons (the RIL and AIL imitation policies, the VAE)."""

from upn_trl.modules.ail import AutoregressiveImitationPolicy
from upn_trl.modules.blocks import FCLayerNormSwish
from upn_trl.modules.dynamics import LatentDynamics, LatentDynamicsModule
from upn_trl.modules.embodiment import EmbodimentProjection
from upn_trl.modules.encoder import ConvEncoder, EncoderModule, FrozenImageEncoder, conv_output_size, min_image_size
from upn_trl.modules.gdp import gdp_plan, planning_loss
from upn_trl.modules.goal_features import GoalConditionedFeatures
from upn_trl.modules.latent_env import LatentPlanningEnv
from upn_trl.modules.planner import GDPPlannerModule
from upn_trl.modules.ril import ReactiveImitationPolicy
from upn_trl.modules.upn import UPN
from upn_trl.modules.vae import VAE, ConvDecoder

__all__ = [
    "AutoregressiveImitationPolicy",
    "ConvDecoder",
    "ConvEncoder",
    "EmbodimentProjection",
    "EncoderModule",
    "FCLayerNormSwish",
    "FrozenImageEncoder",
    "GDPPlannerModule",
    "GoalConditionedFeatures",
    "LatentDynamics",
    "LatentDynamicsModule",
    "LatentPlanningEnv",
    "ReactiveImitationPolicy",
    "UPN",
    "VAE",
    "conv_output_size",
    "gdp_plan",
    "min_image_size",
    "planning_loss",
]
