"""Embodiment information and the bias transformation (supplementary, "Bias Transformation and
Embodiment Information")."""

from __future__ import annotations

import torch
from torch import nn

from upn_trl.modules.blocks import FCLayerNormSwish


class EmbodimentProjection(nn.Module):
    """Projects ``[x_t, q_t, b]`` back to the latent size: ``x̂_t = swish(LN(W [x_t, q_t, b]))``.

    ``q_t`` are the joint positions and velocities (the image alone does not show velocities),
    ``b`` are free bias-transformation units (Finn et al., 2017) initialised to 0.1 that give the
    inner-loop gradient more freedom without adding expressivity.

    Args:
        latent_dim (int): size of ``x_t`` and of the output (128).
        joint_state_dim (int): size of ``q_t``.
        bias_transform_dim (int): number of bias-transformation units (20).
        bias_transform_init (float): their initial value (0.1).

    Examples:
        >>> import torch
        >>> proj = EmbodimentProjection(128, joint_state_dim=4)
        >>> proj(torch.zeros(3, 128), torch.zeros(3, 4)).shape
        torch.Size([3, 128])
    """

    def __init__(
        self,
        latent_dim: int = 128,
        joint_state_dim: int = 4,
        bias_transform_dim: int = 20,
        bias_transform_init: float = 0.1,
    ):
        super().__init__()
        self.joint_state_dim = joint_state_dim
        self.bias_transform = nn.Parameter(torch.full((bias_transform_dim,), float(bias_transform_init)))
        self.project = FCLayerNormSwish(latent_dim + joint_state_dim + bias_transform_dim, latent_dim)

    def forward(self, latent: torch.Tensor, joint_state: torch.Tensor) -> torch.Tensor:
        if joint_state.shape[-1] != self.joint_state_dim:
            raise ValueError(
                f"joint_state must have {self.joint_state_dim} features (joint positions and "
                f"velocities), got shape {list(joint_state.shape)}"
            )
        bias = self.bias_transform.expand(*latent.shape[:-1], -1)
        return self.project(torch.cat([latent, joint_state.to(latent.dtype), bias], dim=-1))
