"""The reactive imitation learner (RIL) of the paper's comparisons (supplementary, "Reactive
Imitation Learner"): a feed-forward policy from the current and goal images and the joint state
to one action, executed without planning."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from upn_trl.modules.baselines.goal_features import GoalConditionedFeatures


class ReactiveImitationPolicy(TensorDictModuleBase):
    """``â_t = m(fuse(f(o_t), f(o_g), s_t))``: UPN's conv encoder on both images, two hidden layers
    of 128 fusing them with the joint state, one linear output of ``action_dim``.

    ``forward`` reads ``pixels``, ``goal_pixels`` and ``joint_state`` and writes ``action``
    (clipped to the action space ``[-1, 1]``); it is a policy for ``env.rollout`` and collectors, as
    it stands. :class:`~upn_trl.objectives.ReactiveImitationLoss` trains :meth:`predict` (unclipped)
    on the expert's first action.

    Args:
        image_size (int): side of the square images.
        joint_state_dim (int): joint positions and velocities.
        action_dim (int): action size.
        latent_dim (int): image features (128).
        hidden_dim (int): width of the two fusing layers (128).
        coord_channels (bool): CoordConv channels for the encoder (not in the paper).
        joint_velocities (bool): read the joint velocities (the paper's) or only the pose (see
            :class:`~upn_trl.modules.baselines.goal_features.GoalConditionedFeatures`).
        pose_dim, pose_decoder: the robot's pose size and whether to add a pose head (see
            :class:`~upn_trl.modules.GoalConditionedFeatures`), for the loss's ``pose_weight``.
        encoder (nn.Module, optional): the image encoder to read, e.g. one that several robots'
            policies share (:class:`~upn_trl.modules.MultiRobotModel`: the paper's multi-head form).
        pixels_key, goal_pixels_key, joint_state_key, action_key: tensordict keys.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> policy = ReactiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2)
        >>> td = TensorDict({"pixels": torch.zeros(3, 3, 48, 48, dtype=torch.uint8),
        ...                  "goal_pixels": torch.zeros(3, 3, 48, 48, dtype=torch.uint8),
        ...                  "joint_state": torch.zeros(3, 4)}, [3])
        >>> policy(td)["action"].shape
        torch.Size([3, 2])
    """

    short_name = "ril"

    def __init__(
        self,
        image_size: int = 84,
        joint_state_dim: int = 4,
        action_dim: int = 2,
        latent_dim: int = 128,
        hidden_dim: int = 128,
        coord_channels: bool = False,
        pose_dim: int | None = None,
        pose_decoder: bool = False,
        joint_velocities: bool = True,
        encoder: nn.Module | None = None,
        pixels_key: str = "pixels",
        goal_pixels_key: str = "goal_pixels",
        joint_state_key: str = "joint_state",
        action_key: str = "action",
    ):
        super().__init__()
        self.image_size = image_size
        self.joint_state_dim = joint_state_dim
        self.action_dim = action_dim
        self.features = GoalConditionedFeatures(
            image_size, joint_state_dim, latent_dim, hidden_dims=(hidden_dim, hidden_dim), coord_channels=coord_channels,
            pose_dim=pose_dim, pose_decoder=pose_decoder, joint_velocities=joint_velocities, encoder=encoder,
        )
        self.head = nn.Linear(hidden_dim, action_dim)
        self.in_keys = [pixels_key, goal_pixels_key, joint_state_key]
        self.out_keys = [action_key]

    def predict(self, pixels: torch.Tensor, goal_pixels: torch.Tensor, joint_state: torch.Tensor) -> torch.Tensor:
        """The action ``[*B, action_dim]`` for images ``[*B, 3, H, W]`` and joint states ``[*B, S]``, unclipped."""
        return self.predict_with_features(pixels, goal_pixels, joint_state)[0]

    def predict_with_features(self, pixels, goal_pixels, joint_state) -> tuple[torch.Tensor, torch.Tensor]:
        """:meth:`predict` and the image features ``f(o_t), f(o_g)`` stacked ``[2, *B, latent_dim]``."""
        fused, image_features = self.features.with_image_features(pixels, goal_pixels, joint_state)
        return self.head(fused), image_features

    def image_encoder(self) -> nn.Module:
        """The per-image encoder ``f``: pixels ``[*B, 3, H, W]`` -> features ``[*B, latent_dim]``."""
        return self.features.encoder

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = self.predict(*(tensordict.get(key) for key in self.in_keys))
        tensordict.set(self.out_keys[0], action.clamp(-1.0, 1.0))
        return tensordict
