"""The observation features the imitation baselines share with UPN: one conv encoder applied to
the current and the goal image, fused with the joint state (supplementary, "Details relevant to
RIL and AIL training": "we retain the f_phi described in the UPN architecture for fair
comparisons ... we fuse the convolutional encoding with the joint information s_t")."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from upn_trl.modules.blocks import FCLayerNormSwish
from upn_trl.modules.embodiment import check_joint_velocities, embodiment_input
from upn_trl.modules.encoder import ConvEncoder


class GoalConditionedFeatures(nn.Module):
    """``swish(LN(W [f(o_t), f(o_g), s_t]))`` through ``hidden_dims`` FC + LayerNorm + swish layers.

    ``f`` is one :class:`ConvEncoder` (tied weights: the same network encodes the current and the
    goal image, in one batched call), so the per-image features ``f(o)`` are a feature space of
    their own (what :func:`upn_trl.checkpoint.load_encoder` returns for RIL and AIL).

    Args:
        image_size (int): side of the square images.
        joint_state_dim (int): joint positions and velocities ``s_t``.
        latent_dim (int): features per image (128, the paper's).
        hidden_dims: sizes of the fusing layers (RIL: two of 128; AIL: one, its initial hidden state).
        coord_channels (bool): CoordConv channels for the encoder (see :class:`ConvEncoder`).
        pose_dim (int): size of the robot's pose, the joint state's leading part.
        pose_decoder (bool): add a linear head ``pose_decoder``: ``f(o)`` -> pose, for the losses'
            auxiliary ``pose_weight`` term (not in the paper).
        joint_velocities (bool): fuse the whole joint state (True, the paper's) or only its pose
            (False; :func:`~upn_trl.modules.embodiment.embodiment_input` says why). Needs ``pose_dim``.
        encoder (nn.Module, optional): a replacement image encoder ``[*B, C, H, W] -> [*B, latent_dim]``.

    Shapes:
        pixels, goal_pixels ``[*B, 3, H, W]`` uint8, joint_state ``[*B, joint_state_dim]`` ->
        ``[*B, hidden_dims[-1]]``.

    Examples:
        >>> import torch
        >>> features = GoalConditionedFeatures(48, joint_state_dim=4, hidden_dims=(128, 128))
        >>> pixels = torch.zeros(2, 3, 48, 48, dtype=torch.uint8)
        >>> features(pixels, pixels, torch.zeros(2, 4)).shape
        torch.Size([2, 128])
    """

    def __init__(
        self,
        image_size: int,
        joint_state_dim: int,
        latent_dim: int = 128,
        hidden_dims: Sequence[int] = (128, 128),
        coord_channels: bool = False,
        pose_dim: int | None = None,
        pose_decoder: bool = False,
        joint_velocities: bool = True,
        encoder: nn.Module | None = None,
    ):
        super().__init__()
        if not hidden_dims:
            raise ValueError("hidden_dims must name at least one fusing layer")
        self.joint_state_dim = joint_state_dim
        self.embodiment_pose_dim = check_joint_velocities(joint_velocities, pose_dim)
        self.encoder = encoder if encoder is not None else ConvEncoder(image_size, latent_dim, coord_channels=coord_channels)
        read = joint_state_dim if self.embodiment_pose_dim is None else self.embodiment_pose_dim
        sizes = [2 * latent_dim + read, *hidden_dims]
        self.fuse = nn.Sequential(*(FCLayerNormSwish(a, b) for a, b in zip(sizes[:-1], sizes[1:])))
        self.out_features = int(hidden_dims[-1])
        if pose_decoder and not pose_dim:
            raise ValueError("pose_decoder=True needs the task's pose_dim")
        self.pose_decoder = nn.Linear(latent_dim, pose_dim) if pose_decoder else None

    def forward(self, pixels: torch.Tensor, goal_pixels: torch.Tensor, joint_state: torch.Tensor) -> torch.Tensor:
        return self.with_image_features(pixels, goal_pixels, joint_state)[0]

    def with_image_features(
        self, pixels: torch.Tensor, goal_pixels: torch.Tensor, joint_state: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The fused features ``[*B, out_features]`` and the per-image features ``f(o_t), f(o_g)``
        stacked, ``[2, *B, latent_dim]`` (what auxiliary losses read)."""
        if pixels.shape != goal_pixels.shape:
            raise ValueError(
                f"pixels {list(pixels.shape)} and goal_pixels {list(goal_pixels.shape)} must have the same shape"
            )
        joint_state = embodiment_input(joint_state, self.joint_state_dim, self.embodiment_pose_dim)
        batch_shape = pixels.shape[:-3]
        images = torch.cat([pixels.reshape(-1, *pixels.shape[-3:]), goal_pixels.reshape(-1, *pixels.shape[-3:])])
        latent, goal_latent = self.encoder(images).chunk(2, dim=0)
        joint_state = joint_state.reshape(-1, joint_state.shape[-1]).to(latent.dtype)
        fused = self.fuse(torch.cat([latent, goal_latent, joint_state], dim=-1))
        image_features = torch.stack([latent, goal_latent]).reshape(2, *batch_shape, -1)
        return fused.reshape(*batch_shape, -1), image_features
