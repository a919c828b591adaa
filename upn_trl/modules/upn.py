"""The learnable parts of a Universal Planning Network, bundled."""

from __future__ import annotations

import torch
from torch import nn

from upn_trl.modules.dynamics import LatentDynamics
from upn_trl.modules.embodiment import EmbodimentProjection, check_joint_velocities
from upn_trl.modules.encoder import ConvEncoder


class UPN(nn.Module):
    """Encoder f_phi, embodiment projection and latent dynamics g_theta.

    ``encode`` maps ``(o_t, o_g, q_t)`` to the planner's start latent ``x̂_t`` and goal latent
    ``x_g = f(o_g)``; the planner (:class:`~upn_trl.modules.planners.gdp_planner.GDPPlannerModule`) rolls
    ``dynamics`` forward from ``x̂_t`` towards ``x_g``.

    Args:
        image_size (int): side of the square images.
        joint_state_dim (int): joint positions and velocities.
        action_dim (int): action size.
        latent_dim (int): 128 in the paper.
        action_embed_dim (int): 64 in the paper.
        bias_transform_dim (int): 20 in the paper.
        coord_channels (bool): CoordConv channels in the default encoder (see :class:`ConvEncoder`).
        pose_dim (int): size of the robot's pose, the leading part of the joint state
            (:func:`upn_trl.envs.simulator.joint_state`); filled from the task by the builder.
        joint_velocities (bool): the embodiment projection reads the whole joint state (True, the
            paper's) or only its pose (False: no velocities; see
            :func:`~upn_trl.modules.embodiment.embodiment_input` for why). Needs ``pose_dim``.
        pose_decoder (bool): add a linear head ``pose_decoder`` reading the pose back from
            ``f(o)``, for :class:`~upn_trl.objectives.ImitationLoss`'s auxiliary ``pose_weight``
            term (not in the paper, which has no such head).
        encoder, projection, dynamics: optional replacements (any modules with the same call
            signatures), for research forks.

    Examples:
        >>> import torch
        >>> upn = UPN(image_size=48, joint_state_dim=4, action_dim=2)
        >>> pixels = torch.zeros(2, 3, 48, 48, dtype=torch.uint8)
        >>> x0, x_goal = upn.encode(pixels, pixels, torch.zeros(2, 4))
        >>> x0.shape, x_goal.shape
        (torch.Size([2, 128]), torch.Size([2, 128]))
    """

    short_name = "upn"

    def __init__(
        self,
        image_size: int = 84,
        joint_state_dim: int = 4,
        action_dim: int = 2,
        latent_dim: int = 128,
        action_embed_dim: int = 64,
        bias_transform_dim: int = 20,
        coord_channels: bool = False,
        pose_dim: int | None = None,
        pose_decoder: bool = False,
        joint_velocities: bool = True,
        encoder: nn.Module | None = None,
        projection: nn.Module | None = None,
        dynamics: nn.Module | None = None,
    ):
        super().__init__()
        embodiment_pose_dim = check_joint_velocities(joint_velocities, pose_dim)
        self.image_size = image_size
        self.joint_state_dim = joint_state_dim
        self.action_dim = action_dim
        self.latent_dim = latent_dim
        self.encoder = encoder if encoder is not None else ConvEncoder(image_size, latent_dim, coord_channels=coord_channels)
        self.projection = (
            projection
            if projection is not None
            else EmbodimentProjection(latent_dim, joint_state_dim, bias_transform_dim, pose_dim=embodiment_pose_dim)
        )
        self.dynamics = dynamics if dynamics is not None else LatentDynamics(latent_dim, action_dim, action_embed_dim)
        if pose_decoder and not pose_dim:
            raise ValueError("pose_decoder=True needs the task's pose_dim")
        self.pose_decoder = nn.Linear(latent_dim, pose_dim) if pose_decoder else None

    def image_encoder(self) -> nn.Module:
        """The encoder ``f_phi``: pixels ``[*B, 3, H, W]`` -> ``[*B, latent_dim]``, the space where the
        planner compares the plan's final latent with the goal latent ``x_g = f_phi(o_g)``."""
        return self.encoder

    def encode(
        self, pixels: torch.Tensor, goal_pixels: torch.Tensor, joint_state: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Returns ``(x̂_t, x_g)``, both ``[*batch, latent_dim]`` for images ``[*batch, C, H, W]``.
        Both images go through the same encoder in one batched call."""
        x0, x_goal, _ = self.encode_with_features(pixels, goal_pixels, joint_state)
        return x0, x_goal

    def encode_with_features(
        self, pixels: torch.Tensor, goal_pixels: torch.Tensor, joint_state: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """:meth:`encode` plus ``f(o_t)`` (before the embodiment projection), which auxiliary
        losses read: ``(x̂_t, x_g, f(o_t))``."""
        if pixels.shape != goal_pixels.shape:
            raise ValueError(
                f"pixels {list(pixels.shape)} and goal_pixels {list(goal_pixels.shape)} must have the same shape"
            )
        batch_shape = pixels.shape[:-3]
        images = torch.cat([pixels.reshape(-1, *pixels.shape[-3:]), goal_pixels.reshape(-1, *pixels.shape[-3:])])
        features, goal_latent = self.encoder(images).chunk(2, dim=0)
        latent = self.projection(features, joint_state.reshape(-1, joint_state.shape[-1]))
        unflatten = lambda x: x.reshape(*batch_shape, -1)  # noqa: E731
        return unflatten(latent), unflatten(goal_latent), unflatten(features)
