"""A grid through Hydra's joblib launcher: shards in parallel processes, then a gathering run."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from upn_trl.config_checks import ConfigError, validate_latent_map_config
from upn_trl.experiments.grid import Cell, shard_cells

from experiment_support import tiny_experiment


def test_shards_deal_whole_groups_and_cover_every_cell_once():
    cells = [Cell(f"c{i}", {}, dict, group=f"g{i // 3}" if i < 6 else "") for i in range(9)]
    shards = [shard_cells(cells, i, 3) for i in range(3)]
    assert sorted(c.cell_id for shard in shards for c in shard) == sorted(c.cell_id for c in cells)
    for group in ("g0", "g1"):
        assert sum(any(c.group == group for c in shard) for shard in shards) == 1
    assert shard_cells(cells, 0, 1) == cells


def test_a_shard_index_past_the_count_is_refused(tmp_path):
    cfg = tiny_experiment("latent_map", tmp_path, "checkpoints=[x]", "shard.count=2", "shard.index=2")
    with pytest.raises(ConfigError, match=r"^shard.index=2: must be < shard.count \(2\)$"):
        validate_latent_map_config(cfg)


#: experiment_support.TINY_TRAIN on the command line ('+': keys planning_steps.yaml's train does not list).
_TINY_CLI = ["+train.env.image_size=48", "train.data.num_val_demos=8", "+train.trainer.batch_size=8",
             "train.trainer.total_updates=2", "train.trainer.val_every=2", "+train.trainer.val_batches=1",
             "+train.trainer.log_every=1", "+train.planner.planning_horizon=5", "train.planner.optim_steps=2",
             "+train.eval.max_episode_steps=4", "train.eval.gif_episodes=0"]


def _planning_steps(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "upn_trl.experiments.planning_steps", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=900)


def test_a_joblib_sweep_of_two_shards_then_a_gathering_run(experiment_runs, tmp_path):
    """Two shards run in two processes, each a whole (size, seed) group (a training and its
    evaluation); the gathering run finds every cell done and writes results.json; the numbers are
    the in-process run's; nothing lands in the working directory."""
    out = tmp_path / "out" / "planning_steps"
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    args = [f"out_dir={out}", "task=point_fovg", "train_config=upn_point", "num_demos=[16]", "seeds=[0,1]",
            "test_plan_steps=[1]", "episodes=2", *_TINY_CLI]
    sweep = _planning_steps(cwd, "--multirun", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "shard.count=2",
                            "shard.index=0,1", *args)
    assert sweep.returncode == 0, sweep.stderr[-3000:]
    ran = [json.loads((out / "shards" / f"{i}-of-2" / "outcome.json").read_text())["ran"] for i in range(2)]
    assert ran == [["point_fovg/expert", "point_fovg/train/n16-s1", "point_fovg/eval/n16-s1/steps1"],
                   ["point_fovg/train/n16-s0", "point_fovg/eval/n16-s0/steps1"]]
    assert not (out / "results.json").exists()  # left to the gathering run

    gather = _planning_steps(cwd, *args)
    assert gather.returncode == 0, gather.stderr[-3000:]
    results = json.loads((out / "results.json").read_text())
    assert results["ran"] == [] and sorted(results["skipped"]) == sorted(ran[0] + ran[1])
    ours = {r["cell"]["seed"]: r["result"] for r in results["cells"] if r["cell"].get("stage") == "train"}
    in_process = [r["result"] for r in experiment_runs["planning_steps"][1]["cells"] if r["cell"].get("stage") == "train"]
    assert ours[0]["best_val_loss"] == in_process[0]["best_val_loss"]  # seed 0, trained in another process
    assert list(cwd.iterdir()) == []  # no multirun/ or outputs/ folder in the working directory


@pytest.mark.parametrize("launcher, target", [
    ("submitit_slurm", "hydra_plugins.hydra_submitit_launcher.submitit_launcher.SlurmLauncher"),
    ("submitit_local", "hydra_plugins.hydra_submitit_launcher.submitit_launcher.LocalLauncher"),
])
def test_a_cluster_launcher_composes_for_a_sharded_sweep_without_submitting(launcher, target):
    """What README's Slurm command composes (nothing is submitted): the launcher, its resources, and
    the sweep's records under the experiment's folder."""
    from hydra import compose, initialize_config_dir

    from upn_trl.config_path import config_dir

    overrides = [f"hydra/launcher={launcher}", "hydra.launcher.cpus_per_task=2", "hydra.launcher.timeout_min=600",
                 "shard.count=8", "shard.index=3", "out_dir=/scratch/de"]
    if launcher == "submitit_slurm":
        overrides.append("hydra.launcher.partition=cpu")
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("experiments/data_efficiency", overrides=overrides, return_hydra_config=True)
    assert cfg.hydra.launcher._target_ == target
    assert (cfg.hydra.launcher.cpus_per_task, cfg.hydra.launcher.timeout_min) == (2, 600)
    assert cfg.hydra.sweep.dir == "/scratch/de/sweeps" and cfg.hydra.sweep.subdir == "shard-3-of-8"
    if launcher == "submitit_slurm":
        assert cfg.hydra.launcher.partition == "cpu"
