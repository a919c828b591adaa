"""Validators of the single-run entry points: train, evaluate, collect, experts, show, train_rl.

Each runs its entry point's schema (:mod:`upn_trl.config_checks.schemas`: keys and ranges), then
what no single field can say: the arguments of the default components inside the free-form
``_target_`` sections, targets that import, and the rules that span several keys.
"""
from __future__ import annotations

from hydra.utils import get_object
from omegaconf import DictConfig

from upn_trl.config_checks.fields import check_schema
from upn_trl.config_checks.schemas import CollectConfig, EvaluateConfig, ExpertsConfig, ShowConfig, TrainConfig, TrainRLConfig
from upn_trl.config_checks.values import ConfigError, _ABSENT, _bool, _choice, _get, _int, _number, _step_sizes, _target
from upn_trl.envs import task_spec
from upn_trl.envs.tasks import TASK_NAMES
from upn_trl.modules.planners.gdp import GOAL_TARGETS
from upn_trl.modules.planners.gdp_planner import EVALUATE_OVERRIDES, PLAN_IMPLS
from upn_trl.objectives.auxiliary import METRIC_REFERENCES, METRIC_SCALES
from upn_trl.rewards.latent_distance import LATENT_DISTANCES


def _planner(cfg, prefix: str = "planner") -> None:
    """The default planner's arguments; the trainer reads ``planning_horizon`` whatever the target."""
    _int(cfg, f"{prefix}.planning_horizon", min=1)
    _int(cfg, f"{prefix}.optim_steps", min=1, required=False)
    _step_sizes(cfg, f"{prefix}.step_sizes")
    _number(cfg, f"{prefix}.huber_delta", gt=0, required=False)
    _number(cfg, f"{prefix}.grad_clip", gt=0, nullable=True, required=False)
    _bool(cfg, f"{prefix}.warm_start", required=False)
    _number(cfg, f"{prefix}.init_scale", ge=0, required=False)
    _int(cfg, f"{prefix}.restarts", min=1, required=False)
    _number(cfg, f"{prefix}.restart_scale", ge=0, required=False)
    _number(cfg, f"{prefix}.plan_bound", gt=0, nullable=True, required=False)
    _choice(cfg, f"{prefix}.goal_target", GOAL_TARGETS, required=False)
    _bool(cfg, f"{prefix}.learn_step_sizes", required=False)
    _choice(cfg, f"{prefix}.impl", sorted(PLAN_IMPLS), required=False)


def _trainable_planner(cfg) -> None:
    """Training differentiates through ``planner.plan(...)``: the target must be a planner class
    (a :class:`~upn_trl.modules.planners.Planner`), not a test-time policy (``planner=cem``)."""
    _target(cfg, "planner")
    target_name = _get(cfg, "planner._target_")
    target = get_object(target_name)
    if not (isinstance(target, type) and callable(getattr(target, "plan", None))):
        raise ConfigError(f"planner._target_={target_name!r}: training differentiates through a planner's "
                          f"plan(...), which this one has not; it plans at test time: python -m upn_trl.evaluate "
                          f"checkpoint=... planner=<name>")


def _model(cfg) -> None:
    """The sizes the shipped models (UPN, RIL, AIL, VAE) take, where the model has them."""
    for key in ("latent_dim", "action_embed_dim", "bias_transform_dim", "hidden_dim", "planning_horizon"):
        _int(cfg, f"model.{key}", min=1, required=False)
    _bool(cfg, "model.coord_channels", required=False)
    _number(cfg, "loss.kl_weight", ge=0, required=False)
    _number(cfg, "loss.first_action_weight", gt=0, required=False)
    _choice(cfg, "loss.metric_scale", METRIC_SCALES, required=False)
    _choice(cfg, "loss.metric_reference", METRIC_REFERENCES, required=False)
    robots = _get(cfg, "model.robots", required=False)
    if robots is not _ABSENT:  # a multi-robot model: a head per listed task, the images of env.task's kind
        from upn_trl.envs import IMITATION_TASK_NAMES

        if not isinstance(robots, list) or not robots or len(set(map(str, robots))) != len(robots):
            raise ConfigError(f"model.robots={robots!r}: expected a list of distinct task names, one per robot")
        unknown = [robot for robot in robots if robot not in IMITATION_TASK_NAMES]
        if unknown:
            raise ConfigError(f"model.robots: unknown task {unknown[0]!r}; known tasks: {', '.join(IMITATION_TASK_NAMES)}")
        if _get(cfg, "env.task") not in robots:
            raise ConfigError(f"env.task={_get(cfg, 'env.task')}: must be one of model.robots ({', '.join(robots)}): "
                              f"its images' size and renderer are every robot's")


def validate_train_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.train`` config (``configs/upn_*.yaml``).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    _trainable_planner(cfg)  # first: a test-time planner (planner=cem) leaves eval.plan_steps null
    check_schema(cfg, TrainConfig)
    _planner(cfg)
    # Training plans over demonstration sub-sequences, and a demonstration is one of the task's
    # episodes: a longer horizon would only ever be padding. (At test time MPC replans every step, so
    # a plan may outrun a shorter eval.max_episode_steps.)
    horizon, task = _get(cfg, "planner.planning_horizon"), _get(cfg, "env.task")
    episode = task_spec(task).max_episode_steps
    if horizon > episode:
        raise ConfigError(f"planner.planning_horizon={horizon}: longer than an episode of {task} ({episode} steps, "
                          f"the demonstrations' length); the plan's tail would only ever be padding")
    if (_get(cfg, "loss.metric_reference", required=False) == "position" and _get(cfg, "loss.metric_weight", required=False)
            and task not in TASK_NAMES):
        raise ConfigError(f"loss.metric_reference=position: {task} has no robot position to measure (a planar task's "
                          f"robot centre or end effector); use metric_reference=pose")
    _model(cfg)
    for section in ("model", "planner", "loss", "logger"):
        _target(cfg, section)


def validate_evaluate_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.evaluate`` config (``configs/evaluate.yaml``).

    The checkpoint's existence and integrity are checked when it is loaded.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    check_schema(cfg, EvaluateConfig)
    if _get(cfg, "planner", required=False) not in (_ABSENT, None):  # planner=<name>: a config of the group
        _target(cfg, "planner")
        for key in ("planning_horizon", "optim_steps", "num_candidates", "top_k"):
            _int(cfg, f"planner.{key}", min=1, nullable=True, required=False)
        _number(cfg, "planner.huber_delta", gt=0, nullable=True, required=False)
        candidates, top_k = (_get(cfg, f"planner.{key}", required=False) for key in ("num_candidates", "top_k"))
        if isinstance(candidates, int) and isinstance(top_k, int) and top_k > candidates:
            raise ConfigError(f"planner.top_k={top_k}: must be <= planner.num_candidates ({candidates})")
        _choice(cfg, "planner.impl", sorted(PLAN_IMPLS), required=False)
        _choice(cfg, "planner.goal_target", GOAL_TARGETS, required=False)
        for key in EVALUATE_OVERRIDES:  # overrides of a GDP planner's keys
            if _get(cfg, key) is not None and _get(cfg, f"planner.{key}", required=False) is _ABSENT:
                raise ConfigError(f"{key}={_get(cfg, key)}: the chosen planner ({_get(cfg, 'planner._target_')}) "
                                  f"takes no {key}")


def validate_collect_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.collect`` config (``configs/collect_*.yaml``).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    check_schema(cfg, CollectConfig)


def validate_experts_config(cfg: DictConfig) -> None:
    """Checks the composed ``python -m upn_trl.envs.experts`` config (``configs/experts.yaml``).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    check_schema(cfg, ExpertsConfig)


def validate_show_config(cfg: DictConfig) -> None:
    """Checks the composed ``python -m upn_trl.envs.show`` config (``configs/show.yaml``).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    check_schema(cfg, ShowConfig)


def validate_train_rl_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.train_rl`` config (``configs/ppo_*.yaml``).

    The ``reward.transform``, ``agent``, ``loss`` and ``logger`` sections take whatever arguments
    their ``_target_`` takes; their targets must import. A latent reward's checkpoint is checked
    when it is loaded (missing / corrupt / other image size: one line, exit status 2).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    check_schema(cfg, TrainRLConfig)
    keys = _get(cfg, "reward.policy_observation_keys", required=False)
    if keys not in (_ABSENT, None) and (not isinstance(keys, list) or not keys or not all(isinstance(key, str) and key for key in keys)):
        raise ConfigError(f"reward.policy_observation_keys={list(keys)}: must be a non-empty list of observation keys "
                          "(null: joint_state)")
    _number(cfg, "reward.transform.huber_delta", gt=0, required=False)
    _choice(cfg, "reward.transform.distance", LATENT_DISTANCES, required=False)
    _number(cfg, "reward.transform.distance_power", gt=0, required=False)
    _number(cfg, "reward.transform.sigma", gt=0, required=False)
    if _get(cfg, "ppo.frames_per_batch") % _get(cfg, "ppo.num_envs"):
        raise ConfigError(f"ppo.frames_per_batch={_get(cfg, 'ppo.frames_per_batch')}: must be a multiple of "
                          f"ppo.num_envs ({_get(cfg, 'ppo.num_envs')})")
    if _get(cfg, "ppo.num_envs") % _get(cfg, "ppo.workers"):
        raise ConfigError(f"ppo.workers={_get(cfg, 'ppo.workers')}: must divide ppo.num_envs "
                          f"({_get(cfg, 'ppo.num_envs')}), each worker steps as many envs")
    for section in ("reward.transform", "agent", "loss", "logger"):
        _target(cfg, section)
    if _get(cfg, "reward.curriculum", required=False) not in (_ABSENT, None):
        _target(cfg, "reward.curriculum")
        _number(cfg, "reward.curriculum.bonus", ge=0, required=False)
        _int(cfg, "reward.curriculum.decay_frames", min=1, required=False)
