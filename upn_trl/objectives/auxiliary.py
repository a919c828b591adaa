"""Auxiliary terms the imitation losses can add to their action loss (none is in the paper; each is
off at weight 0, the paper's setting).

* :func:`pose_loss`: read the robot's pose back from the image features ``f(o)`` with a linear head.
  The demonstrations store the joint state of every frame, so the pose shown by the current and
  the goal image is a free, dense target; it teaches the encoder to see the robot long before the
  action loss alone does (on the reacher, where the goal is a pose of a thin arm).
* :func:`rollout_pose_loss`: the same linear head reads the pose back from every latent the
  dynamics reach from ``x̂_t`` under the demonstration's actions, against the poses the expert
  actually reached. A dense, supervised target for the latent model (the arm's pose after each
  step), in the space where the planner compares with ``f(o_g)``; on the reacher it is what lets the
  dynamics learn the arm's motion at CPU budgets (README).
* :func:`latent_consistency_loss`: the latent dynamics rolled out from ``x̂_t`` under the
  demonstration's actions should reach the encoding of the frame they led to, ``f(o_{t+h})``: the
  planner's own objective, made dense (TD-MPC2 trains its latent model with such a consistency
  term, against a stop-gradient target).
* :func:`latent_metric_loss`: the distances between the image features of a batch's frames should
  be proportional to the distances between the poses they show. Trained by imitation alone, the
  reacher's latent distance is precise near the goal and saturates beyond about 1.5 rad of it
  (README, "RL"); this keeps it graded, so that a reward ``exp(-sigma * Huber(f(o_t), f(o_g)))``
  still ranks far poses.
"""
from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from upn_trl.modules.planners.gdp import rollout_latent
from upn_trl.objectives.reduction import masked_mean


def pose_loss(decoder: nn.Module, image_features: torch.Tensor, joint_state: torch.Tensor) -> torch.Tensor:
    """Mean squared error between ``decoder(f(o))`` ``[..., P]`` and the pose, the first ``P``
    entries of the joint state ``[..., S]`` of the same frames.

    Examples:
        >>> import torch
        >>> decoder = torch.nn.Linear(4, 2)
        >>> torch.nn.init.zeros_(decoder.weight); torch.nn.init.zeros_(decoder.bias)  # doctest: +ELLIPSIS
        Parameter...
        >>> float(pose_loss(decoder, torch.ones(3, 4), torch.tensor([[1.0, 1.0, 5.0]] * 3)))
        1.0
    """
    predicted = decoder(image_features)
    pose = joint_state[..., : predicted.shape[-1]].to(predicted.dtype)
    return (predicted - pose).pow(2).mean()


def rollout_pose_loss(
    decoder: nn.Module, dynamics: nn.Module, x0: torch.Tensor, expert_action: torch.Tensor, mask: torch.Tensor,
    next_joint_state: torch.Tensor,
) -> torch.Tensor:
    """Mean squared error, over the valid steps (``mask`` ``[B, T]``), between ``decoder`` applied to
    the latents ``x_1 .. x_T`` that ``dynamics`` reaches from ``x0`` ``[B, D]`` under the expert's
    actions ``[B, T, A]`` and the poses of ``next_joint_state`` ``[B, T, S]`` (its first ``P``
    entries, ``P`` the decoder's output size). Zero when no step is valid.

    Examples:
        >>> import torch
        >>> step = lambda x, a: x + a                     # latent = pose, actions move it
        >>> decoder = torch.nn.Identity()
        >>> actions = torch.ones(1, 3, 2)
        >>> poses = torch.tensor([[[1.0, 1.0], [2.0, 2.0], [9.0, 9.0]]])
        >>> float(rollout_pose_loss(decoder, step, torch.zeros(1, 2), actions, torch.tensor([[True, True, False]]), poses))
        0.0
    """
    latent, reached = x0, []
    for step in range(expert_action.shape[1]):
        latent = dynamics(latent, expert_action[:, step].to(x0.dtype))
        reached.append(latent)
    predicted = decoder(torch.stack(reached, 1))
    pose = next_joint_state[..., : predicted.shape[-1]].to(predicted.dtype)
    valid = mask.to(predicted.dtype)
    per_step = (predicted - pose).pow(2).mean(-1)
    return masked_mean((per_step * valid).sum(), valid.sum())


def latent_consistency_loss(
    dynamics: nn.Module,
    x0: torch.Tensor,
    expert_action: torch.Tensor,
    mask: torch.Tensor,
    target: torch.Tensor,
    valid: torch.Tensor,
    huber_delta: float,
) -> torch.Tensor:
    """Huber distance, averaged over latent dimensions and over the ``valid`` samples, between the
    latent reached from ``x0`` ``[B, D]`` under the expert's actions ``[B, T, A]`` (each sample over
    its own horizon, ``mask`` ``[B, T]``) and ``target`` ``[B, D]``, which gets no gradient.

    ``valid`` ``[B]`` marks the samples whose target frame the actions reach within the horizon
    (not those whose goal lies beyond it). Averaging over dimensions, rather than summing as the
    planning loss does, keeps the term on the scale of the action loss. Zero when no sample is valid.
    """
    reached = rollout_latent(dynamics, x0, expert_action.to(x0.dtype), mask)
    per_sample = F.huber_loss(reached, target.detach(), reduction="none", delta=huber_delta).mean(-1)
    weight = valid.to(per_sample.dtype)
    return masked_mean((per_sample * weight).sum(), weight.sum())


def pairwise_distances(points: torch.Tensor, eps: float = 1e-8) -> torch.Tensor:
    """The Euclidean distances between the rows of ``points`` ``[N, D]``, each pair once (the upper
    triangle, ``[N (N - 1) / 2]``). ``eps`` under the square root keeps the gradient finite for
    identical rows (a sample settled at its goal shows the goal's image).

    Examples:
        >>> import torch
        >>> pairwise_distances(torch.tensor([[0.0, 0.0], [3.0, 4.0], [0.0, 4.0]]), eps=0.0)
        tensor([5., 4., 3.])
    """
    first, second = torch.triu_indices(points.shape[0], points.shape[0], offset=1, device=points.device)
    return ((points[first] - points[second]).pow(2).sum(-1) + eps).sqrt()


#: How :func:`latent_metric_loss` compares a pair's two relative distances.
METRIC_SCALES = ("linear", "log")


def check_metric_scale(scale: str, name: str = "metric scale") -> str:
    """``scale`` if it is one of :data:`METRIC_SCALES`; else a ``ValueError`` naming ``name``."""
    if scale not in METRIC_SCALES:
        raise ValueError(f"{name} {scale!r}: expected one of {', '.join(METRIC_SCALES)}")
    return scale


#: What :func:`latent_metric_loss`'s reference distances are between (``ImitationLoss``'s ``metric_reference``).
METRIC_REFERENCES = ("pose", "position")


def check_metric_reference(reference: str, name: str = "metric reference") -> str:
    """``reference`` if it is one of :data:`METRIC_REFERENCES`; else a ``ValueError`` naming ``name``."""
    if reference not in METRIC_REFERENCES:
        raise ValueError(f"{name} {reference!r}: expected one of {', '.join(METRIC_REFERENCES)}")
    return reference


def latent_metric_loss(latents: torch.Tensor, poses: torch.Tensor, scale: str = "linear",
                       log_floor: float = 0.02) -> torch.Tensor:
    """Mean squared difference between the pairwise distances of ``latents`` ``[N, D]`` and those
    of ``poses`` ``[N, P]`` (the same frames), each divided by its own mean over the pairs: zero
    when the latent distances are proportional to the pose distances, at any scale, so the term
    neither shrinks nor grows the latent space (the planner's Huber loss sets its scale).

    ``scale="linear"`` compares the relative distances themselves, so the batch's many far pairs
    dominate and a near pair's error counts in proportion to its size. ``scale="log"`` compares
    ``log(relative distance + log_floor)``: every pair's *ratio* counts alike, near or far, so
    the term shapes the latent close to a pose (a goal) as much as across the batch. The floor
    keeps two frames of one pose (a sample settled at its goal) from dominating.

    Examples:
        >>> import torch
        >>> poses = torch.tensor([[0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
        >>> float(latent_metric_loss(torch.cat([3 * poses, torch.zeros(3, 2)], -1), poses)) < 1e-12
        True
        >>> float(latent_metric_loss(torch.eye(3), poses)) > 0.01   # every pair equally far
        True
        >>> float(latent_metric_loss(torch.cat([3 * poses, torch.zeros(3, 2)], -1), poses, scale="log")) < 1e-12
        True
    """
    check_metric_scale(scale)
    latent_distance = pairwise_distances(latents)
    pose_distance = pairwise_distances(poses.to(latents.dtype))
    relative_latent = latent_distance / latent_distance.mean()
    relative_pose = pose_distance / pose_distance.mean()
    if scale == "log":
        return ((relative_latent + log_floor).log() - (relative_pose + log_floor).log()).pow(2).mean()
    return (relative_latent - relative_pose).pow(2).mean()
