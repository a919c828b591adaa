"""One model for several robots at once (the paper's "Transfer Across Robots", Sec. 5.2): one image
encoder ``f`` shared by every robot, and per robot its own head, trained jointly on all robots'
demonstrations. Any model config becomes one by listing the robots (``model.robots``, built by
:func:`upn_trl.builders.build_model`):

* UPN: per robot its own embodiment projection and latent dynamics ``g`` (the paper's multi-robot
  UPN), each planned with by its own planner (:class:`MultiRobotPlanner`);
* RIL, AIL: per robot its own fusing layers and action head (the paper's "multi-head" baselines);
* a model without robot-specific parts (the VAE): one model for every robot, trained on the union
  of their images.

The shared ``f`` is what transfers: its latent distance rewards a robot that no head was trained on
(a 5-link reacher, from a 3- and 4-link model). The heads differ in size (each robot's joint state
and action), so each sample goes through its own robot's head: a batch holds one sub-batch per
robot (:class:`~upn_trl.objectives.MultiRobotLoss`).
"""
from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping

from torch import nn

from upn_trl.modules.encoder import ConvEncoder


def takes_encoder(model_class: Callable) -> bool:
    """Whether a one-robot model takes its image encoder as ``encoder=`` (UPN, RIL, AIL), so that
    robots can share one; a model that does not (the VAE) is shared whole."""
    try:
        return "encoder" in inspect.signature(model_class).parameters
    except (TypeError, ValueError):
        return False


class _Heads:
    """``heads`` (an ``nn.ModuleDict``: robot name -> its module), looked up by robot name."""

    heads: nn.ModuleDict

    @property
    def robot_names(self) -> list[str]:
        return list(self.heads.keys())

    def head(self, name: str) -> nn.Module:
        """Robot ``name``'s module."""
        if name not in self.heads:
            raise KeyError(f"this model has no head for robot {name!r}; it has {', '.join(self.robot_names)}")
        return self.heads[name]


class MultiRobotModel(_Heads, nn.Module):
    """One one-robot model (a head) per robot, all reading one image encoder.

    Args:
        robots: robot (task) name -> its sizes: ``joint_state_dim``, ``action_dim``, ``pose_dim``.
        make_head: ``make_head(sizes, encoder)`` -> that robot's model, reading ``encoder`` (None for
            a model shared by every robot, which ``make_head`` builds once, with no robot's sizes).
        image_size, latent_dim, coord_channels: the shared encoder's (:class:`ConvEncoder`).
        shared: one model for every robot (its own encoder) instead of a head per robot.

    ``head(name)`` is robot ``name``'s model, used as the one-robot model would be (a planner plans
    with a UPN head; a RIL or AIL head is a policy). The shared encoder's weights appear in a
    ``state_dict`` under every head and are updated once by an optimiser (``parameters()`` lists a
    shared tensor once).

    Examples:
        >>> import torch
        >>> from upn_trl.modules import UPN
        >>> sizes = {"reacher3_fovg": {"joint_state_dim": 9, "action_dim": 3, "pose_dim": 6},
        ...          "reacher4_fovg": {"joint_state_dim": 12, "action_dim": 4, "pose_dim": 8}}
        >>> model = MultiRobotModel(sizes, lambda dims, encoder: UPN(image_size=48, encoder=encoder, **dims),
        ...                         image_size=48)
        >>> pixels = torch.zeros(2, 3, 48, 48, dtype=torch.uint8)
        >>> x0, x_goal = model.head("reacher4_fovg").encode(pixels, pixels, torch.zeros(2, 12))
        >>> x0.shape, model.head("reacher4_fovg").encoder is model.head("reacher3_fovg").encoder
        (torch.Size([2, 128]), True)
    """

    def __init__(self, robots: Mapping[str, Mapping[str, int]], make_head: Callable, *, image_size: int,
                 latent_dim: int = 128, coord_channels: bool = False, shared: bool = False):
        super().__init__()
        if len(robots) < 1:
            raise ValueError("a multi-robot model needs at least one robot")
        self.image_size = image_size
        self.shared = shared
        if shared:
            self.encoder = None
            one = make_head(None, None)
            self.heads = nn.ModuleDict({str(name): one for name in robots})
        else:
            self.encoder = ConvEncoder(image_size, latent_dim, coord_channels=coord_channels)
            self.heads = nn.ModuleDict({str(name): make_head(dict(sizes), self.encoder) for name, sizes in robots.items()})
        first = next(iter(self.heads.values()))
        self.short_name = getattr(first, "short_name", type(first).__name__.lower())

    def image_encoder(self) -> nn.Module:
        """The shared encoder ``f``: pixels ``[*B, 3, H, W]`` -> ``[*B, latent_dim]`` (the shared
        model's own, for a VAE)."""
        return next(iter(self.heads.values())).image_encoder()


class MultiRobotPlanner(_Heads, nn.Module):
    """One planner per robot of a :class:`MultiRobotModel` of UPN heads, each built by
    ``make_planner(head)`` (the training config's ``planner``): the policy that training,
    checkpoints and evaluation handle for a multi-robot UPN.

    Attributes:
        model: the :class:`MultiRobotModel` (what a checkpoint stores).
        heads: robot name -> its planner (the planners hold no weights of their own).
    """

    def __init__(self, model: MultiRobotModel, make_planner: Callable[[nn.Module], nn.Module]):
        super().__init__()
        self.model = model
        self.heads = nn.ModuleDict({name: make_planner(model.head(name)) for name in model.robot_names})


def robot_policies(policy: nn.Module, task: str) -> dict[str, nn.Module]:
    """``{robot task: the policy that acts for it}``: each head of a multi-robot model or planner,
    or ``{task: policy}`` for a one-robot ``policy`` trained on ``task``."""
    if isinstance(policy, (MultiRobotModel, MultiRobotPlanner)):
        return dict(policy.heads)
    return {task: policy}
