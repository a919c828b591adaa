"""LossModules of upn_trl, one per file."""

from upn_trl.objectives.imitation import ImitationLoss

__all__ = ["ImitationLoss"]
