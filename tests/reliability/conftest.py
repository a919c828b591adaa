"""Fixtures of the fault-injection suite: one tiny dataset shared by its tests."""
from __future__ import annotations

from pathlib import Path

import pytest

from upn_trl.data import ensure_dataset


@pytest.fixture(scope="session")
def tiny_data(tmp_path_factory) -> Path:
    """The dataset the TINY overrides ask for, collected once (a few seconds)."""
    path = tmp_path_factory.mktemp("reliability_data") / "point_fovg-n24-s0"
    ensure_dataset("point_fovg", 24, 8, 0, str(path))
    return path
