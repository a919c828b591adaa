"""The VAE's negative evidence lower bound on demonstration images."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from tensordict import TensorDict, TensorDictBase
from tensordict.utils import NestedKey

from upn_trl.modules.baselines.vae import VAE
from upn_trl.objectives.demo_loss import DemoLoss


class VAELoss(DemoLoss):
    """``L = Σ_pixels (ô - o/255)² + β · KL(q(z|o) || N(0, I))`` per image, averaged over the images
    of the batch (supplementary, "VAE Architecture Details": "we learn the decoder with a
    mean-squared-error loss"). The squared error is summed over pixels, the per-image Gaussian
    log-likelihood up to constants, so the KL term keeps its usual weight against it.

    A demonstration batch has two images per sample, the current and the goal image; both are
    reconstructed (``image_keys``), so the VAE sees every image the other models see.

    Args:
        vae (VAE): the model trained.
        kl_weight (float): β (1: the plain VAE).

    Returns, from ``forward``: ``loss_reconstruction`` and ``loss_kl`` (both minimised; the trainer
    sums the ``loss_*`` entries) and the detached diagnostic ``pixel_mse`` (per pixel, in [0, 1]²).

    Examples:
        >>> import torch
        >>> from tensordict import TensorDict
        >>> loss = VAELoss(VAE(image_size=48, latent_dim=16))
        >>> batch = TensorDict({"pixels": torch.zeros(2, 3, 48, 48, dtype=torch.uint8),
        ...                     "goal_pixels": torch.zeros(2, 3, 48, 48, dtype=torch.uint8)}, [2])
        >>> out = loss(batch)
        >>> (out["loss_reconstruction"] + out["loss_kl"]).backward()
    """

    @dataclass
    class _AcceptedKeys:
        """Configurable tensordict keys (change them with :meth:`set_keys`).

        Attributes:
            pixels: the current images. goal_pixels: the goal images (also reconstructed).
        """

        pixels: NestedKey = "pixels"
        goal_pixels: NestedKey = "goal_pixels"

    tensor_keys: _AcceptedKeys
    default_keys = _AcceptedKeys
    out_keys = ["loss_reconstruction", "loss_kl", "pixel_mse"]

    def __init__(self, vae: VAE, *, kl_weight: float = 1.0, pose_weight: float = 0.0):
        super().__init__()
        if pose_weight:
            raise ValueError("the VAE has no pose auxiliary: set model.pose_decoder=false loss.pose_weight=0")
        if kl_weight < 0:
            raise ValueError(f"kl_weight must be >= 0, got {kl_weight}")
        self.vae = vae
        self.kl_weight = float(kl_weight)

    def used_keys(self) -> list[str]:
        return ["pixels", "goal_pixels"]

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        keys = self.tensor_keys
        pixels = tensordict.get(keys.pixels)
        images = torch.cat([pixels.reshape(-1, *pixels.shape[-3:]),
                            tensordict.get(keys.goal_pixels).reshape(-1, *pixels.shape[-3:])])
        reconstruction, mean, log_var = self.vae.reconstruct(images)
        target = images.to(reconstruction.dtype) / 255.0
        squared_error = (reconstruction - target).pow(2).flatten(1)
        kl = -0.5 * (1 + log_var - mean.pow(2) - log_var.exp()).sum(-1)
        return TensorDict(
            {
                "loss_reconstruction": squared_error.sum(-1).mean(),
                "loss_kl": self.kl_weight * kl.mean(),
                "pixel_mse": squared_error.mean().detach(),
            },
            [],
        )
