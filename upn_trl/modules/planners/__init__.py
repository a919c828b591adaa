"""Planners on a UPN's latent model: GDP (Algorithm 1, and its fast implementations in
:mod:`upn_trl.modules.planners.fast`) as a TorchRL ``MPCPlannerBase``, and TorchRL's sampling
planners (CEM, MPPI) on the same model through :class:`LatentPlanningEnv`. :class:`Planner` is
the contract that training, checkpoints and evaluation rely on."""

from upn_trl.modules.planners.gdp import gdp_plan, planning_loss
from upn_trl.modules.planners.gdp_planner import GDPPlannerModule
from upn_trl.modules.planners.latent_env import LatentPlanningEnv
from upn_trl.modules.planners.protocol import Planner
from upn_trl.modules.planners.sampling_planners import latent_cem_policy, latent_mppi_policy

__all__ = ["GDPPlannerModule", "LatentPlanningEnv", "Planner", "gdp_plan", "latent_cem_policy", "latent_mppi_policy",
           "planning_loss"]
