"""The typed configs of the entry points and the checks run on them before any work.

Every primary config composes into a dataclass (:mod:`upn_trl.config_checks.schemas`, registered
with Hydra's ConfigStore), so Hydra itself refuses an unknown key or a value of the wrong type
(``trainer.batch_size=abc``) while composing. What a type cannot say, such as
``planner.planning_horizon=0``, which the planner would only refuse minutes later, after the
dataset is collected, each field says in its metadata (:mod:`upn_trl.config_checks.fields`). One
function per entry point (:func:`validate_train_config`, :func:`validate_evaluate_config`,
:func:`validate_collect_config`, ...) runs those checks and the ones that span several keys, and
raises :class:`ConfigError`, whose one-line message starts with the offending key;
``upn_trl.cli`` prints it (or Hydra's composition error, on one line) and exits with status 2.

The sections built from a ``_target_`` (``model``, ``loss``, ``logger``, and ``planner`` apart from
the keys the trainer itself reads) take whatever arguments their target takes, so a research fork
can swap them; only the values the default components share are checked there.

Examples:
    >>> from omegaconf import OmegaConf
    >>> from upn_trl.config_checks import ConfigError, validate_collect_config
    >>> cfg = OmegaConf.create({"task": "point_fovg", "num_demos": 0, "num_val_demos": 1, "seed": 0,
    ...                         "out_dir": "data/x", "chunk_size": 8})
    >>> try:
    ...     validate_collect_config(cfg)
    ... except ConfigError as error:
    ...     print(error)
    num_demos=0: must be >= 1
"""
from upn_trl.config_checks.entry_points import (
    validate_collect_config,
    validate_evaluate_config,
    validate_experts_config,
    validate_show_config,
    validate_train_config,
    validate_train_rl_config,
)
from upn_trl.config_checks.experiments import (
    RUNNER_KEYS,
    validate_data_efficiency_config,
    validate_latent_map_config,
    validate_plan_fidelity_config,
    validate_planning_steps_config,
    validate_push_probe_config,
    validate_report_config,
    validate_transfer_probe_config,
    validate_transfer_rl_config,
)
from upn_trl.config_checks.values import ConfigError, first_difference

__all__ = ["ConfigError", "first_difference", "validate_collect_config", "validate_data_efficiency_config", "validate_evaluate_config",
           "validate_experts_config", "validate_latent_map_config", "validate_plan_fidelity_config", "validate_planning_steps_config", "validate_push_probe_config", "validate_report_config",
           "validate_show_config", "validate_train_config", "validate_train_rl_config", "validate_transfer_probe_config", "validate_transfer_rl_config",
           "RUNNER_KEYS"]
