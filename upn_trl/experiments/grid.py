"""An experiment as a grid of cells, each finished cell a JSON file: a rerun skips what exists.

A :class:`Cell` is one unit of work (train and evaluate one model; evaluate one checkpoint with one
setting ...) named by a path-safe ``cell_id`` and described by a JSON-able ``key`` (what it is and the
settings it ran with). :func:`run_grid` runs the cells in order and writes each result, with its
``key``, its wall-clock and CPU seconds, atomically to ``<out_dir>/cells/<cell_id>.json``
(:func:`upn_trl.evaluate.write_json`). On a rerun:

* a cell whose JSON exists with the same ``key`` is not redone (its record is read back), so an
  experiment is extended by adding seeds or sizes to its config and running it again;
* a cell whose JSON exists with another ``key`` (the same cell run with other settings) stops the
  run with :class:`CellMismatchError` naming the file and the first difference, rather than mixing
  results of two settings in one table;
* a cell whose JSON cannot be read (not JSON, truncated, not a cell record: only damage from outside
  can do this, since writes are atomic) is moved aside to ``<cell_id>.json.corrupt``, named in a
  warning, and redone; its training resumes from its own checkpoints, so redoing it costs little;
* a cell killed while running left no JSON and runs again; a training inside it resumes from its
  ``checkpoints/latest`` (``upn_trl.train``).

Sharding, for Hydra's launchers (joblib here; submitit or Ray on a cluster): ``shard.count=N
shard.index=i`` runs only the i-th of N shards of the cells, so that

    python -m upn_trl.experiments.data_efficiency --multirun hydra/launcher=joblib shard.count=2 shard.index=0,1
    python -m upn_trl.experiments.data_efficiency      # gathers: every cell is done, results.json and plots

runs the grid in two processes, then writes its results. Cells of one ``group`` (the methods that
share a dataset) go to the same shard, so two shards never collect one dataset. A shard holds the
lock of its own folder (``<out_dir>/shards/<i>-of-<N>``), not the experiment's, writes only cells
and its ``outcome.json``, and leaves ``results.json`` to the gathering run (``shard.count=1``).
"""
from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra import compose, initialize_config_module
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import ConfigKeyError
from tqdm.auto import tqdm

from upn_trl.config_checks import ConfigError, first_difference
from upn_trl.config_path import CONFIG_MODULE
from upn_trl.evaluate import write_json
from upn_trl.run_lock import hold_folder
from upn_trl.runtime import configure_cpu

__all__ = ["Cell", "CellMismatchError", "GridOutcome", "cell_path", "compose_config", "merge_into", "read_cell",
           "run_experiment", "run_grid", "shard_cells"]


class CellMismatchError(ConfigError):
    """A finished cell's JSON was computed with other settings than the config asks for."""


@dataclass(frozen=True)
class Cell:
    """One unit of an experiment.

    Attributes:
        cell_id: path-safe name, unique in the experiment (``point_fovg/upn/n1000-s0``); slashes
            make sub-folders.
        key: JSON-able description compared on reruns (what the cell is and its settings).
        run: computes the cell's result, a JSON-able dict.
        group: cells that must run in one process when the grid is sharded (they share a dataset
            or a checkpoint); empty: the cell alone.
    """

    cell_id: str
    key: dict[str, Any]
    run: Callable[[], dict[str, Any]] = field(compare=False, repr=False)
    group: str = ""


@dataclass
class GridOutcome:
    """What :func:`run_grid` did: ``records`` (one per cell, in order) and the ``cell_id`` s it
    ``ran``, ``skipped`` (finished before) and ``redid`` (unreadable JSON moved aside)."""

    records: list[dict[str, Any]]
    ran: list[str]
    skipped: list[str]
    redid: list[str]


def cell_path(out_dir: str | Path, cell_id: str) -> Path:
    """Where the cell's JSON lives: ``<out_dir>/cells/<cell_id>.json``."""
    return Path(out_dir) / "cells" / f"{cell_id}.json"


def read_cell(path: Path, key: dict[str, Any], *, warn: Callable[[str], None] | None = None) -> dict[str, Any] | None:
    """The finished cell record at ``path``, or None if the cell must (still or again) run.

    Raises:
        CellMismatchError: the record was computed with another ``key``.
    """
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_text())
        if not isinstance(record, dict) or not isinstance(record.get("result"), dict) or "cell" not in record:
            raise ValueError("not a cell record (expected an object with 'cell' and 'result')")
    except (ValueError, UnicodeDecodeError) as error:
        aside = path.with_name(path.name + ".corrupt")
        os.replace(path, aside)
        (warn or (lambda message: print(message, file=sys.stderr)))(f"{path}: unreadable cell result ({type(error).__name__}: {str(error).splitlines()[0]}); "
             f"moved to {aside.name}, redoing the cell")
        return None
    current = json.loads(json.dumps(key))  # tuples as lists, as stored
    difference = first_difference(record["cell"], current, where="the file")
    if difference:
        raise CellMismatchError(
            f"{path} was computed with other settings ({difference}); use another out_dir, or delete the file to redo the cell"
        )
    return record


def run_grid(cells: Sequence[Cell], out_dir: str | Path, *, desc: str = "cells") -> GridOutcome:
    """Runs the cells not finished yet, in order, with a progress bar over the cells; see the module
    docstring for what a rerun does. Returns every cell's record ``{"cell", "result", "wall_s",
    "cpu_s"}``."""
    ids = [cell.cell_id for cell in cells]
    if len(set(ids)) != len(ids):
        raise ValueError(f"cell ids must be unique, got duplicates: {sorted({i for i in ids if ids.count(i) > 1})}")
    outcome = GridOutcome(records=[], ran=[], skipped=[], redid=[])
    bar = tqdm(cells, desc=desc, unit="cell", dynamic_ncols=True)
    for cell in bar:
        path = cell_path(out_dir, cell.cell_id)
        existed = path.exists()
        record = read_cell(path, cell.key, warn=lambda message: tqdm.write(message, file=sys.stderr))
        if record is not None:
            outcome.skipped.append(cell.cell_id)
        else:
            bar.set_postfix_str(cell.cell_id)
            wall, cpu = time.time(), time.process_time()
            result = cell.run()
            record = {"cell": cell.key, "result": result, "wall_s": round(time.time() - wall, 1),
                      "cpu_s": round(time.process_time() - cpu, 1)}
            write_json(record, path)
            (outcome.redid if existed else outcome.ran).append(cell.cell_id)
        outcome.records.append(record)
    return outcome


def shard_cells(cells: Sequence[Cell], index: int, count: int) -> list[Cell]:
    """The cells of shard ``index`` of ``count``: whole groups, dealt round-robin in the order the
    groups first appear (a cell without a group is its own).

    Examples:
        >>> cells = [Cell(name, {}, dict, group) for name, group in [("a", "x"), ("b", "x"), ("c", ""), ("d", "y")]]
        >>> [[c.cell_id for c in shard_cells(cells, i, 2)] for i in range(2)]
        [['a', 'b', 'd'], ['c']]
    """
    order: dict[str, int] = {}
    for cell in cells:
        order.setdefault(cell.group or cell.cell_id, len(order))
    return [cell for cell in cells if order[cell.group or cell.cell_id] % count == index]


def compose_config(config_name: str, overrides: Iterable[str] = ()) -> DictConfig:
    """The composed Hydra config ``config_name`` of the package's configs (:mod:`upn_trl.config_path`) with ``overrides``,
    as ``python -m upn_trl.train --config-name <config_name> <overrides>`` sees it; works inside a
    running Hydra job (the experiment runners) and outside one (tests, notebooks)."""
    if GlobalHydra.instance().is_initialized():
        return compose(config_name=config_name, overrides=list(overrides))
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        return compose(config_name=config_name, overrides=list(overrides))


def merge_into(cfg: DictConfig, *values) -> DictConfig:
    """``cfg`` with the mappings ``values`` merged in, in order (an experiment's ``train`` values
    into a cell's composed training config).

    Raises:
        ConfigError: a key that ``cfg`` does not have (a typo would otherwise be silently added).
    """
    merged = cfg
    for value in values:
        try:
            merged = OmegaConf.merge(merged, value)
        except ConfigKeyError as error:
            raise ConfigError(f"{error.full_key}: not a key of the training config (in the experiment's train values)") from None
    return merged


def run_experiment(
    cfg: DictConfig,
    experiment: str,
    cells: Sequence[Cell],
    summarize: Callable[[list[dict[str, Any]]], dict[str, Any]],
    plots: Callable[[dict[str, Any], Path], dict[str, Path]],
) -> dict[str, Any]:
    """What every runner does with its cells: :func:`run_grid` them in ``cfg.out_dir`` (torch at
    ``cfg.num_threads`` threads), summarise the records, draw the plots into ``cfg.out_dir`` and
    write ``results.json`` = ``{"experiment", "config", "cells", "summary", "plots", "ran",
    "skipped", "redid"}``; returns it. The runner holds ``cfg.out_dir``'s lock throughout
    (:mod:`upn_trl.run_lock`): a second runner on the same folder is refused."""
    configure_cpu(cfg.num_threads)
    out_dir = Path(cfg.out_dir)
    index, count = int(cfg.shard.index), int(cfg.shard.count)
    if count > 1:  # one shard of a launcher's sweep: its cells only; the gathering run writes results.json
        shard_dir = out_dir / "shards" / f"{index}-of-{count}"
        with hold_folder(shard_dir):
            outcome = run_grid(shard_cells(cells, index, count), out_dir, desc=f"{cfg.name} shard {index}/{count}")
            results = {"experiment": experiment, "shard": {"index": index, "count": count}, "ran": outcome.ran,
                       "skipped": outcome.skipped, "redid": outcome.redid}
            write_json(results, shard_dir / "outcome.json")
        return {**results, "results_file": str(shard_dir / "outcome.json"), "plots": {}, "summary": None}
    with hold_folder(out_dir):
        return _run_experiment(cfg, experiment, cells, summarize, plots)


def _run_experiment(cfg, experiment, cells, summarize, plots) -> dict[str, Any]:
    out_dir = Path(cfg.out_dir)
    outcome = run_grid(cells, out_dir, desc=str(cfg.name))
    results = {"experiment": experiment, "config": OmegaConf.to_container(cfg, resolve=True),
               "cells": outcome.records, "summary": summarize(outcome.records)}
    results["plots"] = {name: str(path) for name, path in plots(results, out_dir).items()}
    results.update(ran=outcome.ran, skipped=outcome.skipped, redid=outcome.redid)
    write_json(results, out_dir / "results.json")
    return results


def print_outcome(cfg: DictConfig, results: dict[str, Any]) -> None:
    """The runners' last line on stdout: one JSON object with the files written, what ran and the summary."""
    where = results.get("results_file", str(Path(cfg.out_dir) / "results.json"))
    print(json.dumps({"results": where, "plots": results["plots"],
                      "ran": len(results["ran"]), "skipped": len(results["skipped"]), "summary": results["summary"]}))
