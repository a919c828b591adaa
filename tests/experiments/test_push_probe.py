"""The push probe: scripted pushes scored by the shaped reward and by a poke encoder's latent reward."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from experiment_support import tiny_experiment
from upn_trl.config_checks import ConfigError


def test_each_reward_is_scored_along_the_pushes_that_reach_the_goal(experiment_runs):
    cfg, results = experiment_runs["push_probe"]
    cells = {record["result"]["reward"]: record["result"] for record in results["cells"]}
    assert list(cells)[:2] == ["shaped", "shaped_positions"] and len(cells) == 3
    latent = cells[str(cfg.checkpoints[0])]
    assert latent["model"] == "upn"
    for result in cells.values():
        assert 1 <= result["pushes_kept"] <= result["pushes_tried"] == 6
        assert len(result["mean"]) == result["steps"] + 1 == sum(cfg.phases) + 1
        assert -1 <= result["spearman_while_moving"] <= 1
    # every kept push brings the object within 0.08 m of the goal, from farther than Pusher-v5's 0.17 m
    distance = np.asarray(cells["shaped"]["object_distance_mean"])
    assert distance[0] > 0.17 and distance[-1] < 0.08
    # the shaped reward's position terms: higher with the object at the goal and the hand against it
    positions = cells["shaped_positions"]
    assert positions["reward_at_end"] > positions["reward_at_start"] and positions["spearman_while_moving"] > 0.5
    # the control cost is the only difference: the full reward is lower wherever the arm applies torque
    assert cells["shaped"]["reward_at_end"] < positions["reward_at_end"]
    assert cells["shaped"]["reward_at_start"] == pytest.approx(positions["reward_at_start"])  # no action before the start
    # the paper's mixture of two exponentials of a distance: in (0, 1]
    assert 0 < min(latent["mean"]) and max(latent["mean"]) <= 1
    assert Path(results["plots"]["push_probe"]).stat().st_size > 1000


def test_the_report_section_compares_the_upn_reward_with_the_shaped_one(experiment_runs, tmp_path):
    from upn_trl.experiments import push_probe

    cfg, results = experiment_runs["push_probe"]
    section = push_probe.report_section(str(Path(cfg.out_dir) / "results.json"), tmp_path)
    assert "| reward | ρ while moving |" in section.body and (tmp_path / "push_probe.png").stat().st_size > 1000
    (claim,) = section.claims
    assert claim.verdict in ("supported", "not supported") and "shaped without its control cost" in claim.evidence


def test_it_refuses_what_it_cannot_probe(tmp_path):
    from upn_trl.experiments import push_probe

    with pytest.raises(ConfigError, match=r"^phases=\[20, 8, 40\]: expected the poke's four phase lengths"):
        push_probe.run(tiny_experiment("push_probe", tmp_path, "checkpoints=[]", "phases=[20,8,40]"))
    with pytest.raises(ConfigError, match="^form='linear': one of"):
        push_probe.run(tiny_experiment("push_probe", tmp_path, "checkpoints=[]", "form=linear"))
