"""Gymnasium's humanoid in the point robot's arena, seen as the point robot (the paper's "Transfer
from Point Robot to a Humanoid"): task registry, model composition, batched physics, TorchRL env."""
from upn_trl.envs.humanoid.env import HumanoidPointArenaEnv
from upn_trl.envs.humanoid.tasks import HUMANOID_TASK_NAMES, HumanoidTaskSpec, get_humanoid_task

__all__ = ["HUMANOID_TASK_NAMES", "HumanoidPointArenaEnv", "HumanoidTaskSpec", "get_humanoid_task"]
