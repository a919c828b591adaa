"""The UPN latent model as a TorchRL world-model environment, so that sampling-based planners
(TorchRL's ``CEMPlanner`` and ``MPPIPlanner``) can plan on the same model as GDP."""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.nn import TensorDictModuleBase, TensorDictSequential
from torch import nn
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import ModelBasedEnvBase

from upn_trl.modules.dynamics import LatentDynamicsModule
from upn_trl.modules.planners.gdp import planning_loss


class GoalDistanceReward(TensorDictModuleBase):
    """``reward = -L_plan(latent, goal_latent)``: the same Huber distance GDP minimises."""

    def __init__(self, huber_delta: float = 0.85, latent_key: str = "latent", goal_latent_key: str = "goal_latent"):
        super().__init__()
        self.huber_delta = huber_delta
        self.in_keys = [latent_key, goal_latent_key]
        self.out_keys = ["reward"]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        latent, goal_latent = (tensordict.get(key) for key in self.in_keys)
        tensordict.set("reward", -planning_loss(latent, goal_latent, self.huber_delta).unsqueeze(-1))
        return tensordict


def _parameter_device(module: nn.Module) -> torch.device:
    """The device of ``module``'s parameters (the CPU for a module without any).

    Raises:
        ValueError: parameters on more than one device.
    """
    devices = {p.device for p in module.parameters()}
    if len(devices) > 1:
        raise ValueError(f"the dynamics' parameters are on several devices ({sorted(map(str, devices))}); "
                         f"pass LatentPlanningEnv a device")
    return devices.pop() if devices else torch.device("cpu")


class LatentPlanningEnv(ModelBasedEnvBase):
    """A world-model env on the UPN latent space: state ``latent`` (x̂), constant ``goal_latent``
    (x_g), ``latent <- dynamics(latent, action)``, reward ``-Huber(latent, goal_latent)``.

    Sampling planners sum the reward over their horizon; GDP only uses the final latent. Both see
    the same model. The env is stateless (any batch size); start a rollout from a tensordict that
    already holds ``latent`` and ``goal_latent`` (e.g. from :meth:`UPN.encode`) with
    ``auto_reset=False``.

    Args:
        dynamics (nn.Module): ``(latent, action) -> latent``.
        latent_dim (int): latent size.
        action_dim (int): action size; actions are bounded in [-1, 1].
        huber_delta (float): δ of the distance.
        device: where the specs and the state live; None (default): the dynamics' parameters' device.
    """

    def __init__(self, dynamics: nn.Module, latent_dim: int, action_dim: int, huber_delta: float = 0.85,
                 device: torch.device | str | None = None):
        if device is None:
            device = _parameter_device(dynamics)
        world_model = TensorDictSequential(LatentDynamicsModule(dynamics), GoalDistanceReward(huber_delta))
        super().__init__(world_model, device=device)
        self.latent_dim = latent_dim
        self.observation_spec = Composite(
            latent=Unbounded((latent_dim,), device=device), goal_latent=Unbounded((latent_dim,), device=device)
        )
        self.state_spec = self.observation_spec.clone()
        self.action_spec = Bounded(-1.0, 1.0, (action_dim,), device=device)
        self.reward_spec = Unbounded((1,), device=device)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        if tensordict is None or "latent" not in tensordict.keys():
            raise ValueError(
                "LatentPlanningEnv.reset needs a tensordict holding 'latent' and 'goal_latent' "
                "(encode the observations first)"
            )
        out = TensorDict(
            {"latent": tensordict.get("latent"), "goal_latent": tensordict.get("goal_latent")},
            tensordict.batch_size,
            device=self.device,
        )
        out.set("done", torch.zeros(*out.batch_size, 1, dtype=torch.bool, device=self.device))
        out.set("terminated", torch.zeros(*out.batch_size, 1, dtype=torch.bool, device=self.device))
        return out

    def _set_seed(self, seed: int | None) -> None:
        # The model is deterministic; nothing to seed.
        return None
