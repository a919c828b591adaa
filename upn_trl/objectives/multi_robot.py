"""The loss of a model trained on several robots at once: each robot's own loss on its sub-batch,
averaged over the robots."""

from __future__ import annotations

from collections.abc import Mapping

import torch
from tensordict import TensorDict, TensorDictBase
from torch import nn
from torchrl.objectives.common import LossModule


class MultiRobotLoss(LossModule):
    """``L = (1 / R) Σ_r L_r(batch[r])``: robot ``r``'s loss (an
    :class:`~upn_trl.objectives.ImitationLoss` on its planner, for a
    :class:`~upn_trl.modules.MultiRobotUPN`) on its own sub-batch, so that each sample goes through
    its own robot's dynamics and projection while every robot's gradient reaches the shared encoder.
    The robots weigh equally, whatever their share of the batch.

    Args:
        losses: robot name -> its loss module (each returning ``loss_*`` entries and scalar
            diagnostics, as the one-robot losses do).

    Returns, from ``forward(batch)`` (``batch[name]``: robot ``name``'s demonstration batch): the
    robots' mean of every entry their losses return (``loss_imitation`` ...), and each robot's own
    imitation loss (for a loss without one, the VAE's, the sum of its ``loss_*`` entries) as the
    diagnostic ``<name>/loss`` (not a ``loss_*`` entry: it is in the mean already).
    """

    def __init__(self, losses: Mapping[str, nn.Module]):
        super().__init__()
        if not losses:
            raise ValueError("MultiRobotLoss needs at least one robot's loss")
        self.losses = nn.ModuleDict(dict(losses))

    @property
    def out_keys(self) -> list[str]:
        first = next(iter(self.losses.values()))
        return [*first.out_keys, *(f"{name}/loss" for name in self.losses)]

    @property
    def in_keys(self) -> list:
        return [(name, key) for name, loss in self.losses.items() for key in loss.in_keys]

    def used_keys(self) -> dict[str, list[str]]:
        """Robot name -> the fields its loss reads."""
        return {name: loss.used_keys() for name, loss in self.losses.items()}

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        missing = [name for name in self.losses if name not in tensordict.keys()]
        if missing:
            raise KeyError(f"the batch has no sub-batch for robot(s) {', '.join(missing)} "
                           f"(it has {', '.join(map(str, tensordict.keys()))})")
        outs = {name: loss(tensordict.get(name)) for name, loss in self.losses.items()}
        keys = list(next(iter(outs.values())).keys())
        out = {key: torch.stack([o.get(key) for o in outs.values()]).mean() for key in keys}
        for name, o in outs.items():
            own = o.get("loss_imitation", None)
            if own is None:
                own = sum(value for key, value in o.items() if str(key).startswith("loss_"))
            out[f"{name}/loss"] = own.detach()
        return TensorDict(out, [])

    def _forward_value_estimator_keys(self, **kwargs) -> None:
        pass
