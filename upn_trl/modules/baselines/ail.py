"""The autoregressive imitation learner (AIL) of the paper's comparisons (supplementary,
"Autoregressive Imitation Learner"): a vanilla RNN started from the encoded observation and goal
that outputs one action per step, executed like UPN by MPC."""

from __future__ import annotations

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from upn_trl.modules.baselines.goal_features import GoalConditionedFeatures


class AutoregressiveImitationPolicy(TensorDictModuleBase):
    """``x = fuse(f(o_t), f(o_g), s_t)``, ``h_0 = x``, ``h_j = tanh(W_x x + W_h h_{j-1} + b)``,
    ``â_j = m(h_j)``: the paper's ``g_θ(x_t, h_{t-1}) = h_t`` with the encoding fed at every step,
    a 128-d hidden state ("of similar expressive power as that of the UPN") and a linear head.

    :meth:`plan` unrolls any number of steps; the recurrence is causal, so the first ``h`` actions
    do not depend on how far it is unrolled, and a training sample with horizon ``h`` is scored on
    its first ``h`` actions (the masked loss of :class:`~upn_trl.objectives.AutoregressiveImitationLoss`,
    like UPN's dynamic horizon). ``forward`` is MPC as for UPN: it unrolls ``planning_horizon``
    steps (the plan length UPN's planner uses at test time), writes the whole plan to ``plan`` and
    its first action, clipped to ``[-1, 1]``, to ``action``; the env executes it and the policy
    re-plans from the next observation.

    Args:
        image_size (int): side of the square images.
        joint_state_dim (int): joint positions and velocities.
        action_dim (int): action size.
        planning_horizon (int): plan length at test time (``configs/model/ail.yaml`` takes the
            planner's, so AIL and UPN plan over the same horizon).
        latent_dim (int): image features (128).
        hidden_dim (int): RNN hidden state (128).
        coord_channels (bool): CoordConv channels for the encoder (not in the paper).
        joint_velocities (bool): read the joint velocities (the paper's) or only the pose (see
            :class:`~upn_trl.modules.baselines.goal_features.GoalConditionedFeatures`).
        pose_dim, pose_decoder: the robot's pose size and whether to add a pose head (see
            :class:`~upn_trl.modules.GoalConditionedFeatures`), for the loss's ``pose_weight``.
        encoder (nn.Module, optional): the image encoder to read, e.g. one that several robots'
            policies share (:class:`~upn_trl.modules.MultiRobotModel`: the paper's multi-head form).
        pixels_key, goal_pixels_key, joint_state_key, action_key, plan_key: tensordict keys.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> policy = AutoregressiveImitationPolicy(image_size=48, joint_state_dim=4, action_dim=2, planning_horizon=5)
        >>> td = TensorDict({"pixels": torch.zeros(3, 3, 48, 48, dtype=torch.uint8),
        ...                  "goal_pixels": torch.zeros(3, 3, 48, 48, dtype=torch.uint8),
        ...                  "joint_state": torch.zeros(3, 4)}, [3])
        >>> td = policy(td)
        >>> td["plan"].shape, td["action"].shape
        (torch.Size([3, 5, 2]), torch.Size([3, 2]))
    """

    short_name = "ail"

    def __init__(
        self,
        image_size: int = 84,
        joint_state_dim: int = 4,
        action_dim: int = 2,
        planning_horizon: int = 50,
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
        plan_key: str = "plan",
    ):
        super().__init__()
        if planning_horizon < 1:
            raise ValueError(f"planning_horizon must be >= 1, got {planning_horizon}")
        self.image_size = image_size
        self.joint_state_dim = joint_state_dim
        self.action_dim = action_dim
        self.planning_horizon = planning_horizon
        self.features = GoalConditionedFeatures(
            image_size, joint_state_dim, latent_dim, hidden_dims=(hidden_dim,), coord_channels=coord_channels,
            pose_dim=pose_dim, pose_decoder=pose_decoder, joint_velocities=joint_velocities, encoder=encoder,
        )
        self.rnn = nn.RNN(hidden_dim, hidden_dim, nonlinearity="tanh", batch_first=True)
        self.head = nn.Linear(hidden_dim, action_dim)
        self.in_keys = [pixels_key, goal_pixels_key, joint_state_key]
        self.out_keys = [action_key, plan_key]

    def plan(self, pixels: torch.Tensor, goal_pixels: torch.Tensor, joint_state: torch.Tensor,
             plan_length: int | None = None) -> torch.Tensor:
        """The action sequence ``[*B, plan_length, action_dim]`` (``planning_horizon`` steps by
        default), unclipped."""
        return self.plan_with_features(pixels, goal_pixels, joint_state, plan_length)[0]

    def plan_with_features(self, pixels, goal_pixels, joint_state, plan_length: int | None = None):
        """:meth:`plan` and the image features ``f(o_t), f(o_g)`` stacked ``[2, *B, latent_dim]``."""
        steps = self.planning_horizon if plan_length is None else int(plan_length)
        batch_shape = pixels.shape[:-3]
        fused, image_features = self.features.with_image_features(pixels, goal_pixels, joint_state)
        encoding = fused.reshape(-1, self.features.out_features)
        inputs = encoding.unsqueeze(1).expand(-1, steps, -1)
        hidden, _ = self.rnn(inputs, encoding.unsqueeze(0).contiguous())
        return self.head(hidden).reshape(*batch_shape, steps, self.action_dim), image_features

    def image_encoder(self) -> nn.Module:
        """The per-image encoder ``f``: pixels ``[*B, 3, H, W]`` -> features ``[*B, latent_dim]``."""
        return self.features.encoder

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        plan = self.plan(*(tensordict.get(key) for key in self.in_keys))
        action_key, plan_key = self.out_keys
        tensordict.set(plan_key, plan)
        tensordict.set(action_key, plan[..., 0, :].clamp(-1.0, 1.0))
        return tensordict
