"""The typed config of every experiment runner and of the report, registered with Hydra's
ConfigStore beside the entry points' (:mod:`upn_trl.config_checks.schemas`, whose docstring says how
a primary config names its schema).

Their per-task and per-method mappings, and the training values merged into each cell, are
checked by the validators (:mod:`upn_trl.config_checks.experiments`), which know the tasks and
methods.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from upn_trl.config_checks.fields import choice, flag, integer, number, section, section_list, task_name, text



@dataclass
class ShardConfig:
    """Which share of a grid's cells this run does (``upn_trl.experiments.grid``: Hydra launchers)."""

    index: int = integer(min=0)
    count: int = integer(min=1)


@dataclass
class DataEfficiencyConfig:
    """``python -m upn_trl.experiments.data_efficiency`` (``configs/experiments/data_efficiency*.yaml``)."""

    name: str = text()
    out_dir: str = text()
    seed: int = integer(min=0)
    num_threads: int = integer(min=1)
    shard: ShardConfig = field(default_factory=ShardConfig)
    tasks: list[str] = section_list()
    methods: list[str] = section_list()
    num_demos: dict[str, list[int]] = section()
    seeds: list[int] = section_list()
    episodes: int = integer(min=1)
    train_configs: dict[str, str] = section()
    train: Any = section()
    task_train: Any = section()
    method_train: Any = section()


@dataclass
class PlanningStepsConfig:
    """``python -m upn_trl.experiments.planning_steps`` (``configs/experiments/planning_steps*.yaml``)."""

    name: str = text()
    out_dir: str = text()
    seed: int = integer(min=0)
    num_threads: int = integer(min=1)
    shard: ShardConfig = field(default_factory=ShardConfig)
    task: str = task_name()
    train_config: str = text()
    num_demos: list[int] = section_list()
    seeds: list[int] = section_list()
    test_plan_steps: list[int] = section_list()
    episodes: int = integer(min=1)
    train: Any = section()


@dataclass
class LatentMapConfig:
    """``python -m upn_trl.experiments.latent_map`` (``configs/experiments/latent_map.yaml``)."""

    name: str = text()
    out_dir: str = text()
    checkpoints: list[str] = section_list()
    task: Optional[str] = text(nullable=True, default=None)
    from_pose: str = choice(("start", "goal"), default="start")
    num_poses: int = integer(min=3)
    seed: int = integer(min=0)
    layout_index: int = integer(min=0)
    huber_delta: float = number(gt=0)
    num_threads: int = integer(min=1)
    shard: ShardConfig = field(default_factory=ShardConfig)


@dataclass
class PlanFidelityConfig:
    """``python -m upn_trl.experiments.plan_fidelity`` (``configs/experiments/plan_fidelity.yaml``)."""

    name: str = text()
    out_dir: str = text()
    checkpoint: str = text()
    task: Optional[str] = text(nullable=True, default=None)
    plan_steps: list[int] = section_list()
    episodes: int = integer(min=1)
    seed: int = integer(min=0)
    mpc: bool = flag()
    start: str = choice(("task", "goal"))
    num_threads: int = integer(min=1)
    shard: ShardConfig = field(default_factory=ShardConfig)


@dataclass
class TransferProbeConfig:
    """``python -m upn_trl.experiments.transfer_probe`` (``configs/experiments/transfer_probe.yaml``)."""

    name: str = text()
    out_dir: str = text()
    checkpoints: list[str] = section_list()
    ant_tasks: list[str] = section_list()
    num_tasks: int = integer(min=2)
    seed: int = integer(min=0)
    fractions: list[float] = section_list()
    huber_delta: float = number(gt=0)
    num_threads: int = integer(min=1)
    shard: ShardConfig = field(default_factory=ShardConfig)


@dataclass
class PushProbeConfig:
    """``python -m upn_trl.experiments.push_probe`` (``configs/experiments/push_probe.yaml``)."""

    name: str = text()
    out_dir: str = text()
    checkpoints: list[str] = section_list()
    num_tasks: int = integer(min=2)
    seed: int = integer(min=0)
    shorten: float = number(ge=0)
    phases: list[int] = section_list()
    form: str = text()
    huber_delta: float = number(gt=0)
    num_threads: int = integer(min=1)
    shard: ShardConfig = field(default_factory=ShardConfig)


@dataclass
class TransferRLConfig:
    """``python -m upn_trl.experiments.transfer_rl`` (``configs/experiments/transfer_ant.yaml``)."""

    name: str = text()
    out_dir: str = text()
    train_config: str = text()
    rows: Any = section()
    overrides: list[str] = section_list()
    seeds: list[int] = section_list()
    encoders: Any = section()
    claim_row: str = text()
    compare_rows: list[str] = section_list()
    reference_row: Optional[str] = text(nullable=True, default=None)  # a privileged reward the claim row should approach
    num_threads: int = integer(min=1)
    shard: ShardConfig = field(default_factory=ShardConfig)


@dataclass
class ReportConfig:
    """``python -m upn_trl.report`` (``configs/report.yaml``)."""

    out_dir: str = text()
    sections: Any = section()
    keep: list[str] = section_list()


#: ConfigStore name -> schema, the runners' and the report's.
EXPERIMENT_SCHEMAS: dict[str, type] = {
    "data_efficiency_schema": DataEfficiencyConfig,
    "planning_steps_schema": PlanningStepsConfig,
    "latent_map_schema": LatentMapConfig,
    "plan_fidelity_schema": PlanFidelityConfig,
    "transfer_probe_schema": TransferProbeConfig,
    "push_probe_schema": PushProbeConfig,
    "transfer_rl_schema": TransferRLConfig,
    "report_schema": ReportConfig,
}

__all__ = ["EXPERIMENT_SCHEMAS", "ShardConfig", *(schema.__name__ for schema in EXPERIMENT_SCHEMAS.values())]
