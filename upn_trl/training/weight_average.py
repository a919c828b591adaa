"""An exponential moving average of the trained weights, validated, kept and evaluated in their place."""
from __future__ import annotations

import copy

import torch

from upn_trl.builders import trained_module


class WeightAverage:
    """An exponential moving average of a policy's trained weights, kept in a second policy of the
    same config (so it validates, saves and plans like the trained one).

    ``update(k)`` after optimiser step ``k`` applies ``avg <- d avg + (1 - d) w`` with
    ``d = min(decay, (k + 1) / (k + 10))``: a short memory at first, so the average is not
    dominated by the random initial weights.
    """

    def __init__(self, policy, decay: float):
        self.policy = copy.deepcopy(policy).requires_grad_(False)
        self.trained_module = trained_module(self.policy)  # what a checkpoint stores of it
        self.decay = float(decay)
        self._trained = list(trained_module(policy).parameters())
        self._averaged = list(self.trained_module.parameters())

    @torch.no_grad()
    def update(self, step: int) -> None:
        decay = min(self.decay, (step + 1) / (step + 10))
        torch._foreach_lerp_(self._averaged, self._trained, 1.0 - decay)
