"""The hard-reacher RL table: ``python -m upn_trl.experiments.rl_table``.

Reproduces the paper's table "Average Success Rate % in solving the task described in Figure 2d
for fixed and varying goals" (Sec. 5.3) on ``reacher3_hard_fg`` / ``reacher3_hard_vg``: PPO on
latent-distance rewards from RIL, AIL, VAE and UPN encoders and on the spatial distance
(``upn_trl.train_rl``), UPN imitation by MPC with 160 planning steps (``upn_trl.evaluate``), and the
expert, all on held-out test tasks.

Every cell is a JSON file ``<out_dir>/cells/<column>-<row>-s<seed>.json`` written atomically, one
per seed of ``seeds`` (the PPO seed and the seed of the test tasks; the paper's table: 3 seeds); a
rerun skips finished cells (and a PPO cell killed half-way resumes from its checkpoint), so
``seeds=[0,1,2]`` after ``seeds=[0]`` runs only the new seeds, and a PPO row left out of
``rl_rows`` is tabulated from the cells on disk without running (``rl_rows=[spatial]
seeds=[0,1]`` adds one row's second seed and keeps the rest of the table). A cell whose encoder checkpoint is
missing, or whose training run has not finished, is reported as missing, with the command that makes
(or resumes) it, and is tried again on the next run.
``<out_dir>/table.md`` (the paper's layout, its numbers beside ours: the mean over seeds, each
seed's in brackets), ``<out_dir>/results.json`` (``{"summary": {"cells", "seed_cells", "budget"}}``,
read by ``upn_trl.report``) and ``<out_dir>/rl_table.png`` (the table as bars and each PPO run's
training success curve) are rewritten at the end; the last printed line is the JSON.

The cells are independent PPO runs and evaluations, so Hydra's launchers can spread them:
``--multirun hydra/launcher=joblib shard.count=N shard.index=0,...,N-1`` (or a submitit launcher
on a cluster) runs each shard's share of the cells that run, dealt round-robin in run order; a shard
holds ``<out_dir>/shards/<i>-of-<N>``'s lock, writes only its cells and its ``outcome.json``, and
the run without ``shard`` then tabulates. The table and the plot: :mod:`.rl_table_report`.
"""
from __future__ import annotations

import json
from functools import partial
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from upn_trl.checkpoint import load_planner, unfinished_training, verify_checkpoint
from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_train_rl_config
from upn_trl.envs import expert_rollout, sample_layouts
from upn_trl.evaluate import evaluate, write_json
from upn_trl.experiments.grid import Cell, compose_config, shard_cells
from upn_trl.loggers import read_csv_scalar
from upn_trl.run_lock import hold_folder
from upn_trl.runtime import configure_cpu
from upn_trl.train_rl import train_rl
from upn_trl.experiments.rl_table_report import markdown_table, merge_seeds, plot

#: the rows that are PPO runs (``reward=`` groups); the others are evaluations
RL_ROWS = ("ril", "ail", "vae", "spatial", "upn")


def _rl_config(cfg: DictConfig, column: str, row: str, seed: int) -> DictConfig:
    overrides = [f"reward={row}", f"seed={seed}", f"out_dir={Path(cfg.out_dir) / 'runs' / f'{column}-{row}-s{seed}'}",
                 *cfg.rl_overrides, *(cfg.get("row_overrides") or {}).get(row, [])]
    return compose_config(cfg.variants[column], overrides)  # inside the runner's Hydra job, and outside one


def _missing(checkpoint: str, command: str, reason: str) -> dict[str, Any]:
    return {"status": "missing", "checkpoint": checkpoint, "command": command, "reason": reason}


def encoder_not_ready(checkpoint: str) -> str | None:
    """Why a cell cannot read ``checkpoint`` yet, or None: no checkpoint there, or the training run
    that saved it stopped short of its updates, so that a half-trained encoder never fills a cell."""
    try:
        verify_checkpoint(checkpoint)
    except FileNotFoundError:
        return "not found"
    stopped = unfinished_training(checkpoint)
    if stopped:
        return f"its training run stopped at update {stopped[0]:,} of {stopped[1]:,}; its command resumes it"
    return None


def run_cell(cfg: DictConfig, column: str, row: str, seed: int) -> dict[str, Any]:
    """One cell's result (``status`` ``done`` with ``success_rate``, or ``missing``) for one seed:
    the PPO seed, and the seed of the test tasks every row is evaluated on."""
    if row == "expert":
        task = OmegaConf.select(_rl_config(cfg, column, "spatial", seed), "env.task")
        layouts = sample_layouts(task, split="test", num=cfg.expert_episodes, seed=seed)
        success = float(expert_rollout(task, layouts, seed=seed)["success"].float().mean())
        return {"status": "done", "success_rate": success, "episodes": cfg.expert_episodes, "task": task}
    if row == "upn_imitation":
        rl_cfg = _rl_config(cfg, column, "spatial", seed)
        reason = encoder_not_ready(cfg.imitation.checkpoint)
        if reason:
            return _missing(cfg.imitation.checkpoint, cfg.encoders.upn, reason)
        planner, config = load_planner(cfg.imitation.checkpoint, optim_steps=int(cfg.imitation.plan_steps))
        result = evaluate(planner, rl_cfg.env.task, episodes=cfg.imitation.episodes, seed=seed,
                          image_size=config["image_size"], max_episode_steps=rl_cfg.env.max_episode_steps,
                          renderer=rl_cfg.env.renderer, baselines=False)
        return {"status": "done", "success_rate": result["upn"]["success_rate"], "plan_steps": planner.optim_steps,
                "trained_plan_steps": int(config["planner"]["optim_steps"]),
                "episodes": cfg.imitation.episodes, "task": rl_cfg.env.task}
    rl_cfg = _rl_config(cfg, column, row, seed)
    validate_train_rl_config(rl_cfg)
    checkpoint = OmegaConf.select(rl_cfg, "reward.transform.checkpoint")
    reason = None if checkpoint is None else encoder_not_ready(checkpoint)
    if reason:
        return _missing(checkpoint, cfg.encoders[row], reason)
    result = train_rl(rl_cfg)
    return {"status": "done", **result, "curve": training_curve(rl_cfg)}


def training_curve(rl_cfg: DictConfig, scalar: str = "success_rate") -> list[list[float]]:
    """``[[env_steps, value], ...]`` of a PPO run's ``train/<scalar>`` (``success_rate``,
    ``final_distance``, ``episode_reward``: over the episodes that ended in each collected batch),
    from its CSV log; empty for another logger."""
    path = Path(rl_cfg.out_dir) / "logs" / str(rl_cfg.name) / "scalars" / "train" / f"{scalar}.csv"
    if OmegaConf.select(rl_cfg, "logger._target_", default="") != "torchrl.record.loggers.CSVLogger" or not path.is_file():
        return []
    return [[float(step), value] for step, value in read_csv_scalar(path)]


def _read_cell(path: Path) -> dict[str, Any]:
    """A finished cell's record (raises ValueError if it is not one: not JSON, or no ``status``)."""
    cell = json.loads(path.read_text())
    if not isinstance(cell, dict) or cell.get("status") != "done" or not isinstance(cell.get("success_rate"), (int, float)):
        raise ValueError("not a finished cell record (an object with status 'done' and a success_rate)")
    return cell


def run_table(cfg: DictConfig) -> dict[str, Any]:
    """Runs the table's missing cells and writes ``table.md``, ``results.json`` and the plot, holding
    ``cfg.out_dir``'s lock throughout (:mod:`upn_trl.run_lock`). With ``shard.count`` N > 1, runs
    only shard ``shard.index``'s share of the cells that run (dealt round-robin in run order),
    holding ``<out_dir>/shards/<i>-of-<N>``'s lock instead, and writes nothing but those cells and
    the shard's ``outcome.json``: the run without ``shard`` then finds them done and tabulates."""
    index, count = OmegaConf.select(cfg, "shard.index", default=0), OmegaConf.select(cfg, "shard.count", default=1)
    rows = _check_table_config(cfg, index, count)
    if count > 1:
        shard_dir = Path(cfg.out_dir) / "shards" / f"{index}-of-{count}"
        with hold_folder(shard_dir):
            return _run_shard(cfg, rows, index, count, shard_dir)
    with hold_folder(cfg.out_dir):
        return _run_table(cfg, rows)


def _check_table_config(cfg: DictConfig, index, count) -> list[str]:
    """The rows that run (``rl_rows``, then the imitation and the expert), once the values the
    table reads are checked (a :class:`ConfigError` names the first wrong one)."""
    unknown = [row for row in cfg.rl_rows if row not in RL_ROWS]
    if unknown:
        raise ConfigError(f"rl_rows: unknown row(s) {unknown}; PPO rows: {list(RL_ROWS)}")
    seeds = list(cfg.seeds)
    if not seeds or len(set(seeds)) < len(seeds) or not all(isinstance(seed, int) and seed >= 0 for seed in seeds):
        raise ConfigError(f"seeds={seeds}: must be a non-empty list of distinct integers >= 0")
    unknown = [row for row in (cfg.get("row_overrides") or {}) if row not in RL_ROWS]
    if unknown:
        raise ConfigError(f"row_overrides: unknown row(s) {unknown}; PPO rows: {list(RL_ROWS)}")
    if not (isinstance(count, int) and isinstance(index, int) and count >= 1 and 0 <= index < count):
        raise ConfigError(f"shard.index={index}, shard.count={count}: need 0 <= index < count")
    return [*cfg.rl_rows, "upn_imitation", "expert"]


def _table_cells(cfg: DictConfig, rows: list[str]):
    """``(seed, column, row)`` of every cell the table shows, in run order: seed by seed (a first
    seed's whole table comes before any second seed's cell), column by column, the rows that run
    first, then the PPO rows left out of ``rl_rows`` (tabulated from disk, never run)."""
    for seed in cfg.seeds:
        for column in cfg.variants:
            for row in [*rows, *(row for row in RL_ROWS if row not in rows)]:
                yield seed, column, row


def _cell(cfg: DictConfig, rows: list[str], seed: int, column: str, row: str) -> dict[str, Any] | None:
    """The cell's record: read from ``<out_dir>/cells`` when finished before, else run (a row in
    ``rows``) and written when done; None for a row not in ``rows`` with no finished cell on disk."""
    name = f"{column}/{row}/s{seed}"
    path = Path(cfg.out_dir) / "cells" / f"{column}-{row}-s{seed}.json"
    if path.is_file():
        try:
            cell = _read_cell(path)
            print(f"{name}: done before, skipped")
            return cell
        except ValueError as error:  # damage from outside (writes are atomic): redo the cell
            path.replace(path.with_name(path.name + ".corrupt"))
            redo = "redoing the cell" if row in rows else "not redone: the row is not in rl_rows"
            print(f"{path}: unreadable cell ({error}); moved to {path.name}.corrupt, {redo}")
    if row not in rows:
        return None  # a PPO row left out of rl_rows: tabulated from a finished cell on disk, never run
    print(f"{name}: running")
    cell = run_cell(cfg, column, row, seed)
    if cell["status"] == "done":
        write_json(cell, path)
    else:
        print(f"{name}: skipped, encoder {cell['checkpoint']}: {cell['reason']} (make it with: {cell['command']})")
    return cell


def _run_shard(cfg: DictConfig, rows: list[str], index: int, count: int, shard_dir: Path) -> dict[str, Any]:
    runnable = [Cell(f"{column}-{row}-s{seed}", {"seed": seed, "column": column, "row": row},
                     partial(_cell, cfg, rows, seed, column, row))
                for seed, column, row in _table_cells(cfg, rows) if row in rows]
    # each cell its own group: dealt round-robin in run order
    statuses = {cell.cell_id: cell.run()["status"] for cell in shard_cells(runnable, index, count)}
    outcome = {"shard": {"index": index, "count": count}, "cells": statuses}
    write_json(outcome, shard_dir / "outcome.json")
    return outcome


def _run_table(cfg: DictConfig, rows: list[str]) -> dict[str, Any]:
    out_dir = Path(cfg.out_dir)
    seed_cells: dict[int, dict[str, dict[str, Any]]] = {}
    for seed, column, row in _table_cells(cfg, rows):
        cells = seed_cells.setdefault(seed, {}).setdefault(column, {})
        cell = _cell(cfg, rows, seed, column, row)
        if cell is not None:
            cells[row] = cell
    cells = merge_seeds(seed_cells)
    spatial = _rl_config(cfg, next(iter(cfg.variants)), "spatial", cfg.seeds[0])
    ppo = spatial.ppo
    budget = (f"{ppo.total_frames:,} env steps per RL cell ({ppo.num_envs} envs, lr {ppo.lr:g}, {ppo.schedule} "
              f"schedule), seeds {', '.join(map(str, cfg.seeds))} (PPO and test tasks); test-split episodes a seed: "
              f"RL {OmegaConf.select(spatial, 'eval.episodes')}, "
              f"expert {cfg.expert_episodes}, imitation {cfg.imitation.episodes} at {cfg.imitation.plan_steps} plan steps")
    table = markdown_table(cells, budget)
    tmp = out_dir / "table.md.tmp"
    tmp.write_text(table)
    tmp.replace(out_dir / "table.md")
    summary = {"cells": cells, "seed_cells": {str(seed): value for seed, value in seed_cells.items()},
               "budget": budget, "table": str(out_dir / "table.md")}
    write_json({"summary": summary}, out_dir / "results.json")
    plot(cells, out_dir / "rl_table.png")
    print(table)
    return summary


@entry_point("rl_table")
def main(cfg: DictConfig) -> None:
    configure_cpu(1)
    summary = run_table(cfg)
    if "shard" in summary:  # one shard's cells: the run without shard.* tabulates
        print(json.dumps(summary))
        return
    print(json.dumps({column: {row: cell.get("success_rate", cell["status"]) for row, cell in cells.items()}
                      for column, cells in summary["cells"].items()}))


if __name__ == "__main__":
    main()
