"""The latent forward model g_theta (supplementary, "Action Encoder" and "Dynamics in Latent
Space")."""

from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule
from torch import nn

from upn_trl.modules.blocks import FCLayerNormSwish


class LatentDynamics(nn.Module):
    """One step of latent dynamics: ``x_{j+1} = swish(LN(W [x_j, swish(LN(V a_j))]))``.

    Any module with this call signature ``(latent [B, D], action [B, A]) -> latent [B, D]`` can
    be planned through by :func:`upn_trl.modules.planners.gdp.gdp_plan`.

    Args:
        latent_dim (int): size of the latent state (128).
        action_dim (int): size of the action.
        action_embed_dim (int): size of the action encoding (64).

    Examples:
        >>> import torch
        >>> g = LatentDynamics(128, action_dim=2)
        >>> g(torch.zeros(5, 128), torch.zeros(5, 2)).shape
        torch.Size([5, 128])
    """

    def __init__(self, latent_dim: int = 128, action_dim: int = 2, action_embed_dim: int = 64):
        super().__init__()
        self.latent_dim = latent_dim
        self.action_dim = action_dim
        self.action_encoder = FCLayerNormSwish(action_dim, action_embed_dim)
        self.transition = FCLayerNormSwish(latent_dim + action_embed_dim, latent_dim)

    def forward(self, latent: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.transition(torch.cat([latent, self.action_encoder(action)], dim=-1))


class LatentDynamicsModule(TensorDictModule):
    """:class:`LatentDynamics` with TensorDict keys: reads ``latent`` and ``action``, writes the
    next ``latent`` (in place of the old one, as a world model for
    :class:`~upn_trl.modules.planners.latent_env.LatentPlanningEnv` expects).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> module = LatentDynamicsModule(LatentDynamics(128, 2))
        >>> td = TensorDict({"latent": torch.zeros(3, 128), "action": torch.zeros(3, 2)}, [3])
        >>> module(td)["latent"].shape
        torch.Size([3, 128])
    """

    def __init__(self, dynamics: LatentDynamics, latent_key: str = "latent", action_key: str = "action"):
        super().__init__(dynamics, in_keys=[latent_key, action_key], out_keys=[latent_key])
