"""LossModules of upn_trl, one per file."""

from upn_trl.objectives.autoregressive_imitation import AutoregressiveImitationLoss
from upn_trl.objectives.imitation import ImitationLoss
from upn_trl.objectives.multi_robot import MultiRobotLoss
from upn_trl.objectives.reactive_imitation import ReactiveImitationLoss
from upn_trl.objectives.vae import VAELoss

__all__ = ["AutoregressiveImitationLoss", "ImitationLoss", "MultiRobotLoss", "ReactiveImitationLoss", "VAELoss"]
