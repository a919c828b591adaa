"""One PPO iteration's pieces: the learning-rate and clip schedule, the update (GAE, then epochs of
shuffled minibatches of TorchRL's ``ClipPPOLoss``), and the metrics of the episodes collected."""
from __future__ import annotations

import math

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase
from torchrl.objectives.value import GAE

def episode_metrics(batch: TensorDictBase) -> dict[str, float]:
    """The training metrics of the episodes that ended in ``batch`` (none: ``{}``)."""
    done = batch["next", "done"].squeeze(-1)
    if not bool(done.any()):
        return {}
    return {
        "train/success_rate": float(batch["next", "success"].squeeze(-1)[done].float().mean()),
        "train/episode_reward": float(batch["next", "episode_reward"].squeeze(-1)[done].mean()),
        "train/final_distance": float(batch["next", "goal_distance"].squeeze(-1)[done].mean()),
        "train/episodes": float(done.sum()),
    }


def anneal(cfg: DictConfig, optimizer, loss_module, iteration: int, iterations: int) -> dict[str, float]:
    """Set this iteration's learning rate and clip range: constant, or (``ppo.schedule: linear``,
    PPO1's) both scaled by ``1 - iteration / iterations``. A function of the iteration alone, so a
    resumed run continues the schedule."""
    fraction = 1.0 - iteration / iterations if cfg.ppo.schedule == "linear" else 1.0
    for group in optimizer.param_groups:
        group["lr"] = cfg.ppo.lr * fraction
    loss_module.clip_epsilon.fill_(cfg.loss.clip_epsilon * fraction)
    return {"train/lr": cfg.ppo.lr * fraction, "train/clip_epsilon": cfg.loss.clip_epsilon * fraction}


def ppo_update(batch: TensorDictBase, loss_module, advantage: GAE, optimizer, *, epochs: int,
               minibatch_size: int, max_grad_norm: float | None) -> dict[str, float]:
    """GAE on the batch, then ``epochs`` passes of shuffled minibatches (global torch RNG)."""
    with torch.no_grad():
        advantage(batch)
    flat = batch.reshape(-1)
    sums: dict[str, float] = {}
    count = 0
    for _ in range(epochs):
        order = torch.randperm(flat.shape[0])
        for start in range(0, flat.shape[0], minibatch_size):
            losses = loss_module(flat[order[start:start + minibatch_size]])
            total = sum(value for key, value in losses.items() if key.startswith("loss_"))
            optimizer.zero_grad(set_to_none=True)
            total.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(loss_module.parameters(), max_grad_norm or math.inf)
            optimizer.step()
            for key, value in losses.items():
                if value.numel() == 1:
                    sums[key] = sums.get(key, 0.0) + float(value.detach())
            sums["grad_norm"] = sums.get("grad_norm", 0.0) + float(grad_norm)
            count += 1
    return {f"train/{key}": value / count for key, value in sums.items()}
