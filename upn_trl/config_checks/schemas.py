"""The typed config of every single-run entry point (the experiment runners': experiment_schemas.py), registered with Hydra's ConfigStore.

Each primary config names its schema first in its defaults list (``configs/upn_point.yaml``:
``- train_schema``), so Hydra composes the YAML *into* the dataclass: a key the schema has not
(``trainer.bacth_size=8``) or a value of the wrong type (``trainer.batch_size=abc``) fails at
composition, with the key in the message. The ranges sit beside the types, in each field
(:mod:`upn_trl.config_checks.fields`), and the entry points' validators
(:mod:`upn_trl.config_checks.entry_points`) run them, with the checks that span several keys.

The sections built from a ``_target_`` (``model``, ``planner``, ``loss``, ``logger``, a reward's
``transform``, ``agent``) are free-form mappings: they take whatever arguments their target takes,
so a research fork swaps one by a config line.

The values themselves live in the YAML, with the comments that say what each does; a field
without a default must be set there.

Examples:
    >>> from hydra import compose, initialize_config_dir
    >>> from upn_trl.config_path import config_dir
    >>> with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
    ...     cfg = compose("upn_point")
    >>> type(OmegaConf.to_object(cfg.trainer)).__name__
    'TrainerConfig'
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf  # noqa: F401  (the doctest)

from upn_trl.config_checks.experiment_schemas import EXPERIMENT_SCHEMAS
from upn_trl.config_checks.fields import choice, env_name, flag, integer, number, section, task_name, text
from upn_trl.envs import SPLITS
from upn_trl.envs.render import BACKENDS
from upn_trl.modules import min_image_size
from upn_trl.modules.planners.gdp_planner import PLAN_IMPLS

# ------------------------------------------------------------------ sections shared by the training CLIs


@dataclass
class EnvConfig:
    """``configs/env/*.yaml``: the task and how its observations are drawn."""

    task: str = task_name()
    image_size: int = integer(min=min_image_size())
    renderer: str = choice(BACKENDS)
    max_episode_steps: int = integer(min=1)


@dataclass
class RLEnvConfig(EnvConfig):
    """An env config for PPO: any task ``make_env`` builds, the ant's (``env=ant_point_arena``)
    included; the imitation entry points keep the planar tasks, which have demonstrations."""

    task: str = env_name()


# ------------------------------------------------------------------ python -m upn_trl.train


@dataclass
class DataConfig:
    """The demonstrations a training run collects (if missing) and reads."""

    num_demos: int = integer(min=1)
    num_val_demos: int = integer(min=1)  # validation needs held-out demos
    seed: int = integer(min=0)
    dir: str = text()
    workers: int = integer(min=1)


@dataclass
class TrainerConfig:
    """``configs/trainer/*.yaml``: the outer loop (:mod:`upn_trl.training`)."""

    batch_size: int = integer(min=1)
    lr: float = number(gt=0)
    lr_schedule: str = choice(("constant", "cosine"))
    warmup_updates: int = integer(min=0)
    final_lr_ratio: float = number(ge=0, le=1)
    ema_decay: Optional[float] = number(ge=0, le=0.99999, nullable=True)
    max_grad_norm: Optional[float] = number(gt=0, nullable=True)
    total_updates: int = integer(min=1)
    val_every: int = integer(min=1)
    val_batches: int = integer(min=1)
    curriculum_updates: int = integer(min=0)
    poisson_rate: float = number(ge=0)
    final_goal_fraction: float = number(ge=0, le=1)
    hold_fraction: float = number(ge=0, le=1)
    log_every: int = integer(min=1)
    checkpoint_every_s: float = number(gt=0)
    max_skipped_updates: int = integer(min=1)
    num_threads: int = integer(min=1)
    adapt_threads: bool = flag()


@dataclass
class TrainEvalConfig:
    """The MPC evaluation that ends a training run."""

    episodes: int = integer(min=1)
    seed: int = integer(min=0)
    max_episode_steps: int = integer(min=1)
    plan_steps: int = integer(min=0)
    gif_episodes: int = integer(min=0)


@dataclass
class TrainConfig:
    """``python -m upn_trl.train`` (``configs/upn_*.yaml``)."""

    name: str = text()
    seed: int = integer(min=0)
    out_dir: str = text()
    data: DataConfig = field(default_factory=DataConfig)
    eval: TrainEvalConfig = field(default_factory=TrainEvalConfig)
    env: EnvConfig = field(default_factory=EnvConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    model: Any = section()
    planner: Any = section()
    loss: Any = section()
    logger: Any = section()


# ------------------------------------------------------------------ python -m upn_trl.train_rl


@dataclass
class RewardConfig:
    """``configs/reward/*.yaml``: a reward transform, the name its runs are filed under, and (for a
    reward whose policy sees more than the joint state) the observation keys the policy reads."""

    name: str = text()
    transform: Any = section()
    # null: joint_state; e.g. [joint_state, object_position] (the pusher's privileged baseline)
    policy_observation_keys: Optional[list[str]] = field(default=None, metadata={"checked_by": "validator"})
    # null: none; a transform applied by the learner to each collected batch (the humanoid's StayUprightCurriculum)
    curriculum: Any = field(default=None, metadata={"checked_by": "validator"})
    # null: the transform's sigmas; r in (0, 1): a latent reward's one sigma set so that the median episode
    # start of the run's first training tasks reads r (upn_trl/rewards/calibration.py)
    start_reward: Optional[float] = number(gt=0, le=1, nullable=True, default=None)


@dataclass
class PPOConfig:
    """``configs/ppo/*.yaml``: collection and the PPO update."""

    num_envs: int = integer(min=1)
    frames_per_batch: int = integer(min=1)
    total_frames: int = integer(min=1)
    epochs: int = integer(min=1)
    minibatch_size: int = integer(min=1)
    schedule: str = choice(("constant", "linear"))
    lr: float = number(gt=0)
    max_grad_norm: Optional[float] = number(gt=0, nullable=True)
    gamma: float = number(gt=0, le=1)
    gae_lambda: float = number(ge=0, le=1)
    checkpoint_every: int = integer(min=1)
    num_threads: int = integer(min=1)
    workers: int = integer(min=1)


@dataclass
class RLEvalConfig:
    """The evaluation that ends a PPO run."""

    episodes: int = integer(min=1)
    max_episode_steps: int = integer(min=1)
    gif_episodes: int = integer(min=0)


@dataclass
class TrainRLConfig:
    """``python -m upn_trl.train_rl`` (``configs/ppo_*.yaml``)."""

    name: str = text()
    seed: int = integer(min=0)
    out_dir: str = text()
    goal_conditioned: bool = flag()
    policy_goal_key: str = choice(("goal_feature", "goal_position"))
    env: RLEnvConfig = field(default_factory=RLEnvConfig)  # the ant's tasks too
    reward: RewardConfig = field(default_factory=RewardConfig)
    ppo: PPOConfig = field(default_factory=PPOConfig)
    eval: RLEvalConfig = field(default_factory=RLEvalConfig)
    agent: Any = section()
    loss: Any = section()
    logger: Any = section()


# ------------------------------------------------------------------ the tools


@dataclass
class CollectConfig:
    """``python -m upn_trl.collect`` (``configs/collect_*.yaml``)."""

    task: str = task_name()
    num_demos: int = integer(min=1)
    num_val_demos: int = integer(min=0)
    seed: int = integer(min=0)
    out_dir: str = text()
    chunk_size: int = integer(min=1)
    workers: int = integer(min=1)


@dataclass
class EvaluateConfig:
    """``python -m upn_trl.evaluate`` (``configs/evaluate.yaml``)."""

    checkpoint: str = text()
    plan_steps: Optional[int] = integer(min=0, nullable=True)
    restarts: Optional[int] = integer(min=1, nullable=True, default=None)
    plan_bound: Optional[float] = number(gt=0, nullable=True, default=None)
    planner: Any = None  # null: the checkpoint's own; planner=<name>: a config of the planner group
    impl: Optional[str] = choice((None, *sorted(PLAN_IMPLS)))
    episodes: int = integer(min=1)
    split: str = choice(SPLITS)
    seed: int = integer(min=0)
    max_episode_steps: Optional[int] = integer(min=1, nullable=True)
    baselines: bool = flag()
    gif_episodes: int = integer(min=0)
    out_dir: Optional[str] = text(nullable=True)


@dataclass
class ExpertsConfig:
    """``python -m upn_trl.envs.experts`` (``configs/experts.yaml``)."""

    task: str = task_name()
    num: int = integer(min=1)
    seed: int = integer(min=0)
    split: str = choice(SPLITS)


@dataclass
class ShowConfig:
    """``python -m upn_trl.envs.show`` (``configs/show.yaml``)."""

    task: str = env_name()  # the ant's tasks too
    num: int = integer(min=1)
    seed: int = integer(min=0)
    split: str = choice(SPLITS)
    image_size: int = integer(min=8)
    backend: str = choice(BACKENDS)
    scale: int = integer(min=1)
    out: Optional[str] = text(nullable=True)


#: ConfigStore name -> schema; a primary config lists the name first in its defaults.
SCHEMAS: dict[str, type] = {
    "train_schema": TrainConfig,
    "train_rl_schema": TrainRLConfig,
    "collect_schema": CollectConfig,
    "evaluate_schema": EvaluateConfig,
    "experts_schema": ExpertsConfig,
    "show_schema": ShowConfig,
    **EXPERIMENT_SCHEMAS,  # the runners' and the report's (experiment_schemas.py)
}


def register_schemas() -> None:
    """Stores every schema in Hydra's ConfigStore (idempotent; :mod:`upn_trl.config_path` calls it,
    so every entry point and ``hydra.compose`` on the package's configs sees them)."""
    store = ConfigStore.instance()
    for name, schema in SCHEMAS.items():
        store.store(name=name, node=schema)


__all__ = ["SCHEMAS", "register_schemas", *(schema.__name__ for schema in SCHEMAS.values()),
           "EnvConfig", "DataConfig", "TrainerConfig", "TrainEvalConfig", "RewardConfig", "PPOConfig", "RLEvalConfig"]
