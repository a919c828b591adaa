"""Builds the components named by a Hydra config, filling what the task determines.

A research fork swaps a component by pointing its config's ``_target_`` elsewhere; the sizes that
follow from the task (image size, joint-state and action dimensions) are filled here, in one place.

Two kinds of model config (``configs/model/``):

* a model the planner plans with: ``_target_`` builds plain networks (``upn_trl.modules.UPN``) and
  the ``planner`` config wraps them into the policy (``GDPPlannerModule``, or any
  :class:`~upn_trl.modules.planners.Planner` taking the model as ``model=``);
* a self-contained TensorDict module (``_target_`` a :class:`~tensordict.nn.TensorDictModuleBase`:
  the RIL and AIL policies, the VAE), used as it is; the ``planner`` config does not apply.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from hydra.utils import get_object, instantiate
from omegaconf import DictConfig, OmegaConf
from tensordict.nn import TensorDictModuleBase
from torch import nn

from upn_trl.envs import task_spec
from upn_trl.modules import min_image_size
from upn_trl.modules.multi_robot import MultiRobotModel, MultiRobotPlanner, takes_encoder
from upn_trl.modules.planners import Planner


def task_dims(task: str, image_size: int) -> dict[str, int]:
    """The model sizes a task fixes: ``image_size``, ``joint_state_dim``, ``pose_dim`` (the joint
    state's leading configuration part) and ``action_dim``.

    Raises:
        ValueError: for an unknown task or an image too small for the encoder.
    """
    spec = task_spec(task)
    if image_size < min_image_size():
        raise ValueError(f"env.image_size={image_size} is too small for the encoder (needs at least {min_image_size()})")
    return {"image_size": int(image_size), "joint_state_dim": spec.joint_state_dim, "pose_dim": spec.pose_dim,
            "action_dim": spec.action_dim}


def _as_config(cfg: Mapping[str, Any] | DictConfig) -> DictConfig:
    return cfg if isinstance(cfg, DictConfig) else OmegaConf.create(dict(cfg))


def uses_planner(model_cfg) -> bool:
    """Whether the model config builds networks for a planner (UPN) rather than a self-contained
    TensorDict module (RIL, AIL, VAE); decided from its ``_target_`` without building it."""
    target = get_object(str(_as_config(model_cfg)["_target_"]))
    return not (isinstance(target, type) and issubclass(target, TensorDictModuleBase))


def model_name(model_cfg) -> str:
    """The short name of a model config's class (``upn``, ``ril``, ``ail``, ``vae``: its
    ``short_name`` attribute, else the lower-cased class name), used for result keys."""
    target = get_object(str(_as_config(model_cfg)["_target_"]))
    return str(getattr(target, "short_name", getattr(target, "__name__", "model").lower()))


def planner_name(planner_cfg) -> str:
    """The short name of a planner config's target (``gdp``, ``cem``, ``mppi``: its ``short_name``
    attribute, else its lower-cased name), used for result keys and file names."""
    target = get_object(str(_as_config(planner_cfg)["_target_"]))
    return str(getattr(target, "short_name", getattr(target, "__name__", "planner").lower()))


def robot_names(model_cfg) -> list[str] | None:
    """The robots (task names) of a multi-robot model config (``model.robots``), else None."""
    robots = _as_config(model_cfg).get("robots")
    return None if robots is None else [str(name) for name in robots]


def build_model(model_cfg, *, task: str, image_size: int) -> nn.Module:
    """Instantiates ``model_cfg`` with the task's sizes: the module a checkpoint stores the weights
    of. A config that lists robots (``model.robots``: task names) builds a
    :class:`~upn_trl.modules.MultiRobotModel` instead: the config's model once per robot, with
    that robot's sizes, all reading one shared encoder (or, for a model that takes no encoder, the
    VAE, one model for all of them)."""
    robots = robot_names(model_cfg)
    if robots is None:
        return instantiate(_as_config(model_cfg), **task_dims(task, image_size))
    one = OmegaConf.create({key: value for key, value in _as_config(model_cfg).items() if key != "robots"})
    sizes = {name: task_dims(name, image_size) for name in robots}
    if not takes_encoder(get_object(str(one["_target_"]))):
        return MultiRobotModel(sizes, lambda _, __: instantiate(one, **sizes[robots[0]]), image_size=int(image_size),
                               shared=True)
    return MultiRobotModel(sizes, lambda dims, encoder: instantiate(one, encoder=encoder, **dims),
                           image_size=int(image_size), latent_dim=int(one.get("latent_dim", 128)),
                           coord_channels=bool(one.get("coord_channels", False)))


def build_policy(model_cfg, planner_cfg, *, task: str, image_size: int, **planner_overrides) -> nn.Module:
    """The policy a model config describes: the planner (``planner_cfg``) around the model's networks
    for a planner-based model (UPN), else the model's own TensorDict module (RIL, AIL; a VAE is
    returned as it is, having no policy).

    Args:
        model_cfg: config with ``_target_`` and its sizes.
        planner_cfg: config with ``_target_`` (default ``upn_trl.modules.GDPPlannerModule``); unused,
            and may be None, for a self-contained model.
        task: task name, which fixes the joint-state and action sizes.
        image_size: side of the images.
        planner_overrides: replace planner arguments (e.g. ``optim_steps`` at test time).

    Raises:
        ValueError: ``planner_overrides`` for a model that has no planner.
    """
    if not uses_planner(model_cfg):
        if planner_overrides:
            raise ValueError(
                f"a {model_name(model_cfg)} model has no planner: {', '.join(sorted(planner_overrides))} does not apply"
            )
        return build_model(model_cfg, task=task, image_size=image_size)
    if planner_cfg is None:
        raise ValueError(f"a {model_name(model_cfg)} model needs a planner config")
    model = build_model(model_cfg, task=task, image_size=image_size)
    if isinstance(model, MultiRobotModel):  # one planner per robot's head
        return MultiRobotPlanner(model, lambda head: instantiate(_as_config(planner_cfg), model=head, **planner_overrides))
    return instantiate(_as_config(planner_cfg), model=model, **planner_overrides)


def build_planner(model_cfg, planner_cfg, *, task: str, image_size: int, **planner_overrides) -> Planner:
    """Instantiates the UPN (``model_cfg``) and the planner around it (``planner_cfg``); see
    :func:`build_policy` for the same with any model."""
    if not uses_planner(model_cfg):
        raise ValueError(f"a {model_name(model_cfg)} model has no planner")
    return build_policy(model_cfg, planner_cfg, task=task, image_size=image_size, **planner_overrides)


def trained_module(policy: nn.Module) -> nn.Module:
    """The module whose weights training changes and a checkpoint stores: a
    :class:`~upn_trl.modules.planners.Planner`'s ``model`` (the planner holds no weights of its
    own; a :class:`~upn_trl.modules.MultiRobotPlanner`'s, its multi-robot model), else the policy itself."""
    return policy.model if isinstance(policy, (Planner, MultiRobotPlanner)) else policy


def build_loss(loss_cfg, policy: nn.Module) -> nn.Module:
    """The loss module ``loss_cfg`` names, on ``policy``; for a multi-robot policy, one per robot's
    head (its planner, its RIL or AIL policy, the shared VAE) in a
    :class:`~upn_trl.objectives.MultiRobotLoss`."""
    if isinstance(policy, (MultiRobotModel, MultiRobotPlanner)):
        from upn_trl.objectives.multi_robot import MultiRobotLoss

        return MultiRobotLoss({name: instantiate(loss_cfg, head) for name, head in policy.heads.items()})
    return instantiate(loss_cfg, policy)
