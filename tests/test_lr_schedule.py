"""The learning-rate schedule of ``upn_trl.train``: a pure function of the update index."""
from __future__ import annotations

import math

import pytest
from omegaconf import OmegaConf

from upn_trl.training import learning_rate


def _trainer(**kw):
    return OmegaConf.create({"lr": 3e-4, "lr_schedule": "cosine", "warmup_updates": 0, "final_lr_ratio": 0.0,
                             "total_updates": 1000, **kw})


def test_constant_is_the_papers():
    t = _trainer(lr_schedule="constant")
    assert {learning_rate(t, u) for u in (0, 500, 999, 5000)} == {3e-4}


def test_cosine_decays_monotonically_to_the_final_ratio():
    t = _trainer(final_lr_ratio=0.1)
    lrs = [learning_rate(t, u) for u in range(0, 1001, 50)]
    assert lrs[0] == pytest.approx(3e-4)
    assert lrs[-1] == pytest.approx(3e-5)
    assert learning_rate(t, 500) == pytest.approx(3e-5 + (3e-4 - 3e-5) / 2)
    assert all(a > b for a, b in zip(lrs, lrs[1:]))


def test_warmup_rises_linearly_then_follows_the_schedule():
    t = _trainer(warmup_updates=100)
    assert learning_rate(t, 0) == pytest.approx(3e-6)
    assert learning_rate(t, 49) == pytest.approx(1.5e-4)
    assert learning_rate(t, 100) == pytest.approx(3e-4)
    assert learning_rate(t, 550) == pytest.approx(3e-4 * 0.5 * (1 + math.cos(math.pi * 0.5)))
