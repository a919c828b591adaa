"""The pixel encoder f_phi of UPN (supplementary, "Encoder f_phi")."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import nn

from upn_trl.modules.blocks import FCLayerNormSwish

#: (out_channels, kernel, stride) of the paper's conv stack, VALID padding, swish after each.
PAPER_CONV_LAYERS: tuple[tuple[int, int, int], ...] = ((32, 8, 4), (64, 4, 2), (64, 3, 1), (16, 2, 1))


def conv_output_size(image_size: int, layers: Sequence[tuple[int, int, int]] = PAPER_CONV_LAYERS) -> int:
    """Spatial side of the conv stack's output for a square ``image_size`` input (VALID padding).

    Returns a value < 1 when the image is too small for the stack.
    """
    side = image_size
    for _, kernel, stride in layers:
        side = (side - kernel) // stride + 1 if side >= kernel else 0
    return side


def min_image_size(layers: Sequence[tuple[int, int, int]] = PAPER_CONV_LAYERS) -> int:
    """Smallest square image the conv stack accepts (44 for the paper's stack)."""
    size = 1
    while conv_output_size(size, layers) < 1:
        size += 1
    return size


class ConvEncoder(nn.Module):
    """Encodes images into ``latent_dim`` features: the paper's four VALID convolutions with swish,
    then two FC + LayerNorm + swish layers. Pixels are scaled by 1/255 and nothing else (the paper
    avoids input normalisation so the features transfer to new tasks).

    Args:
        image_size (int): side of the square input images (84 in the paper). Must be at least
            :func:`min_image_size` (44).
        latent_dim (int): output features (128).
        in_channels (int): image channels (3).
        conv_layers: ``(out_channels, kernel, stride)`` per conv layer.
        coord_channels (bool): append two constant channels holding each pixel's x and y in
            [-1, 1] (CoordConv, Liu et al. 2018) so the convolutions can tell where things are.
            Not in the paper; a prototype here placed goals more precisely with it.

    Shapes:
        pixels ``[*batch, C, H, W]`` uint8 (or float already in [0, 255]) -> ``[*batch, latent_dim]``.

    Examples:
        >>> import torch
        >>> enc = ConvEncoder(image_size=64)
        >>> enc(torch.zeros(2, 3, 64, 64, dtype=torch.uint8)).shape
        torch.Size([2, 128])
    """

    def __init__(
        self,
        image_size: int = 84,
        latent_dim: int = 128,
        in_channels: int = 3,
        conv_layers: Sequence[tuple[int, int, int]] = PAPER_CONV_LAYERS,
        coord_channels: bool = False,
    ):
        super().__init__()
        side = conv_output_size(image_size, conv_layers)
        if side < 1:
            raise ValueError(
                f"image_size={image_size} is too small for the encoder's conv stack "
                f"(needs at least {min_image_size(conv_layers)} pixels)"
            )
        self.image_size = image_size
        self.in_channels = in_channels
        self.latent_dim = latent_dim
        self.coord_channels = coord_channels
        if coord_channels:
            axis = torch.linspace(-1.0, 1.0, image_size)
            self.register_buffer("coords", torch.stack(torch.meshgrid(axis, axis, indexing="xy")), persistent=False)
        convs: list[nn.Module] = []
        channels = in_channels + (2 if coord_channels else 0)
        for out_channels, kernel, stride in conv_layers:
            convs += [nn.Conv2d(channels, out_channels, kernel, stride), nn.SiLU()]
            channels = out_channels
        # NHWC ("channels_last") weights and activations: oneDNN's CPU convolutions run forward and
        # backward about 1.4x faster in it than in NCHW at the paper's sizes; the values are the same.
        self.convs = nn.Sequential(*convs).to(memory_format=torch.channels_last)
        flat = channels * side * side
        self.fc = nn.Sequential(FCLayerNormSwish(flat, latent_dim), FCLayerNormSwish(latent_dim, latent_dim))

    def check_pixels(self, pixels: torch.Tensor, name: str = "pixels") -> None:
        """Raises a ``ValueError`` naming the mismatch when ``pixels`` is not ``[*, C, H, W]``
        at this encoder's size, uint8 or floating point."""
        expected = (self.in_channels, self.image_size, self.image_size)
        if pixels.dim() < 3 or tuple(pixels.shape[-3:]) != expected:
            raise ValueError(
                f"{name} must have shape [..., {expected[0]}, {expected[1]}, {expected[2]}] "
                f"(channels first), got {list(pixels.shape)}"
            )
        if pixels.dtype != torch.uint8 and not pixels.dtype.is_floating_point:
            raise ValueError(f"{name} must be uint8 (or float in [0, 255]), got dtype {pixels.dtype}")

    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        self.check_pixels(pixels)
        batch_shape = pixels.shape[:-3]
        dtype = self.fc[0][0].weight.dtype
        # to NHWC before the cast: on uint8 that copy moves a quarter of the bytes (and none for the
        # renderer's images, already NHWC)
        images = pixels.reshape(-1, *pixels.shape[-3:]).contiguous(memory_format=torch.channels_last)
        images = images.to(dtype) / 255.0
        if self.coord_channels:
            images = torch.cat([images, self.coords.to(dtype).expand(images.shape[0], -1, -1, -1)], dim=1)
        features = self.convs(images.contiguous(memory_format=torch.channels_last)).flatten(1)
        return self.fc(features).reshape(*batch_shape, self.latent_dim)


class FrozenImageEncoder(nn.Module):
    """A trained image encoder as a fixed feature map: eval mode, no parameter requires grad, and
    ``train()`` leaves it in eval mode (a parent module switching to training, e.g. a transform
    inside a collector, cannot turn dropout or normalisation statistics back on).

    What :func:`upn_trl.checkpoint.load_encoder` returns, for any model's checkpoint.

    Args:
        encoder (nn.Module): pixels ``[*B, C, H, W]`` (uint8, or float in [0, 255]) -> ``[*B, D]``.
        image_size (int): the side of the images it was trained on.
        feature_dim (int): D.

    Examples:
        >>> import torch
        >>> frozen = FrozenImageEncoder(ConvEncoder(48), image_size=48, feature_dim=128)
        >>> frozen(torch.zeros(2, 5, 3, 48, 48, dtype=torch.uint8)).shape
        torch.Size([2, 5, 128])
        >>> any(p.requires_grad for p in frozen.parameters())
        False
    """

    def __init__(self, encoder: nn.Module, image_size: int, feature_dim: int):
        super().__init__()
        self.encoder = encoder
        self.image_size = int(image_size)
        self.feature_dim = int(feature_dim)
        self.encoder.requires_grad_(False)
        super().train(False)

    def train(self, mode: bool = True) -> "FrozenImageEncoder":
        return super().train(False)

    def forward(self, pixels: torch.Tensor) -> torch.Tensor:
        if pixels.dim() < 3 or tuple(pixels.shape[-2:]) != (self.image_size, self.image_size):
            raise ValueError(
                f"pixels must have shape [..., 3, {self.image_size}, {self.image_size}] (channels first), "
                f"got {list(pixels.shape)}"
            )
        return self.encoder(pixels)
