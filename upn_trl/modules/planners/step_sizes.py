"""The planner's step sizes learned with the model (Meta-SGD; not the paper's, whose are fixed)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

#: The attribute of the planned model that holds its learned schedule: the model is the module a
#: checkpoint stores and the trainer averages, so the schedule is saved, averaged and loaded with it.
MODEL_ATTRIBUTE = "plan_step_sizes"


class PlanStepSizes(nn.Module):
    """A step-size schedule ``α_0 .. α_{K-1}`` that training learns with the model: the outer loss
    back-propagates through each plan update ``â <- â - α_i clip(∇_â L_plan)`` into ``α_i``, as
    Meta-SGD (Li et al., 2017) learns the inner loop's learning rates with its initialisation.

    Kept as ``log α`` so that every step size stays positive. As the fixed schedule
    (:func:`~upn_trl.modules.planners.gdp.step_size_at`), update ``i`` takes ``α_min(i, K-1)``: a
    planner running more updates than ``K`` (MPC at 160) repeats the last learned value.

    Args:
        initial: the schedule's starting values (a planner's ``step_sizes``); their number is K.

    Examples:
        >>> sizes = PlanStepSizes([0.5, 0.25])
        >>> sizes().tolist()
        [0.5, 0.25]
    """

    def __init__(self, initial: Sequence[float]):
        super().__init__()
        if not initial or any(value <= 0 for value in initial):
            raise ValueError(f"step sizes must be a non-empty list of positive numbers, got {list(initial)}")
        self.log_step_sizes = nn.Parameter(torch.tensor([math.log(float(value)) for value in initial]))

    def forward(self) -> torch.Tensor:
        """The step sizes ``[K]``."""
        return self.log_step_sizes.exp()


def learned_step_sizes(model: nn.Module, initial: Sequence[float]) -> PlanStepSizes:
    """The learned schedule ``model`` holds (``model.plan_step_sizes``), added to it first, from
    ``initial`` and on the model's device and dtype, where it has none: every planner on one model
    then plans with, and trains, the same schedule, and a checkpoint built from the same config holds
    it. A model's existing schedule is kept whatever ``initial`` says (it is what was learned)."""
    sizes = getattr(model, MODEL_ATTRIBUTE, None)
    if sizes is None:
        reference = next(model.parameters(), None)
        sizes = PlanStepSizes(initial)
        if reference is not None:
            sizes = sizes.to(device=reference.device, dtype=reference.dtype)
        setattr(model, MODEL_ATTRIBUTE, sizes)
    elif not isinstance(sizes, PlanStepSizes):
        raise TypeError(f"{type(model).__name__}.{MODEL_ATTRIBUTE} is a {type(sizes).__name__}, not a PlanStepSizes")
    return sizes


def step_size_scalars(module: nn.Module) -> dict[str, float]:
    """The learned step sizes in ``module`` for the logger: ``{"step_size_<i>": α_i}``, prefixed
    by the path of each schedule's model below ``module`` (a multi-robot model's heads); empty for a
    fixed schedule."""
    scalars = {}
    for name, sizes in module.named_modules():
        if isinstance(sizes, PlanStepSizes):
            prefix = name.removesuffix(MODEL_ATTRIBUTE).replace(".", "/")
            scalars.update({f"{prefix}step_size_{i}": value for i, value in enumerate(sizes().tolist())})
    return scalars
