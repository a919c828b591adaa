"""TensorDict modules of UPN (encoder, embodiment projection, latent dynamics), its planners
(:mod:`upn_trl.modules.planners`: GDP, and TorchRL's CEM / MPPI on the latent model), the
multi-robot models (one encoder, a head per robot: :mod:`upn_trl.modules.multi_robot`) and the
paper's comparisons (:mod:`upn_trl.modules.baselines`: the RIL and AIL imitation policies, the VAE)."""

from upn_trl.modules.baselines import (
    VAE,
    AutoregressiveImitationPolicy,
    ConvDecoder,
    GoalConditionedFeatures,
    ReactiveImitationPolicy,
)
from upn_trl.modules.blocks import FCLayerNormSwish
from upn_trl.modules.dynamics import LatentDynamics, LatentDynamicsModule
from upn_trl.modules.embodiment import EmbodimentProjection
from upn_trl.modules.encoder import ConvEncoder, FrozenImageEncoder, conv_output_size, min_image_size
from upn_trl.modules.multi_robot import MultiRobotModel, MultiRobotPlanner
from upn_trl.modules.planners import GDPPlannerModule, LatentPlanningEnv, Planner, gdp_plan, planning_loss
from upn_trl.modules.upn import UPN

__all__ = [
    "AutoregressiveImitationPolicy",
    "ConvDecoder",
    "ConvEncoder",
    "EmbodimentProjection",
    "FCLayerNormSwish",
    "FrozenImageEncoder",
    "GDPPlannerModule",
    "GoalConditionedFeatures",
    "LatentDynamics",
    "LatentDynamicsModule",
    "LatentPlanningEnv",
    "MultiRobotModel",
    "MultiRobotPlanner",
    "Planner",
    "ReactiveImitationPolicy",
    "UPN",
    "VAE",
    "conv_output_size",
    "gdp_plan",
    "min_image_size",
    "planning_loss",
]
