"""Tiny runs of the three experiments (seconds, nothing trained to convergence), shared by the
runner and report tests: their results files are real, only small."""
from __future__ import annotations

import pytest

from experiment_support import tiny_experiment, tiny_poke_checkpoint, tiny_rl_table, tiny_transfer_rl


@pytest.fixture(scope="session")
def experiment_runs(tmp_path_factory):
    """Runs the tiny experiments once: data efficiency (UPN and RIL, 16 demos, 2 test tasks),
    planning steps (point robot, 1 and 3 steps), the latent map and the ant transfer probe of the
    planning-steps UPN, the RL
    table's RIL and UPN rows and the ant PPO grid's latent row (all on that UPN's encoder: the
    plumbing, not the result), and the push probe of an untrained poke UPN (6 scripted pushes)."""
    from upn_trl.experiments import data_efficiency, latent_map, planning_steps, push_probe, rl_table, transfer_probe, transfer_rl

    root = tmp_path_factory.mktemp("experiments")
    runs = {}
    cfg = tiny_experiment("data_efficiency", root / "data_efficiency", "tasks=[point_fovg]", "methods=[upn,ril]",
                          "num_demos.point_fovg=[16]", "episodes=2")
    runs["data_efficiency"] = (cfg, data_efficiency.run(cfg))
    cfg = tiny_experiment("planning_steps", root / "planning_steps", "task=point_fovg", "train_config=upn_point",
                          "num_demos=[16]", "seeds=[0]", "test_plan_steps=[1,3]", "episodes=2")
    runs["planning_steps"] = (cfg, planning_steps.run(cfg))
    checkpoint = root / "planning_steps" / "runs" / "point_fovg" / "n16-s0" / "checkpoints" / "best"
    cfg = tiny_experiment("latent_map", root / "latent_map", f"checkpoints=[{checkpoint}]", "num_poses=8")
    runs["latent_map"] = (cfg, latent_map.run(cfg))
    cfg = tiny_experiment("transfer_probe", root / "transfer_probe", f"checkpoints=[{checkpoint}]", "num_tasks=4",
                          "fractions=[0.0,0.5,1.0]")
    runs["transfer_probe"] = (cfg, transfer_probe.run(cfg))
    cfg = tiny_rl_table(root / "rl_table", checkpoint)
    runs["rl_table"] = (cfg, rl_table.run_table(cfg))
    cfg = tiny_transfer_rl(root / "transfer_rl", checkpoint)
    runs["transfer_rl"] = (cfg, transfer_rl.run(cfg))
    poke_checkpoint = tiny_poke_checkpoint(root / "upn_poke")
    cfg = tiny_experiment("push_probe", root / "push_probe", f"checkpoints=[{poke_checkpoint}]", "num_tasks=6")
    runs["push_probe"] = (cfg, push_probe.run(cfg))
    return runs
