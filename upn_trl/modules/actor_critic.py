"""PPO policy and value networks of the paper's RL experiments (supplementary, "PPO Parameters").

"Fully-connected neural networks with 3 hidden layers of 128 dimensions each, and tanh
nonlinearities for both the policy and the value function. The policy is Gaussian with a
state-independent diagonal covariance that is learned."

Why ``Normal`` and not ``TanhNormal``: the paper's hyperparameter names ("timesteps per
actorbatch", "optim epochs", Adam step size 5e-5) are those of OpenAI baselines' PPO1, whose
``MlpPolicy`` is exactly this: a diagonal Gaussian with a free ``logstd`` vector, actions left
unsquashed and clipped by the environment (``PlanarTaskEnv`` clips to [-1, 1]). A tanh squash would
change the distribution the paper used.
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict.nn import AddStateIndependentNormalScale, TensorDictModule
from torch import nn
from torchrl.modules import MLP, IndependentNormal, ProbabilisticActor, ValueOperator

from upn_trl.modules.observation_norm import RunningNorm


class ConcatMLP(nn.Module):
    """An MLP on the concatenation of its inputs along the last dimension (``joint_state ++ f(o_g)``),
    normalised first by ``norm`` when given (a :class:`~upn_trl.modules.observation_norm.RunningNorm`)."""

    def __init__(self, in_features: int, out_features: int, hidden: Sequence[int] = (128, 128, 128),
                 activation: type[nn.Module] = nn.Tanh, norm: nn.Module | None = None):
        super().__init__()
        self.norm = norm if norm is not None else nn.Identity()
        self.mlp = MLP(in_features=in_features, out_features=out_features, num_cells=list(hidden),
                       activation_class=activation)

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        return self.mlp(self.norm(torch.cat(inputs, dim=-1)))


class GaussianPolicyNet(nn.Module):
    """``(loc, scale)`` of the Gaussian policy: an MLP mean and a learned state-independent scale."""

    def __init__(self, in_features: int, action_dim: int, hidden: Sequence[int] = (128, 128, 128),
                 init_log_std: float = 0.0, norm: nn.Module | None = None):
        super().__init__()
        self.mean = ConcatMLP(in_features, action_dim, hidden, norm=norm)
        self.scale = AddStateIndependentNormalScale(action_dim, scale_mapping="exp", init_value=init_log_std)

    def forward(self, *inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self.scale(self.mean(*inputs))


def build_actor_critic(action_spec, input_dims: dict[str, int], *, hidden: Sequence[int] = (128, 128, 128),
                       init_log_std: float = 0.0, normalize_observations: bool = False,
                       observation_clip: float = 5.0) -> tuple[ProbabilisticActor, ValueOperator]:
    """The Gaussian policy and the value function, both 3 x 128 tanh MLPs on ``input_dims``' keys.

    Args:
        action_spec: the env's action spec (its last dimension is the action size).
        input_dims: observation key -> feature size, concatenated in this order
            (e.g. ``{"joint_state": 6, "goal_feature": 128}``).
        hidden: hidden layer sizes.
        init_log_std: initial log standard deviation of the state-independent scale.
        normalize_observations: both networks standardise their input by one shared running mean
            and std, clipped to ``observation_clip`` (PPO1's; the trainer updates it from each
            batch, :func:`~upn_trl.modules.observation_norm.update_observation_norms`).
        observation_clip: bound of the normalised inputs (PPO1: 5).

    Returns:
        ``(actor, critic)``: the actor writes ``loc``, ``scale``, ``action`` and
        ``action_log_prob``; the critic writes ``state_value``.

    Examples:
        >>> from torchrl.data import Bounded
        >>> actor, critic = build_actor_critic(Bounded(-1, 1, (3,)), {"joint_state": 6, "goal_feature": 128})
        >>> sum(p.numel() for p in actor.parameters()) > 0
        True
    """
    keys = list(input_dims)
    in_features = sum(input_dims.values())
    action_dim = action_spec.shape[-1]
    norm = RunningNorm(keys, in_features, clip=observation_clip) if normalize_observations else None
    actor = ProbabilisticActor(
        TensorDictModule(GaussianPolicyNet(in_features, action_dim, hidden, init_log_std, norm=norm),
                         in_keys=keys, out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=IndependentNormal,  # a diagonal Gaussian: log-prob summed over action dims
        return_log_prob=True,
    )
    critic = ValueOperator(ConcatMLP(in_features, 1, hidden, norm=norm), in_keys=keys)
    return actor, critic
