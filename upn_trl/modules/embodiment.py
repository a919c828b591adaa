"""Embodiment information and the bias transformation (supplementary, "Bias Transformation and
Embodiment Information")."""

from __future__ import annotations

import torch
from torch import nn

from upn_trl.modules.blocks import FCLayerNormSwish


def embodiment_input(joint_state: torch.Tensor, joint_state_dim: int, pose_dim: int | None) -> torch.Tensor:
    """The part of the joint state ``[..., joint_state_dim]`` a model reads: all of it, or only the
    pose (its first ``pose_dim`` entries, :func:`upn_trl.envs.simulator.joint_state`) when
    ``pose_dim`` is given, i.e. when the model was built with ``joint_velocities=False``.

    Why a model may leave the velocities out: on the damped reacher the expert's action is close to
    its previous one, which the current velocity shows, so an imitation learner that sees the
    velocity fits the demonstrations by continuing the arm's motion instead of reading the goal
    ("causal confusion", de Haan et al. 2019); the README's reacher section has the measurements.

    Raises a ``ValueError`` naming the shape when the joint state is not ``joint_state_dim`` wide.

    Examples:
        >>> import torch
        >>> embodiment_input(torch.arange(4.0).expand(2, 4), 4, pose_dim=2)
        tensor([[0., 1.],
                [0., 1.]])
    """
    if joint_state.shape[-1] != joint_state_dim:
        raise ValueError(
            f"joint_state must have {joint_state_dim} features (joint positions and velocities), "
            f"got shape {list(joint_state.shape)}"
        )
    return joint_state if pose_dim is None else joint_state[..., :pose_dim]


def check_joint_velocities(joint_velocities: bool, pose_dim: int | None) -> int | None:
    """The ``pose_dim`` argument of :func:`embodiment_input` for a model's ``joint_velocities``
    setting (None: the whole joint state); raises when leaving the velocities out has no pose size."""
    if joint_velocities:
        return None
    if not pose_dim:
        raise ValueError("joint_velocities=False needs the task's pose_dim (the joint state's leading pose part)")
    return int(pose_dim)


class EmbodimentProjection(nn.Module):
    """Projects ``[x_t, q_t, b]`` back to the latent size: ``x̂_t = swish(LN(W [x_t, q_t, b]))``.

    ``q_t`` are the joint positions and velocities (the image alone does not show velocities),
    ``b`` are free bias-transformation units (Finn et al., 2017) initialised to 0.1 that give the
    inner-loop gradient more freedom without adding expressivity.

    Args:
        latent_dim (int): size of ``x_t`` and of the output (128).
        joint_state_dim (int): size of ``q_t``.
        pose_dim (int, optional): read only the first ``pose_dim`` entries of ``q_t`` (the pose,
            no velocities; :func:`embodiment_input`). None: all of it, the paper's.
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
        pose_dim: int | None = None,
    ):
        super().__init__()
        self.joint_state_dim = joint_state_dim
        self.pose_dim = pose_dim
        read = joint_state_dim if pose_dim is None else pose_dim
        self.bias_transform = nn.Parameter(torch.full((bias_transform_dim,), float(bias_transform_init)))
        self.project = FCLayerNormSwish(latent_dim + read + bias_transform_dim, latent_dim)

    def forward(self, latent: torch.Tensor, joint_state: torch.Tensor) -> torch.Tensor:
        joint_state = embodiment_input(joint_state, self.joint_state_dim, self.pose_dim)
        bias = self.bias_transform.expand(*latent.shape[:-1], -1)
        return self.project(torch.cat([latent, joint_state.to(latent.dtype), bias], dim=-1))
