"""The one building block the paper uses everywhere: fully connected, LayerNorm, swish."""

from __future__ import annotations

from torch import nn


class FCLayerNormSwish(nn.Sequential):
    """``swish(LayerNorm(W x + b))``, the paper's fully connected layer (supplementary, "UPN
    Architecture details"); ``swish(x) = x * sigmoid(x)`` is ``nn.SiLU``.

    Args:
        in_features (int): input size.
        out_features (int): output size.

    Examples:
        >>> import torch
        >>> FCLayerNormSwish(3, 8)(torch.zeros(5, 3)).shape
        torch.Size([5, 8])
    """

    def __init__(self, in_features: int, out_features: int):
        super().__init__(nn.Linear(in_features, out_features), nn.LayerNorm(out_features), nn.SiLU())
        self.in_features = in_features
        self.out_features = out_features
