"""Fixtures of the fault-injection suite (helpers are in reliability_support.py)."""
from __future__ import annotations

from pathlib import Path

import pytest

from reliability_support import TINY, compose_train
from upn_trl.train import train


@pytest.fixture(scope="session")
def tiny_run(tiny_data, tmp_path_factory) -> Path:
    """A finished 2-update training run folder (``checkpoints/best`` and ``latest``, logs): tests copy
    it before changing anything, or assert that nothing changed it."""
    run = tmp_path_factory.mktemp("tiny_run") / "run"
    train(compose_train(*TINY, f"out_dir={run}", f"data.dir={tiny_data}", "trainer.total_updates=2"))
    return run
