"""Running observation normalisation for the PPO networks, as in OpenAI baselines' PPO1.

PPO1's ``MlpPolicy`` standardises its input by a running mean and standard deviation
(``RunningMeanStd``) and clips the result to [-5, 5]; the learner updates the statistics from each
collected batch. :class:`RunningNorm` is that, as a module inside the actor's and the critic's MLP
(one instance shared by both), with its statistics as buffers: they travel with the weights to
collector workers and into checkpoints, so a resumed run normalises as the uninterrupted one.

Why not TorchRL's ``VecNorm`` transform: it updates inside the env while collecting, per worker
process, and its state lives outside the agent's ``state_dict``. Here the statistics change only
between iterations, in the learner: a batch is collected, and trained on, under one normalisation.
(PPO1 updates them before its epochs on the batch; here after, so that the batch's stored action
log-probabilities stay those of the network being trained.)
"""
from __future__ import annotations

from collections.abc import Sequence

import torch
from tensordict import TensorDictBase
from torch import nn


class RunningNorm(nn.Module):
    """``clamp((x - mean) / sqrt(var + eps), -clip, clip)`` with a running mean and variance of
    the inputs seen by :meth:`update` (all of them, equally weighted: Chan et al.'s parallel
    update, as PPO1's ``RunningMeanStd``).

    Args:
        in_keys: the observation keys whose concatenation this normalises (read by :meth:`update_from`).
        num_features: size of the concatenation.
        clip: bound of the normalised values (PPO1: 5).
        eps: added to the variance.

    Examples:
        >>> norm = RunningNorm(["joint_state"], 2)
        >>> norm.update(torch.tensor([[0.0, 10.0], [2.0, 30.0]]))
        >>> norm(torch.tensor([[1.0, 20.0]]))
        tensor([[0., 0.]])
    """

    def __init__(self, in_keys: Sequence[str], num_features: int, clip: float = 5.0, eps: float = 1e-8):
        super().__init__()
        if clip <= 0:
            raise ValueError(f"clip={clip}: must be > 0")
        self.in_keys = list(in_keys)
        self.clip, self.eps = float(clip), float(eps)
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("mean", torch.zeros(num_features, dtype=torch.float64))
        self.register_buffer("var", torch.ones(num_features, dtype=torch.float64))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        scale = torch.rsqrt(self.var + self.eps).to(x.dtype)
        return ((x - self.mean.to(x.dtype)) * scale).clamp(-self.clip, self.clip)

    @torch.no_grad()
    def update(self, x: torch.Tensor) -> None:
        """Take the rows of ``x`` ``[..., num_features]`` into the statistics."""
        x = x.reshape(-1, x.shape[-1]).to(torch.float64)
        n = x.shape[0]
        if n == 0:
            return
        batch_mean, batch_var = x.mean(0), x.var(0, unbiased=False)
        total = self.count + n
        delta = batch_mean - self.mean
        self.var.copy_((self.var * self.count + batch_var * n + delta.square() * self.count * n / total) / total)
        self.mean.add_(delta * n / total)
        self.count.copy_(total)

    def update_from(self, batch: TensorDictBase) -> None:
        """Take a collected batch's observations (``in_keys``, concatenated) into the statistics."""
        self.update(torch.cat([batch.get(key) for key in self.in_keys], dim=-1))


def update_observation_norms(module: nn.Module, batch: TensorDictBase) -> None:
    """Update every :class:`RunningNorm` inside ``module`` (each once, though actor and critic share it)."""
    seen = set()
    for norm in module.modules():
        if isinstance(norm, RunningNorm) and id(norm) not in seen:
            seen.add(id(norm))
            norm.update_from(batch)
