"""The learning-rate schedule, a pure function of the update index (nothing to save on resume)."""
from __future__ import annotations

import math

from omegaconf import DictConfig


def learning_rate(trainer_cfg: DictConfig, update: int) -> float:
    """The learning rate for ``update``: a linear warm-up over ``warmup_updates``, then ``lr`` held
    (``lr_schedule=constant``, the paper's) or decayed along a half cosine to
    ``final_lr_ratio * lr`` at ``total_updates`` (``lr_schedule=cosine``).

    A pure function of the update index, like the sampler, so a resumed run continues the schedule
    with no scheduler state to save (a resume that changes ``total_updates`` stretches the cosine).

    Examples:
        >>> from omegaconf import OmegaConf
        >>> t = OmegaConf.create({"lr": 1.0, "lr_schedule": "cosine", "warmup_updates": 10,
        ...                       "final_lr_ratio": 0.0, "total_updates": 110})
        >>> [round(learning_rate(t, u), 3) for u in (0, 9, 10, 60, 110)]
        [0.1, 1.0, 1.0, 0.5, 0.0]
    """
    lr = float(trainer_cfg.lr)
    warmup = int(trainer_cfg.warmup_updates)
    if update < warmup:
        return lr * (update + 1) / warmup
    if trainer_cfg.lr_schedule == "constant":
        return lr
    final = lr * float(trainer_cfg.final_lr_ratio)
    progress = min(1.0, (update - warmup) / max(1, int(trainer_cfg.total_updates) - warmup))
    return final + (lr - final) * 0.5 * (1.0 + math.cos(math.pi * progress))
