"""What the package's losses on demonstration batches share, as TorchRL's own losses share
``LossModule``'s key handling: the tensordict keys of a demonstration batch, settable with
``set_keys``, ``in_keys`` read off the keys a loss uses, no value estimator (the losses are offline
regressions, with nothing to bootstrap), and the pose-auxiliary argument check."""

from __future__ import annotations

from dataclasses import dataclass

from tensordict.utils import NestedKey
from torchrl.objectives.common import LossModule


@dataclass
class DemoBatchKeys:
    """The keys of a :class:`~upn_trl.data.DemoSampler` batch every image loss reads (a loss's own
    ``_AcceptedKeys`` extends it with the rest).

    Attributes:
        pixels: current image o_t. goal_pixels: goal image o_g. joint_state: s_t.
        expert_action: demonstrated actions ``[B, T, A]`` from ``t`` on. goal_joint_state: the goal
        frame's joint state (read only by the pose auxiliary loss).
    """

    pixels: NestedKey = "pixels"
    goal_pixels: NestedKey = "goal_pixels"
    joint_state: NestedKey = "joint_state"
    expert_action: NestedKey = "expert_action"
    goal_joint_state: NestedKey = "goal_joint_state"


class DemoLoss(LossModule):
    """Base of the losses on demonstration batches. A subclass defines ``_AcceptedKeys`` (a
    dataclass; ``default_keys = _AcceptedKeys``) and :meth:`used_keys`, the names of the fields it
    reads with its current settings; ``in_keys`` follows ``set_keys``."""

    def used_keys(self) -> list[str]:
        raise NotImplementedError

    @property
    def in_keys(self):
        return [getattr(self.tensor_keys, name) for name in self.used_keys()]

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass


def check_weight(weight: float, name: str) -> float:
    """A loss term's weight (``name``) as a float, if it is >= 0; else a ``ValueError`` naming it."""
    if weight < 0:
        raise ValueError(f"{name} must be >= 0, got {weight}")
    return float(weight)


def check_pose_weight(pose_weight: float, pose_decoder, name: str = "pose_weight") -> float:
    """A pose auxiliary's weight (``name``) as a float: >= 0, and > 0 only for a model with a pose decoder."""
    check_weight(pose_weight, name)
    if pose_weight and pose_decoder is None:
        raise ValueError(f"{name} > 0 needs a model with a pose decoder (model.pose_decoder=true)")
    return float(pose_weight)
