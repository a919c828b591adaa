"""Guarded updates: an update with a non-finite loss or gradient is skipped; too many in a row stop the
run; a step that leaves a parameter or the optimiser state non-finite stops it at once, before
anything is saved (:func:`first_nonfinite_state`)."""
from __future__ import annotations

import torch
from tensordict import TensorDictBase

from upn_trl.cli import RunStoppedError
from upn_trl.finite import first_nonfinite


class TrainingDivergedError(RunStoppedError):
    """``trainer.max_skipped_updates`` consecutive updates had a non-finite loss or gradient, or an
    optimiser step made the weights or the optimiser state non-finite."""


def first_nonfinite_state(module: torch.nn.Module, optimizer: torch.optim.Optimizer) -> str | None:
    """After an optimiser step: the first parameter (``model.<name>``) or optimiser state entry
    (``optimizer.state.<index>.<name>``, e.g. Adam's ``exp_avg_sq``) that is not finite, or None.

    A step from a finite loss and gradient can still overflow (a learning rate of 1e38, a squared
    gradient past float32's range); the loss and gradient checks of :func:`update_is_finite` cannot
    see it, and the next checkpoint would keep the poisoned weights.

    Examples:
        >>> import torch
        >>> layer = torch.nn.Linear(2, 1)
        >>> optimizer = torch.optim.SGD(layer.parameters(), lr=float("inf"))
        >>> layer(torch.ones(1, 2)).sum().backward(); optimizer.step()
        >>> first_nonfinite_state(layer, optimizer)
        'model.weight'
    """
    return first_nonfinite({"model": dict(module.named_parameters()), "optimizer": {"state": optimizer.state_dict()["state"]}})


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
