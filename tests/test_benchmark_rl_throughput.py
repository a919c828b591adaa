"""PPO's collection-throughput benchmark (upn_trl.bench.rl_throughput) at tiny sizes: every mode
collects through train_rl's own env, each row counts the frames it collected, and the table prints
beside its limits."""
from __future__ import annotations

import math

import pytest

from upn_trl.bench import rl_throughput


def test_each_mode_collects_through_the_training_env(capsys):
    results = rl_throughput.main(["--batches", "2", "--workers", "1", "--policies", "random", "ppo",
                                  "--iterations", "1"])
    assert {(r["mode"], r["policy"]) for r in results["rows"]} == {
        (mode, policy) for mode in rl_throughput.MODES for policy in ("random", "ppo")}
    for row in results["rows"]:
        assert row["batch"] == 2 and row["workers"] == 1 and row["env_steps_per_s"] > 0
        assert row["limit_steps_per_s"] == rl_throughput.binding_limit(results["limits"], row["mode"], 2)
    limits = results["limits"]
    assert limits["mj_control_steps_per_s"] > 0 and limits["render_frames_per_s"][2] > 0
    assert limits["encoder_images_per_s"][2] > 0
    out = capsys.readouterr().out
    assert "MuJoCo, one task's control steps/s" in out and "latent" in out


def test_a_rows_limit_is_the_slowest_part_its_mode_runs_at_its_per_process_batch():
    limits = {"mj_control_steps_per_s": 9000.0, "render_frames_per_s": {4: 7000.0, 8: 8000.0},
              "encoder_images_per_s": {4: 3000.0, 8: 5000.0}}
    assert rl_throughput.binding_limit(limits, "state", 8) == 9000.0  # no pixels drawn: MuJoCo alone
    assert rl_throughput.binding_limit(limits, "pixels", 8) == 8000.0
    assert rl_throughput.binding_limit(limits, "latent", 8) == 5000.0
    assert rl_throughput.binding_limit(limits, "latent", 4) == 3000.0


@pytest.mark.parametrize("mode, pixels", [("state", False), ("pixels", True), ("latent", False)])
def test_only_the_pixel_mode_keeps_images_and_the_state_mode_renders_none(mode, pixels):
    env = rl_throughput._make_env(rl_throughput.rl_config("reacher3_hard_vg", mode), 2, 0, mode == "pixels")
    td = env.rollout(2)
    assert ("pixels" in td.keys()) == pixels
    assert env.base_env.pixels == (mode != "state")  # the latent reward reads them, then they are dropped
    assert math.isfinite(float(td["next", "reward"].sum()))
