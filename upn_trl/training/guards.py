"""Guarded updates: an update with a non-finite loss or gradient is skipped; too many in a row stop the run."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from upn_trl.cli import RunStoppedError


class TrainingDivergedError(RunStoppedError):
    """``trainer.max_skipped_updates`` consecutive updates had a non-finite loss or gradient."""


def update_is_finite(losses: TensorDictBase, grad_norm: torch.Tensor) -> bool:
    """Whether an update may be applied: every entry of the loss module's output (the imitation loss
    and the planning-loss diagnostics, which a non-finite latent makes non-finite too) and the total
    gradient norm (``clip_grad_norm_``'s return value, non-finite if any gradient is) are finite.

    One ``torch.isfinite(...).all()`` over a handful of scalars: a single host sync per update.

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> update_is_finite(TensorDict({"loss_imitation": torch.tensor(0.5)}), torch.tensor(1.0))
        True
        >>> update_is_finite(TensorDict({"loss_imitation": torch.tensor(0.5)}), torch.tensor(float("nan")))
        False
    """
    values = [value.detach().reshape(-1).float() for value in losses.values(include_nested=True, leaves_only=True)]
    values.append(grad_norm.detach().reshape(-1).float())
    return bool(torch.isfinite(torch.cat(values)).all())
