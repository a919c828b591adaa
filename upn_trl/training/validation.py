"""What training minimises and what validation compares checkpoints by, shared by every model's
training loop: the sum of a loss module's ``loss_*`` entries, the validation score, and a fixed
set of held-out batches scored with a seeded planner."""
from __future__ import annotations

import torch
from omegaconf import DictConfig
from tensordict import TensorDictBase

from upn_trl.data.multi_robot import demo_sampler


def total_loss(losses: TensorDictBase) -> torch.Tensor:
    """The quantity minimised: the sum of the loss module's ``loss_*`` entries (TorchRL's convention;
    UPN, RIL and AIL have one, ``loss_imitation``, returned as it is; the VAE two)."""
    terms = [value for key, value in losses.items() if str(key).startswith("loss_")]
    if not terms:
        raise ValueError(f"the loss module returned no loss_* entry (got {sorted(map(str, losses.keys()))})")
    return terms[0] if len(terms) == 1 else torch.stack(terms).sum()


def validation_score(losses: TensorDictBase) -> torch.Tensor:
    """What validation compares checkpoints by: the imitation loss where there is one (UPN, RIL,
    AIL: auxiliary ``loss_*`` terms train the model but do not choose it), else the sum
    (:func:`total_loss`, the VAE's)."""
    return losses["loss_imitation"] if "loss_imitation" in losses.keys() else total_loss(losses)


def validation_name(loss_module) -> str:
    """``val/loss_imitation`` for the imitation losses (UPN, RIL, AIL), ``val/loss`` for a sum."""
    terms = [key for key in loss_module.out_keys if str(key).startswith("loss_")]
    return "val/loss_imitation" if "loss_imitation" in terms else f"val/{terms[0]}" if len(terms) == 1 else "val/loss"


def validation_batches(dataset, cfg: DictConfig) -> list:
    """A fixed set of held-out batches (uniform horizons), the same at every validation (a
    multi-robot dataset's: one sub-batch per robot)."""
    sampler = demo_sampler(
        dataset.split("val"),
        batch_size=cfg.trainer.batch_size,
        max_horizon=cfg.planner.planning_horizon,
        image_size=cfg.env.image_size,
        curriculum_updates=0,
        poisson_rate=cfg.trainer.poisson_rate,
        seed=cfg.seed + 1,
        final_goal_fraction=cfg.trainer.final_goal_fraction,
        hold_fraction=cfg.trainer.hold_fraction,
    )
    return [sampler.sample(i) for i in range(cfg.trainer.val_batches)]


def validate(loss_module, batches, seed: int) -> float:
    """Mean :func:`validation_score` over the validation batches (the planner still needs
    gradients inside).

    The planner's random initial plans are drawn from ``seed`` inside a forked RNG, so the score is
    a function of the weights alone (comparable from one validation to the next, for keeping the
    best) and the training loop's random stream is left as it was."""
    with torch.random.fork_rng():
        torch.manual_seed(seed)
        losses = [float(validation_score(loss_module(batch)).detach()) for batch in batches]
    return sum(losses) / len(losses)
