"""Which tensor of a model, an optimiser or a state dict is not finite: the check behind the
training guards (:mod:`upn_trl.training.guards`) and the refusal to publish a checkpoint that holds
NaN or inf (:func:`upn_trl.checkpoint.save_components`).

Examples:
    >>> import torch
    >>> first_nonfinite({"w": torch.ones(2), "b": torch.tensor([0.0, float("nan")])})
    'b'
    >>> first_nonfinite({"w": torch.ones(2), "step": torch.tensor(3)}) is None
    True
"""
from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

import torch


def named_tensors(value: Any, prefix: str = "", *, floating_only: bool = True) -> Iterator[tuple[str, torch.Tensor]]:
    """The floating-point tensors (all tensors with ``floating_only=False``) inside ``value`` (a
    tensor, a mapping, a list or tuple of them, as a module's or an optimiser's ``state_dict()`` is),
    with dotted names."""
    if isinstance(value, torch.Tensor):
        if not floating_only or value.is_floating_point() or value.is_complex():
            yield prefix, value
    elif isinstance(value, Mapping):
        for key, item in value.items():
            yield from named_tensors(item, f"{prefix}.{key}" if prefix else str(key), floating_only=floating_only)
    elif isinstance(value, (list, tuple)):
        for index, item in enumerate(value):
            yield from named_tensors(item, f"{prefix}.{index}" if prefix else str(index), floating_only=floating_only)


def first_nonfinite(value: Any) -> str | None:
    """The name of the first floating-point tensor of ``value`` with a NaN or an infinity, or None.

    The training loops call this after every update, so the common case is one fused reduction: the
    total norm of all the tensors is finite only if every entry is (an infinity or a NaN propagates
    through it). Only when it is not (a non-finite entry, or a sum of squares past float32's range)
    are the tensors checked one by one, which names the culprit or finds none.

    Examples:
        >>> import torch
        >>> first_nonfinite({"big": torch.full((4,), 3e30)}) is None   # its norm overflows; the entries are finite
        True
    """
    tensors = list(named_tensors(value))
    if not tensors:
        return None
    with torch.no_grad():
        if bool(torch.isfinite(torch.nn.utils.get_total_norm([t.detach() for _, t in tensors], foreach=True))):
            return None
        flags = torch.stack([torch.isfinite(t.detach()).all().to("cpu") for _, t in tensors])
        if bool(flags.all()):
            return None
        return tensors[int((~flags).nonzero()[0])][0]


def state_of(obj: Any) -> Any:
    """``obj.state_dict()`` for a module or an optimiser, else ``obj`` itself (plain dicts)."""
    state_dict = getattr(obj, "state_dict", None)
    return state_dict() if callable(state_dict) else obj
