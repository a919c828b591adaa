"""rl_table: cells written once and skipped on rerun; missing or half-trained encoders reported with their command."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir

sys.path.insert(0, str(Path(__file__).parents[1] / "reliability"))
from rl_support import TINY_RL  # noqa: E402
from upn_trl.config_path import config_dir  # noqa: E402
from upn_trl.experiments.rl_table import run_table  # noqa: E402


def test_table_cells_skip_on_rerun_and_missing_encoders_name_their_command(tmp_path, capsys, monkeypatch):
    torch.set_num_threads(1)
    monkeypatch.chdir(tmp_path)  # the rewards' relative checkpoint paths: missing here, whatever ./outputs holds
    overrides = [f"out_dir={tmp_path}", "rl_rows=[spatial,upn]", "expert_episodes=4",
                 f"imitation.checkpoint={tmp_path / 'no_upn'}"]
    with initialize_config_dir(config_dir=config_dir(), version_base="1.3"):
        cfg = compose("rl_table", overrides=overrides)
    cfg.rl_overrides = [o for o in TINY_RL if not o.startswith("reward=")]  # reward= is the row
    summary = run_table(cfg)
    cells = summary["cells"]
    assert cells["varying"]["spatial"]["status"] == "done" and cells["fixed"]["spatial"]["task"] == "reacher3_hard_fg"
    assert not cells["fixed"]["spatial"]["goal_conditioned"] and cells["varying"]["spatial"]["goal_conditioned"]
    assert cells["varying"]["upn"]["status"] == "missing"
    assert 0.0 <= cells["fixed"]["expert"]["success_rate"] <= 1.0
    table = (tmp_path / "table.md").read_text()
    assert "| UPN-RL | missing | 69.84% | missing | 71.12% |" in table
    assert "| Expert | " in table and "46.77%" in table
    assert "`python -m upn_trl.train --config-name upn_reacher_vovg_tip_metric`" in table
    # the upn row's own overrides (row_overrides) chose its encoder
    assert cells["varying"]["upn"]["checkpoint"] == "outputs/upn_reacher_vovg_tip_metric-s0/checkpoints/best"
    assert not (tmp_path / "cells" / "varying-upn-s0.json").exists()  # tried again next time

    done = tmp_path / "cells" / "varying-spatial-s0.json"
    stamp = done.stat().st_mtime_ns
    capsys.readouterr()
    run_table(cfg)
    assert "varying/spatial/s0: done before, skipped" in capsys.readouterr().out
    assert done.stat().st_mtime_ns == stamp

    done.write_text("{")  # damage from outside: named, kept aside, the cell redone (its PPO run resumes)
    run_table(cfg)
    out = capsys.readouterr().out
    assert f"{done}: unreadable cell (Expecting property name" in out
    assert "moved to varying-spatial-s0.json.corrupt, redoing the cell" in out
    assert done.with_name("varying-spatial-s0.json.corrupt").read_text() == "{"
    assert json.loads(done.read_text())["status"] == "done"

    # a PPO row left out of rl_rows is tabulated from its cells on disk, and never run
    (tmp_path / "cells" / "varying-ril-s0.json").write_text(done.read_text())
    cells = run_table(cfg)["cells"]
    assert cells["varying"]["ril"]["status"] == "done" and "ril" not in cells["fixed"]
    assert not (tmp_path / "runs" / "fixed-ril-s0").exists()
    assert "| RIL-RL | not run | 0% | " in (tmp_path / "table.md").read_text()
    (tmp_path / "cells" / "fixed-ril-s0.json").write_text("{")  # a damaged cell of such a row: set aside, not run
    capsys.readouterr()
    cells = run_table(cfg)["cells"]
    assert "moved to fixed-ril-s0.json.corrupt, not redone: the row is not in rl_rows" in capsys.readouterr().out
    assert "ril" not in cells["fixed"] and not (tmp_path / "runs" / "fixed-ril-s0").exists()


def test_each_encoder_command_makes_the_checkpoint_its_reward_reads():
    """The table names a command per missing encoder: it must compose, train the model the reward
    expects, and write where ``configs/reward/<row>.yaml`` looks."""
    from upn_trl.config_checks import validate_train_config
    from upn_trl.experiments.grid import compose_config

    table = compose_config("rl_table")
    targets = {"upn": "UPN", "ril": "ReactiveImitationPolicy", "ail": "AutoregressiveImitationPolicy", "vae": "VAE"}
    for row, command in table.encoders.items():
        words = command.split()
        assert words[:5] == ["python", "-m", "upn_trl.train", "--config-name", words[4]]
        train_cfg = compose_config(words[4], words[5:])
        validate_train_config(train_cfg)
        assert train_cfg.model._target_.endswith(targets[row]) and train_cfg.env.task == "reacher3_vovg"
        reward = compose_config("ppo_reacher_hard", [f"reward={row}", *table.row_overrides.get(row, [])]).reward
        assert reward.transform.checkpoint == f"{train_cfg.out_dir}/checkpoints/best"
    assert table.imitation.checkpoint == f"{compose_config(table.encoders.upn.split()[4]).out_dir}/checkpoints/best"


def test_the_command_line_runs_inside_its_hydra_job(tmp_path):
    """``python -m upn_trl.experiments.rl_table``: the cells' configs are composed inside the
    runner's own Hydra job (a second Hydra initialisation there once failed every cell)."""
    import os
    import subprocess

    tiny = [o for o in TINY_RL if not o.startswith("reward=")]
    overrides = [f"out_dir={tmp_path}", "rl_rows=[spatial]", "expert_episodes=4", f"imitation.checkpoint={tmp_path / 'none'}",
                 "rl_overrides=[" + ",".join(f"'{o}'" for o in tiny) + "]"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-m", "upn_trl.experiments.rl_table", *overrides], cwd=tmp_path,
                          capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    last = json.loads(proc.stdout.strip().splitlines()[-1])
    assert last["fixed"]["upn_imitation"] == "missing" and 0.0 <= last["varying"]["spatial"] <= 1.0
    assert (tmp_path / "results.json").is_file() and (tmp_path / "rl_table.png").stat().st_size > 1000


def test_row_overrides_name_only_ppo_rows_and_seeds_are_distinct(tmp_path):
    from upn_trl.config_checks import ConfigError
    from upn_trl.experiments.grid import compose_config

    cfg = compose_config("rl_table", [f"out_dir={tmp_path}", "+row_overrides.expert=['seed=1']"])
    with pytest.raises(ConfigError, match=r"row_overrides: unknown row\(s\) \['expert'\]; PPO rows"):
        run_table(cfg)
    with pytest.raises(ConfigError, match=r"seeds=\[0, 0\]: must be a non-empty list of distinct integers"):
        run_table(compose_config("rl_table", [f"out_dir={tmp_path}", "seeds=[0,0]"]))
    assert not (tmp_path / "cells").exists()  # refused before any cell ran


def test_seeds_merge_into_a_mean_with_each_seed_beside_it():
    from upn_trl.experiments.rl_table_report import markdown_table, merge_seeds

    def done(rate, curve):
        return {"status": "done", "success_rate": rate, "episodes": 200, "final_distance": 0.1, "curve": curve}

    missing = {"status": "missing", "checkpoint": "outputs/x", "command": "make x"}
    cells = merge_seeds({0: {"fixed": {"upn": done(0.5, [[0, 0.1]]), "ril": missing}},
                         1: {"fixed": {"upn": done(0.7, [[0, 0.3]]), "ril": done(0.2, [])}},
                         2: {"fixed": {"upn": missing, "ril": done(0.4, [])}}})
    upn, ril = cells["fixed"]["upn"], cells["fixed"]["ril"]
    assert upn["success_rate"] == pytest.approx(0.6) and upn["n"] == 2 and upn["episodes"] == 400
    assert upn["seed_success_rates"] == {"0": 0.5, "1": 0.7} and upn["curves"] == [[[0, 0.1]], [[0, 0.3]]]
    assert ril["success_rate"] == pytest.approx(0.3) and (ril["min"], ril["max"]) == (0.2, 0.4)
    table = markdown_table(cells, "test")
    assert "| UPN-RL | 60.00% (50.0 / 70.0) |" in table and "| RIL-RL | 30.00% (20.0 / 40.0) |" in table
    only_missing = merge_seeds({0: {"fixed": {"vae": missing}}, 1: {"fixed": {"vae": missing}}})
    assert only_missing["fixed"]["vae"] == missing


def test_a_half_trained_encoder_fills_no_cell(experiment_runs, tmp_path, monkeypatch):
    """An encoder checkpoint whose training run stopped short of its updates (killed half-way,
    resumable) is reported with the command that resumes it, like a missing one; a finished run's is
    read. (A run stopped short for real: tests/reliability/test_nonfinite_updates.py.)"""
    from upn_trl.experiments import rl_table
    from upn_trl.experiments.rl_table import encoder_not_ready
    from upn_trl.experiments.rl_table_report import markdown_table

    assert encoder_not_ready(str(tmp_path / "nothing")) == "not found"
    finished = Path(experiment_runs["planning_steps"][0].out_dir) / "runs" / "point_fovg" / "n16-s0" / "checkpoints" / "best"
    assert encoder_not_ready(str(finished)) is None
    monkeypatch.setattr(rl_table, "unfinished_training", lambda path: (1_200, 18_000))
    reason = encoder_not_ready(str(finished))
    assert reason == "its training run stopped at update 1,200 of 18,000; its command resumes it"
    cell = {"status": "missing", "checkpoint": str(finished), "command": "make it", "reason": reason}
    assert f"- `{finished}` ({reason}): `make it`" in markdown_table({"fixed": {"vae": cell}}, "test")


def test_a_joblib_sweep_of_two_shards_then_the_tabulating_run(tmp_path):
    """``--multirun hydra/launcher=joblib shard.count=2 shard.index=0,1``: each shard runs its
    share of the cells (round-robin in run order) in its own process and writes no table; the run
    without shard.* finds every cell done and tabulates them."""
    import subprocess

    tiny = [o for o in TINY_RL if not o.startswith("reward=")]
    args = [f"out_dir={tmp_path / 'table'}", "rl_rows=[spatial]", "expert_episodes=4",
            f"imitation.checkpoint={tmp_path / 'none'}", "rl_overrides=[" + ",".join(f"'{o}'" for o in tiny) + "]"]
    run = lambda *extra: subprocess.run([sys.executable, "-m", "upn_trl.experiments.rl_table", *extra, *args],  # noqa: E731
                                        cwd=tmp_path, capture_output=True, text=True, timeout=900)
    sweep = run("--multirun", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "shard.count=2", "shard.index=0,1")
    assert sweep.returncode == 0, sweep.stderr[-3000:]
    outcomes = [json.loads((tmp_path / "table" / "shards" / f"{i}-of-2" / "outcome.json").read_text())["cells"]
                for i in range(2)]
    # run order: fixed spatial, imitation, expert, then varying's; dealt alternately
    assert list(outcomes[0]) == ["fixed-spatial-s0", "fixed-expert-s0", "varying-upn_imitation-s0"]
    assert list(outcomes[1]) == ["fixed-upn_imitation-s0", "varying-spatial-s0", "varying-expert-s0"]
    assert outcomes[0]["fixed-spatial-s0"] == "done" and outcomes[1]["fixed-upn_imitation-s0"] == "missing"
    assert sorted(p.name for p in (tmp_path / "table" / "cells").iterdir()) == [
        "fixed-expert-s0.json", "fixed-spatial-s0.json", "varying-expert-s0.json", "varying-spatial-s0.json"]
    assert not (tmp_path / "table" / "table.md").exists() and not (tmp_path / "table" / "results.json").exists()
    assert (tmp_path / "table" / "sweeps" / "shard-1-of-2" / ".hydra").is_dir()

    gather = run()
    assert gather.returncode == 0, gather.stderr[-3000:]
    for cell in ("fixed/spatial/s0", "fixed/expert/s0", "varying/spatial/s0", "varying/expert/s0"):
        assert f"{cell}: done before, skipped" in gather.stdout
    assert "varying/spatial/s0: running" not in gather.stdout
    last = json.loads(gather.stdout.strip().splitlines()[-1])
    assert 0.0 <= last["varying"]["spatial"] <= 1.0 and last["fixed"]["upn_imitation"] == "missing"
    assert (tmp_path / "table" / "table.md").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["table"]  # nothing in the working directory


def test_a_shard_index_past_the_count_is_refused_before_any_cell(tmp_path):
    from upn_trl.config_checks import ConfigError
    from upn_trl.experiments.grid import compose_config

    cfg = compose_config("rl_table", [f"out_dir={tmp_path}", "shard.count=2", "shard.index=2"])
    with pytest.raises(ConfigError, match=r"^shard.index=2, shard.count=2: need 0 <= index < count$"):
        run_table(cfg)
    assert not (tmp_path / "cells").exists() and not (tmp_path / "shards").exists()
