"""The typed configs: every primary config composes into its schema, and every field that is not a
free-form ``_target_`` section carries its range check."""
from __future__ import annotations

import dataclasses
import typing

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import HydraException
from omegaconf import OmegaConf

from upn_trl.config_checks import ConfigError
from upn_trl.config_checks.fields import check_schema
from upn_trl.config_checks.schemas import SCHEMAS, EvaluateConfig, TrainConfig, TrainerConfig
from upn_trl.config_path import CONFIG_DIR, config_dir

_REQUIRED = {"evaluate": ["checkpoint=x"], "experts": ["task=point_fovg"], "show": ["task=point_fovg"]}


def _primary_configs():
    for path in sorted(CONFIG_DIR.glob("*.yaml")):
        name = path.stem
        kind = {"upn": "train_schema", "ppo": "train_rl_schema", "collect": "collect_schema"}.get(name.split("_")[0])
        kind = kind or {"evaluate": "evaluate_schema", "experts": "experts_schema", "show": "show_schema"}.get(name)
        if kind:
            yield name, SCHEMAS[kind]


def _compose(name, *overrides):
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        return compose(name, overrides=[*_REQUIRED.get(name, []), *overrides])


@pytest.mark.parametrize("name, schema", list(_primary_configs()))
def test_every_primary_config_composes_into_its_schema_and_passes_it(name, schema):
    cfg = _compose(name)
    assert OmegaConf.get_type(cfg) is schema
    check_schema(cfg, schema)


def _leaf_fields(schema, prefix=""):
    hints = typing.get_type_hints(schema)
    for field in dataclasses.fields(schema):
        if dataclasses.is_dataclass(hints[field.name]):
            yield from _leaf_fields(hints[field.name], f"{prefix}{field.name}.")
        else:
            yield f"{prefix}{field.name}", field


@pytest.mark.parametrize("schema", sorted(SCHEMAS.values(), key=lambda s: s.__name__), ids=lambda s: s.__name__)
def test_every_field_carries_a_check_or_is_left_to_the_validator_by_name(schema):
    unchecked = [key for key, field in _leaf_fields(schema)
                 if "check" not in field.metadata and field.metadata.get("checked_by") != "validator"]
    assert unchecked == [] or unchecked == ["planner"] and schema is EvaluateConfig, unchecked


def test_the_composed_trainer_is_the_typed_dataclass_with_the_yaml_values():
    trainer = OmegaConf.to_object(_compose("upn_point").trainer)
    assert isinstance(trainer, TrainerConfig)
    assert trainer.batch_size == 64 and trainer.ema_decay == 0.995 and trainer.lr_schedule == "constant"


def test_a_wrong_type_fails_while_composing_and_names_the_key():
    with pytest.raises(HydraException) as info:
        _compose("upn_point", "trainer.total_updates=many")
    assert "trainer.total_updates" in str(info.value) + str(info.value.__cause__)


def test_a_key_added_with_plus_is_still_refused_by_the_schema_walk():
    cfg = _compose("upn_point", "+trainer.lr_decay=0.5")  # Hydra's '+' opens the typed node
    with pytest.raises(ConfigError, match=r"^trainer.lr_decay: unknown key"):
        check_schema(cfg, TrainConfig)


def test_a_range_is_checked_after_the_type():
    cfg = _compose("evaluate", "episodes=0")
    with pytest.raises(ConfigError, match=r"^episodes=0: must be >= 1$"):
        check_schema(cfg, EvaluateConfig)


def test_a_missing_value_is_named():
    cfg = _compose("experts")
    cfg.task = "???"
    with pytest.raises(ConfigError, match=r"^task: missing mandatory value"):
        check_schema(cfg, SCHEMAS["experts_schema"])


def test_the_position_metric_is_refused_where_the_task_has_no_robot_position():
    from upn_trl.config_checks import validate_train_config

    validate_train_config(_compose("upn_reacher_vovg_metric", "loss.metric_reference=position"))
    with pytest.raises(ConfigError, match=r"^loss.metric_reference='tip'"):
        validate_train_config(_compose("upn_reacher_vovg_metric", "loss.metric_reference=tip"))
    with pytest.raises(ConfigError, match=r"^loss.metric_reference=position: poke has no robot position"):
        validate_train_config(_compose("upn_poke", "loss.metric_weight=1", "loss.metric_reference=position"))
