"""TorchRL's sampling planners (``CEMPlanner``, ``MPPIPlanner``) on a trained UPN's latent model.

They plan in the same latent space as GDP, on :class:`~upn_trl.modules.planners.latent_env.LatentPlanningEnv`
(reward: the negative Huber distance to the goal latent), so the planners compare on equal terms.
The goal latent is the one GDP's L_plan was trained for (``goal_target``: f(o_g), the paper's, or
the relative goal of :func:`~upn_trl.modules.planners.gdp.relative_goal` over the planning horizon).
A learned step-size schedule (``planner.learn_step_sizes``) is GDP's own and has no meaning here.
A policy is ``encode observations -> sampling planner``, usable wherever a GDP planner is
(``env.rollout``, collectors, ``upn_trl.evaluate planner=cem``).
"""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModule, TensorDictModuleBase, TensorDictSequential
from torch import nn
from torchrl.modules.planners import CEMPlanner, MPPIPlanner
from torchrl.objectives.value import TDLambdaEstimator

from upn_trl.modules.planners.gdp import GOAL_TARGETS, planning_goal
from upn_trl.modules.planners.latent_env import LatentPlanningEnv
from upn_trl.modules.upn import UPN


class LatentObservationEncoder(TensorDictModuleBase):
    """Writes ``latent`` (x̂_t) and ``goal_latent`` from ``pixels``, ``goal_pixels`` and
    ``joint_state`` with a UPN's encoder and embodiment projection (no gradients). The goal latent
    is x_g = f(o_g) (``goal_target="absolute"``, the paper's) or the relative goal
    ``x_g - f(o_t) + x̂_T(0)`` over ``planning_horizon`` steps (``"relative"``), as
    :meth:`~upn_trl.modules.planners.gdp_planner.GDPPlannerModule.planning_goal` gives GDP."""

    def __init__(self, model: UPN, in_keys=("pixels", "goal_pixels", "joint_state"),
                 out_keys=("latent", "goal_latent"), *, goal_target: str = "absolute",
                 planning_horizon: int | None = None):
        super().__init__()
        if goal_target not in GOAL_TARGETS:
            raise ValueError(f"goal_target must be one of {list(GOAL_TARGETS)}, got {goal_target!r}")
        if goal_target == "relative" and planning_horizon is None:
            raise ValueError("goal_target='relative' needs the planning_horizon its zero-action rollout runs for")
        self.model = model
        self.in_keys = list(in_keys)
        self.out_keys = list(out_keys)
        self.goal_target = goal_target
        self.planning_horizon = planning_horizon

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        latent, goal_latent, features = self.model.encode_with_features(
            *(tensordict.get(key) for key in self.in_keys))
        flat = lambda x: x.reshape(-1, x.shape[-1])  # noqa: E731  (planning_goal takes [B, D])
        goal_latent = planning_goal(self.goal_target, self.model.dynamics, flat(latent), flat(goal_latent), flat(features),
                                    horizon=self.planning_horizon, action_dim=self.model.action_dim).reshape(latent.shape)
        tensordict.set(self.out_keys[0], latent)
        tensordict.set(self.out_keys[1], goal_latent)
        return tensordict


class _NoGrad(TensorDictModuleBase):
    """Runs a planner without building a graph (sampling planners need no gradients)."""

    def __init__(self, module: nn.Module):
        super().__init__()
        self.module = module
        self.in_keys = list(module.in_keys)
        self.out_keys = list(module.out_keys)

    @torch.no_grad()
    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        return self.module(tensordict)


class _ZeroValue(nn.Module):
    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        return latent.new_zeros(*latent.shape[:-1], 1)


class _ShiftedAdvantage(TensorDictModuleBase):
    """Runs an advantage module and subtracts, per env, the largest first-step advantage over the
    candidates (dim -3 of ``[*B, K, T, 1]``). TorchRL's ``MPPIPlanner`` weights the top candidates by
    ``exp(temperature * advantage)`` without that shift, and a sum of -Huber rewards over the
    horizon is easily below -100: every weight underflows to 0 and the action is 0/0 = NaN. The
    shift leaves the top-k and the normalised weights unchanged (log-sum-exp stabilisation)."""

    def __init__(self, advantage: TensorDictModuleBase, advantage_key: str = "advantage"):
        super().__init__()
        self.advantage = advantage
        self.advantage_key = advantage_key
        self.in_keys = list(advantage.in_keys)
        self.out_keys = list(advantage.out_keys)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict = self.advantage(tensordict)
        adv = tensordict.get(self.advantage_key)
        tensordict.set(self.advantage_key, adv - adv[..., :1, :].amax(dim=-3, keepdim=True))
        return tensordict


def latent_cem_policy(
    model: UPN,
    planning_horizon: int = 16,
    optim_steps: int = 8,
    num_candidates: int = 256,
    top_k: int = 32,
    huber_delta: float = 0.85,
    goal_target: str = "absolute",
) -> TensorDictSequential:
    """Encoder + TorchRL ``CEMPlanner`` on the UPN latent model; writes ``action``. ``goal_target``:
    the goal latent its reward measures the distance to (:class:`LatentObservationEncoder`).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> policy = latent_cem_policy(UPN(image_size=48, joint_state_dim=4, action_dim=2),
        ...                            planning_horizon=4, optim_steps=2, num_candidates=16, top_k=4)
        >>> td = TensorDict({"pixels": torch.zeros(2, 3, 48, 48, dtype=torch.uint8),
        ...                  "goal_pixels": torch.zeros(2, 3, 48, 48, dtype=torch.uint8),
        ...                  "joint_state": torch.zeros(2, 4)}, [2])
        >>> policy(td)["action"].shape
        torch.Size([2, 2])
    """
    env = LatentPlanningEnv(model.dynamics, model.latent_dim, model.action_dim, huber_delta)
    planner = CEMPlanner(env, planning_horizon, optim_steps, num_candidates, top_k)
    encoder = LatentObservationEncoder(model, goal_target=goal_target, planning_horizon=planning_horizon)
    return TensorDictSequential(encoder, _NoGrad(planner))


latent_cem_policy.short_name = "cem"  # result keys and file names (``upn_trl.builders.planner_name``)


def latent_mppi_policy(
    model: UPN,
    planning_horizon: int = 16,
    optim_steps: int = 8,
    num_candidates: int = 256,
    top_k: int = 32,
    temperature: float = 1.0,
    huber_delta: float = 0.85,
    goal_target: str = "absolute",
) -> TensorDictSequential:
    """Encoder + TorchRL ``MPPIPlanner`` on the UPN latent model. The UPN has no value function,
    so the advantage is the TD(λ) return of the latent reward with a zero value (λ=1, γ=1: the
    sum of rewards, as CEM scores its candidates). ``goal_target`` as :func:`latent_cem_policy`'s."""
    env = LatentPlanningEnv(model.dynamics, model.latent_dim, model.action_dim, huber_delta)
    value = TensorDictModule(_ZeroValue(), in_keys=["latent"], out_keys=["state_value"])
    advantage = _ShiftedAdvantage(TDLambdaEstimator(gamma=1.0, lmbda=1.0, value_network=value))
    planner = MPPIPlanner(env, advantage, temperature, planning_horizon, optim_steps, num_candidates, top_k)
    encoder = LatentObservationEncoder(model, goal_target=goal_target, planning_horizon=planning_horizon)
    return TensorDictSequential(encoder, _NoGrad(planner))


latent_mppi_policy.short_name = "mppi"
