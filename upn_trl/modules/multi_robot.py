"""A UPN for several robots at once (the paper's "Transfer Across Robots", Sec. 5.2): one image
encoder ``f`` shared by every robot, and per robot its own embodiment projection and latent
dynamics ``g``, trained jointly on all robots' demonstrations.

The shared ``f`` is what transfers: its latent distance rewards a robot that none of the dynamics
heads was trained on (a 5-link reacher, from a 3- and 4-link UPN). The heads differ in size (each
robot's joint state and action), so each sample goes through its own robot's head: a batch holds
one sub-batch per robot (:class:`~upn_trl.objectives.MultiRobotLoss`).
"""
from __future__ import annotations

from collections.abc import Callable, Mapping

from torch import nn

from upn_trl.modules.encoder import ConvEncoder
from upn_trl.modules.upn import UPN


class MultiRobotUPN(nn.Module):
    """One encoder, one :class:`~upn_trl.modules.UPN` head (projection, dynamics, optional pose
    read-out) per robot, each head reading the shared encoder.

    Args:
        robots: robot (task) name -> its sizes: ``joint_state_dim``, ``action_dim``, ``pose_dim``
            (filled by :func:`upn_trl.builders.build_model` from the config's list of task names).
        image_size: side of the square images (every robot's, as the encoder is one).
        latent_dim, action_embed_dim, bias_transform_dim, coord_channels, pose_decoder,
        joint_velocities: as :class:`~upn_trl.modules.UPN`'s, the same for every head.

    ``robot(name)`` is that robot's UPN, which a planner plans with like any UPN; its ``encoder`` is
    this model's ``encoder`` (the same module, so its weights are stored once per head in a
    ``state_dict`` and updated once by an optimiser).

    Examples:
        >>> import torch
        >>> upn = MultiRobotUPN({"reacher3_fovg": {"joint_state_dim": 9, "action_dim": 3, "pose_dim": 6},
        ...                      "reacher4_fovg": {"joint_state_dim": 12, "action_dim": 4, "pose_dim": 8}},
        ...                     image_size=48)
        >>> pixels = torch.zeros(2, 3, 48, 48, dtype=torch.uint8)
        >>> x0, x_goal = upn.robot("reacher4_fovg").encode(pixels, pixels, torch.zeros(2, 12))
        >>> x0.shape, upn.robot("reacher4_fovg").encoder is upn.robot("reacher3_fovg").encoder
        (torch.Size([2, 128]), True)
    """

    short_name = "upn"

    def __init__(
        self,
        robots: Mapping[str, Mapping[str, int]],
        image_size: int = 84,
        latent_dim: int = 128,
        action_embed_dim: int = 64,
        bias_transform_dim: int = 20,
        coord_channels: bool = False,
        pose_decoder: bool = False,
        joint_velocities: bool = True,
    ):
        super().__init__()
        if len(robots) < 1:
            raise ValueError("a multi-robot UPN needs at least one robot")
        self.image_size = image_size
        self.latent_dim = latent_dim
        self.encoder = ConvEncoder(image_size, latent_dim, coord_channels=coord_channels)
        self.robots = nn.ModuleDict({
            str(name): UPN(image_size=image_size, joint_state_dim=int(dims["joint_state_dim"]),
                           action_dim=int(dims["action_dim"]), latent_dim=latent_dim,
                           action_embed_dim=action_embed_dim, bias_transform_dim=bias_transform_dim,
                           pose_dim=int(dims["pose_dim"]), pose_decoder=pose_decoder,
                           joint_velocities=joint_velocities, encoder=self.encoder)
            for name, dims in robots.items()
        })

    @property
    def robot_names(self) -> list[str]:
        return list(self.robots.keys())

    def robot(self, name: str) -> UPN:
        """The UPN of robot ``name``: the shared encoder with that robot's projection and dynamics."""
        if name not in self.robots:
            raise KeyError(f"this UPN has no head for robot {name!r}; it has {', '.join(self.robot_names)}")
        return self.robots[name]

    def image_encoder(self) -> nn.Module:
        """The shared encoder ``f``: pixels ``[*B, 3, H, W]`` -> ``[*B, latent_dim]``."""
        return self.encoder


class MultiRobotPlanner(nn.Module):
    """One planner per robot of a :class:`MultiRobotUPN`, each built by ``make_planner(upn_head)``
    (the training config's ``planner``): the policy that training, checkpoints and evaluation handle
    for a multi-robot UPN. ``planners[name]`` is robot ``name``'s planner, an MPC policy for that
    robot's env like a one-robot UPN's.

    Attributes:
        model: the :class:`MultiRobotUPN` (what a checkpoint stores).
        planners: robot name -> its planner (they hold no weights of their own).
    """

    def __init__(self, model: MultiRobotUPN, make_planner: Callable[[UPN], nn.Module]):
        super().__init__()
        self.model = model
        self.planners = nn.ModuleDict({name: make_planner(model.robot(name)) for name in model.robot_names})

    def planner(self, name: str) -> nn.Module:
        """Robot ``name``'s planner."""
        if name not in self.planners:
            raise KeyError(f"this UPN has no head for robot {name!r}; it has {', '.join(self.planners)}")
        return self.planners[name]

    @property
    def optim_steps(self) -> int | None:
        return getattr(next(iter(self.planners.values())), "optim_steps", None)
