"""Validators of the experiment runners and the report."""
from __future__ import annotations

from omegaconf import DictConfig, OmegaConf

from upn_trl.config_checks.fields import check_schema
from upn_trl.config_checks.experiment_schemas import (DataEfficiencyConfig, LatentMapConfig, PlanFidelityConfig, PlanningStepsConfig, PushProbeConfig, ReportConfig,
                                                      TransferProbeConfig, TransferRLConfig)
from upn_trl.config_checks.values import (TASK_NAMES, ConfigError, _ABSENT, _get, _int_list, _mapping, _per_task, _string, _string_list,
                                          _target, _task, _tasks)


RUNNER_KEYS = ("name", "seed", "out_dir", "data.num_demos", "data.seed", "data.dir", "eval.episodes", "eval.seed")


def _train_values(cfg, key) -> dict:
    values = _mapping(cfg, key)
    for reserved in RUNNER_KEYS:
        if OmegaConf.select(OmegaConf.create(values), reserved, default=_ABSENT) is not _ABSENT:
            raise ConfigError(f"{key}.{reserved}: set by the experiment runner for each cell (use the experiment's own keys)")
    return values


def _train_config_name(cfg, key) -> None:
    from upn_trl.config_path import CONFIG_DIR

    name = _get(cfg, key)
    if not isinstance(name, str) or not (CONFIG_DIR / f"{name}.yaml").is_file():
        raise ConfigError(f"{key}={name!r}: no such training config in {CONFIG_DIR}")


def _policy_methods(cfg, key) -> list[str]:
    """Model config options that have a policy to evaluate (``configs/model/<name>.yaml``, not vae)."""
    from upn_trl.config_path import CONFIG_DIR

    methods = _string_list(cfg, key, empty=False)
    known = sorted(p.stem for p in (CONFIG_DIR / "model").glob("*.yaml"))
    for method in methods:
        if method not in known:
            raise ConfigError(f"{key}: unknown method {method!r}; model configs: {', '.join(known)}")
        if method == "vae":
            raise ConfigError(f"{key}: 'vae' has no policy to evaluate (train it with upn_trl.train model=vae)")
    if len(set(methods)) != len(methods):
        raise ConfigError(f"{key}={methods!r}: has repeated values")
    return methods


def _shard(cfg) -> None:
    index, count = _get(cfg, "shard.index"), _get(cfg, "shard.count")
    if index >= count:
        raise ConfigError(f"shard.index={index}: must be < shard.count ({count})")


def validate_data_efficiency_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.experiments.data_efficiency`` config
    (``configs/experiments/data_efficiency*.yaml``); each cell's training config is then checked by
    :func:`~upn_trl.config_checks.validate_train_config` before any cell runs.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    check_schema(cfg, DataEfficiencyConfig)
    _shard(cfg)
    tasks = _tasks(cfg, "tasks")
    _policy_methods(cfg, "methods")
    _per_task(cfg, "num_demos", tasks)
    _per_task(cfg, "train_configs", tasks)
    for task in tasks:
        _int_list(cfg, f"num_demos.{task}", min=1)
        _train_config_name(cfg, f"train_configs.{task}")
    _int_list(cfg, "seeds", min=0)
    _train_values(cfg, "train")
    task_train = _mapping(cfg, "task_train")
    for task in task_train:
        _train_values(cfg, f"task_train.{task}")
    method_train = _mapping(cfg, "method_train")
    for method in method_train:
        _train_values(cfg, f"method_train.{method}")
    # A curriculum set for every method would also replace the uniform sampling model=ril selects.
    if "ril" in _get(cfg, "methods"):
        for key in ("train", *(f"task_train.{task}" for task in task_train)):
            if OmegaConf.select(OmegaConf.create(_get(cfg, key)), "trainer.curriculum_updates", default=None) is not None:
                raise ConfigError(f"{key}.trainer.curriculum_updates: would replace RIL's uniform sampling too; "
                                  f"set it per method in method_train")


def validate_planning_steps_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.experiments.planning_steps`` config
    (``configs/experiments/planning_steps*.yaml``); the training configs are then checked by
    :func:`~upn_trl.config_checks.validate_train_config`.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    check_schema(cfg, PlanningStepsConfig)
    _shard(cfg)
    _train_config_name(cfg, "train_config")
    _int_list(cfg, "num_demos", min=1)
    _int_list(cfg, "seeds", min=0)
    _int_list(cfg, "test_plan_steps", min=1)
    _train_values(cfg, "train")


def validate_latent_map_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.experiments.latent_map`` config
    (``configs/experiments/latent_map.yaml``); the checkpoints' existence and integrity are checked
    when they are read.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    check_schema(cfg, LatentMapConfig)
    _shard(cfg)
    _string_list(cfg, "checkpoints", empty=False)
    if cfg.get("task") is not None:
        _task(cfg, "task", TASK_NAMES)


def validate_plan_fidelity_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.experiments.plan_fidelity`` config
    (``configs/experiments/plan_fidelity.yaml``); the checkpoint's existence and integrity are checked
    when it is read.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    check_schema(cfg, PlanFidelityConfig)
    _shard(cfg)
    _string(cfg, "checkpoint")
    _int_list(cfg, "plan_steps", min=0)
    if cfg.get("task") is not None:
        _task(cfg, "task", TASK_NAMES)


def validate_transfer_probe_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.experiments.transfer_probe`` config
    (``configs/experiments/transfer_probe.yaml``); the checkpoints are checked when they are read.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    from upn_trl.envs.ant_tasks import ANT_TASK_NAMES

    check_schema(cfg, TransferProbeConfig)
    _shard(cfg)
    _string_list(cfg, "checkpoints", empty=False)
    for task in _string_list(cfg, "ant_tasks"):
        if task not in ANT_TASK_NAMES:
            raise ConfigError(f"ant_tasks: unknown ant task {task!r}; known ant tasks: {', '.join(ANT_TASK_NAMES)}")
    fractions = _get(cfg, "fractions")
    if (not isinstance(fractions, list) or len(fractions) < 2 or fractions != sorted(set(fractions))
            or not all(isinstance(f, (int, float)) and 0 <= f <= 1 for f in fractions)):
        raise ConfigError(f"fractions={fractions!r}: expected at least two increasing numbers in [0, 1]")


def validate_transfer_rl_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.experiments.transfer_rl`` config
    (``configs/experiments/transfer_ant.yaml``); each cell's ``train_rl`` config is then checked by
    :func:`~upn_trl.config_checks.validate_train_rl_config` before any cell runs.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    check_schema(cfg, TransferRLConfig)
    _shard(cfg)
    _train_config_name(cfg, "train_config")
    rows = _mapping(cfg, "rows")
    if not rows:
        raise ConfigError("rows: empty (at least one reward row, e.g. upn_point: [reward=upn_point])")
    for row in rows:
        if not str(row).replace("_", "").isalnum():
            raise ConfigError(f"rows.{row}: a row name must be letters, digits and underscores (it names files)")
        _string_list(cfg, f"rows.{row}")
    for key in ("overrides", *(f"rows.{row}" for row in rows)):
        for override in _get(cfg, key):
            if override.split("=", 1)[0].lstrip("+~") in ("seed", "out_dir"):
                raise ConfigError(f"{key}: {override!r} is set by the runner for each cell (use seeds)")
    _int_list(cfg, "seeds", min=0)
    _mapping(cfg, "encoders")
    if _get(cfg, "claim_row") not in rows:
        raise ConfigError(f"claim_row={_get(cfg, 'claim_row')!r}: not one of rows ({', '.join(rows)})")
    for row in _string_list(cfg, "compare_rows"):
        if row not in rows:
            raise ConfigError(f"compare_rows: {row!r} is not one of rows ({', '.join(rows)})")
    reference = _get(cfg, "reference_row", required=False)
    if reference not in (_ABSENT, None) and reference not in rows:
        raise ConfigError(f"reference_row={reference!r}: not one of rows ({', '.join(rows)})")


def validate_report_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.report`` config (``configs/report.yaml``).

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    check_schema(cfg, ReportConfig)
    sections = _mapping(cfg, "sections")
    if not sections:
        raise ConfigError("sections: empty (the report needs at least one section)")
    for name in sections:
        _target(cfg, f"sections.{name}")
        _string(cfg, f"sections.{name}.results")
    for name in cfg.keep:
        if name not in sections:
            raise ConfigError(f"keep: {name!r} is not a section (sections: {', '.join(map(str, sections))})")


def validate_push_probe_config(cfg: DictConfig) -> None:
    """Checks the composed ``upn_trl.experiments.push_probe`` config
    (``configs/experiments/push_probe.yaml``); the checkpoints are checked when they are read.

    Raises:
        ConfigError: naming the first unknown key, missing key, wrong type or impossible value.
    """
    from upn_trl.rewards.latent_distance import REWARD_FORMS

    check_schema(cfg, PushProbeConfig)
    _shard(cfg)
    _string_list(cfg, "checkpoints")
    phases = _int_list(cfg, "phases", min=1, unique=False)
    if len(phases) != 4:
        raise ConfigError(f"phases={phases!r}: expected the poke's four phase lengths (approach, descend, push, hold), each >= 1")
    if cfg.form not in REWARD_FORMS:
        raise ConfigError(f"form={cfg.form!r}: one of {', '.join(REWARD_FORMS)}")
