"""The VAE feature space of the paper's reinforcement-learning comparisons (supplementary, "VAE
Architecture Details"): UPN's conv encoder, a 128-d Gaussian posterior, a deconvolutional decoder
with a sigmoid output, trained on the demonstration images."""

from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase
from torch import nn

from upn_trl.modules.blocks import FCLayerNormSwish
from upn_trl.modules.encoder import PAPER_CONV_LAYERS, ConvEncoder


class ConvDecoder(nn.Module):
    """The encoder's conv stack reversed: ``z -> FC -> [C, s, s] -> transposed convolutions -> sigmoid``.

    Each transposed convolution undoes one VALID convolution of :class:`ConvEncoder` (same kernel
    and stride, swish between them); its ``output_padding`` restores the side the convolution's
    floor division dropped, so the output is exactly ``image_size`` for any size the encoder
    accepts.

    Args:
        image_size (int): side of the images to produce.
        latent_dim (int): size of ``z``.
        hidden_dim (int): width of the FC layer before the reshape (128, as the encoder's).
        out_channels (int): image channels (3).
        conv_layers: the encoder's ``(out_channels, kernel, stride)`` per layer.

    Shapes:
        ``[*B, latent_dim]`` -> ``[*B, out_channels, image_size, image_size]`` in ``(0, 1)``.

    Examples:
        >>> import torch
        >>> ConvDecoder(48, latent_dim=8)(torch.zeros(2, 8)).shape
        torch.Size([2, 3, 48, 48])
    """

    def __init__(self, image_size: int, latent_dim: int = 128, hidden_dim: int = 128, out_channels: int = 3,
                 conv_layers: Sequence[tuple[int, int, int]] = PAPER_CONV_LAYERS):
        super().__init__()
        sides = [image_size]
        for _, kernel, stride in conv_layers:
            sides.append((sides[-1] - kernel) // stride + 1)
        if sides[-1] < 1:
            raise ValueError(f"image_size={image_size} is too small for the conv stack")
        channels = [out_channels] + [c for c, _, _ in conv_layers]
        self.image_size = image_size
        self.out_channels = out_channels
        self.start_shape = (channels[-1], sides[-1], sides[-1])
        self.fc = nn.Sequential(
            FCLayerNormSwish(latent_dim, hidden_dim),
            nn.Linear(hidden_dim, channels[-1] * sides[-1] * sides[-1]),
            nn.SiLU(),
        )
        deconvs: list[nn.Module] = []
        for i in reversed(range(len(conv_layers))):
            _, kernel, stride = conv_layers[i]
            padding = sides[i] - ((sides[i + 1] - 1) * stride + kernel)
            deconvs.append(nn.ConvTranspose2d(channels[i + 1], channels[i], kernel, stride, output_padding=padding))
            deconvs.append(nn.SiLU() if i > 0 else nn.Sigmoid())
        self.deconvs = nn.Sequential(*deconvs)

    def forward(self, latent: torch.Tensor) -> torch.Tensor:
        batch_shape = latent.shape[:-1]
        start = self.fc(latent.reshape(-1, latent.shape[-1])).reshape(-1, *self.start_shape)
        return self.deconvs(start).reshape(*batch_shape, self.out_channels, self.image_size, self.image_size)


class VAE(TensorDictModuleBase):
    """Variational auto-encoder on single images: ``q(z|o) = N(μ(f(o)), diag σ²(f(o)))`` with ``f``
    UPN's :class:`ConvEncoder`, ``p(o|z)`` a :class:`ConvDecoder` with a sigmoid output (pixels in
    ``[0, 1]``, the inputs scaled by 1/255).

    The feature space compared in the RL experiments is the posterior mean ``μ(f(o))``
    (:meth:`image_encoder`); ``forward`` writes it for ``pixels`` to ``feature_key``. It has no
    policy: ``upn_trl.train model=vae`` trains it (:class:`~upn_trl.objectives.VAELoss`) and skips
    the MPC evaluation.

    Args:
        image_size (int): side of the square images.
        latent_dim (int): size of the Gaussian posterior (128, the paper's) and of ``f``'s output.
        coord_channels (bool): CoordConv channels for the encoder (not in the paper).
        joint_state_dim, pose_dim, action_dim, joint_velocities: accepted so that every model builds
            from the same task sizes and recipe (:func:`upn_trl.builders.build_model`); a VAE reads
            images only and does not use them.
        pixels_key, feature_key: tensordict keys of ``forward``.

    Examples:
        >>> import torch
        >>> vae = VAE(image_size=48, latent_dim=16)
        >>> reconstruction, mean, log_var = vae.reconstruct(torch.zeros(2, 3, 48, 48, dtype=torch.uint8))
        >>> reconstruction.shape, mean.shape
        (torch.Size([2, 3, 48, 48]), torch.Size([2, 16]))
    """

    short_name = "vae"

    def __init__(
        self,
        image_size: int = 84,
        latent_dim: int = 128,
        coord_channels: bool = False,
        joint_state_dim: int | None = None,
        pose_dim: int | None = None,
        action_dim: int | None = None,
        pixels_key: str = "pixels",
        feature_key: str = "vae_mean",
        pose_decoder: bool = False,
        joint_velocities: bool = True,
    ):
        super().__init__()
        if pose_decoder:  # accepted so a recipe that turns it on for the imitation models composes with model=vae
            raise ValueError("the VAE has no pose auxiliary: set model.pose_decoder=false loss.pose_weight=0")
        self.image_size = image_size
        self.latent_dim = latent_dim
        self.encoder = ConvEncoder(image_size, latent_dim, coord_channels=coord_channels)
        self.posterior_mean = nn.Linear(latent_dim, latent_dim)
        self.posterior_log_var = nn.Linear(latent_dim, latent_dim)
        self.decoder = ConvDecoder(image_size, latent_dim, hidden_dim=latent_dim)
        self.in_keys = [pixels_key]
        self.out_keys = [feature_key]

    def posterior(self, pixels: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(μ, log σ²)``, each ``[*B, latent_dim]``, for pixels ``[*B, 3, H, W]``."""
        features = self.encoder(pixels)
        return self.posterior_mean(features), self.posterior_log_var(features)

    def reconstruct(self, pixels: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """``(reconstruction in (0, 1) [*B, 3, H, W], μ, log σ²)`` with ``z = μ + σ ε`` (reparameterised)."""
        mean, log_var = self.posterior(pixels)
        latent = mean + torch.randn_like(mean) * (0.5 * log_var).exp()
        return self.decoder(latent), mean, log_var

    def image_encoder(self) -> nn.Module:
        """The feature space: pixels ``[*B, 3, H, W]`` -> posterior mean ``[*B, latent_dim]``."""
        return nn.Sequential(self.encoder, self.posterior_mean)

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        tensordict.set(self.out_keys[0], self.posterior(tensordict.get(self.in_keys[0]))[0])
        return tensordict
