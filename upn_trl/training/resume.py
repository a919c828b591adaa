"""Resuming a run: the checkpoint must hold the model the current config builds (both training CLIs)."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from upn_trl.checkpoint import CheckpointMismatchError
from upn_trl.config_checks import first_difference


def check_resumable(path: Path, saved_config: dict[str, Any], model_config: dict[str, Any]) -> None:
    """A resumed run must build the model the checkpoint holds."""
    current = json.loads(json.dumps(model_config))  # the checkpoint stores JSON (tuples as lists)
    difference = first_difference({k: saved_config.get(k) for k in current}, current)
    if difference:
        raise CheckpointMismatchError(
            f"cannot resume from {path}: {difference}; use another out_dir or the checkpoint's config"
        )
