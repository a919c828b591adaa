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
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from upn_trl.checkpoint import load_planner, unfinished_training, verify_checkpoint
from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_train_rl_config
from upn_trl.envs import expert_rollout, sample_layouts
from upn_trl.evaluate import evaluate, write_json
from upn_trl.experiments.data_efficiency import spread
from upn_trl.experiments.grid import compose_config
from upn_trl.loggers import read_csv_scalar
from upn_trl.plots import save_figure
from upn_trl.run_lock import hold_folder
from upn_trl.runtime import configure_cpu
from upn_trl.train_rl import train_rl
from upn_trl.experiments.verdicts import Claim, Section, compare, load_results, md_table, not_run, pct, tally

#: rows in the paper's order: (row key, label, paper's fixed %, paper's varying %)
PAPER_ROWS = (
    ("ril", "RIL-RL", 0.0, 0.01),
    ("ail", "AIL-RL", 0.0, 4.72),
    ("vae", "VAE-RL", 20.23, 24.67),
    ("spatial", "Spatial-RL", None, None),  # in the paper's transfer plots, not in this table
    ("upn_imitation", "UPN-160 Imitation", 45.82, 47.99),
    ("expert", "Expert", 46.77, 51.1),
    ("upn", "UPN-RL", 69.84, 71.12),
)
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


def markdown_table(cells: dict[str, dict[str, dict[str, Any]]], budget: str) -> str:
    """The paper's table with its numbers beside ours: the mean over seeds, each seed's in brackets
    (``missing`` cells name their command)."""
    def ours(cell):
        if cell is None:
            return "not run"
        if cell["status"] == "missing":
            return "missing"
        seeds = cell.get("seed_success_rates") or {}
        each = f" ({' / '.join(f'{100 * rate:.1f}' for rate in seeds.values())})" if len(seeds) > 1 else ""
        return f"{100 * cell['success_rate']:.2f}%{each}"

    def paper(value):
        return "—" if value is None else f"{value:g}%"

    lines = ["| Feature space | Fixed (ours) | Fixed (paper) | Varying (ours) | Varying (paper) |",
             "|---|---|---|---|---|"]
    missing = []
    for row, label, paper_fixed, paper_varying in PAPER_ROWS:
        fixed, varying = cells.get("fixed", {}).get(row), cells.get("varying", {}).get(row)
        lines.append(f"| {label} | {ours(fixed)} | {paper(paper_fixed)} | {ours(varying)} | {paper(paper_varying)} |")
        for cell in (fixed, varying):
            if cell and cell["status"] == "missing" and cell["checkpoint"] not in [m[0] for m in missing]:
                missing.append((cell["checkpoint"], cell.get("reason", "not found"), cell["command"]))
    lines += ["", f"Budget: {budget}."]
    if missing:
        lines += ["", "Missing encoder checkpoints (make them, then rerun this command):"]
        lines += [f"- `{path}` ({reason}): `{command}`" for path, reason, command in missing]
    return "\n".join(lines) + "\n"


def plot(cells: dict[str, dict[str, dict[str, Any]]], path: str | Path) -> Path:
    """(a) the table as bars (the mean over seeds), ours beside the paper's, per column; (b) each PPO
    run's training success (episodes ending at the goal per collected batch) against environment
    steps, one line a seed."""
    import matplotlib.pyplot as plt

    columns = list(cells)
    fig, axes = plt.subplots(1, 1 + len(columns), figsize=(4.2 * (1 + len(columns)), 3.4))
    bars, curves = axes[0], axes[1:]
    labels = [label for row, label, *_ in PAPER_ROWS]
    width = 0.8 / (2 * len(columns))
    for c, column in enumerate(columns):
        paper_index = 2 if column == "fixed" else 3
        ours = [100 * cells[column][row]["success_rate"] if cells[column].get(row, {}).get("status") == "done" else 0.0
                for row, *_ in PAPER_ROWS]
        paper = [row[paper_index] or 0.0 for row in PAPER_ROWS]  # Spatial-RL: not in the paper's table
        x = [i + (2 * c - len(columns) + 0.5) * width for i in range(len(labels))]
        bars.barh(x, ours, height=width, label=f"{column} (ours)")
        bars.barh([v + width for v in x], paper, height=width, alpha=0.35, label=f"{column} (paper)")
        for row, label, *_ in PAPER_ROWS:
            cell = cells[column].get(row, {})
            colour = None
            for curve in cell.get("curves") or ([cell["curve"]] if cell.get("curve") else []):  # one line a seed
                steps, success = zip(*curve)
                line, = curves[c].plot(steps, [100 * v for v in success], color=colour, alpha=0.8,
                                       label=None if colour else label)
                colour = line.get_color()
        curves[c].set_title(f"PPO training success, {column} goals")
        curves[c].set_xlabel("environment steps")
        curves[c].set_ylabel("success (%)")
        curves[c].set_ylim(-2, 102)
        curves[c].grid(alpha=0.3)
        curves[c].legend(fontsize=7)
    bars.set_yticks(range(len(labels)), labels, fontsize=8)
    bars.invert_yaxis()
    bars.set_xlabel("success on test tasks (%)")
    bars.set_xlim(0, 100)
    bars.legend(fontsize=7)
    bars.set_title("hard reacher: success by feature space")
    return save_figure(fig, path)


def _read_cell(path: Path) -> dict[str, Any]:
    """A finished cell's record (raises ValueError if it is not one: not JSON, or no ``status``)."""
    cell = json.loads(path.read_text())
    if not isinstance(cell, dict) or cell.get("status") != "done" or not isinstance(cell.get("success_rate"), (int, float)):
        raise ValueError("not a finished cell record (an object with status 'done' and a success_rate)")
    return cell


def run_table(cfg: DictConfig) -> dict[str, Any]:
    """Runs the table's missing cells and writes ``table.md``, ``results.json`` and the plot, holding
    ``cfg.out_dir``'s lock throughout (:mod:`upn_trl.run_lock`)."""
    with hold_folder(cfg.out_dir):
        return _run_table(cfg)


def _run_table(cfg: DictConfig) -> dict[str, Any]:
    out_dir = Path(cfg.out_dir)
    rows = [*cfg.rl_rows, "upn_imitation", "expert"]
    unknown = [row for row in cfg.rl_rows if row not in RL_ROWS]
    if unknown:
        raise ConfigError(f"rl_rows: unknown row(s) {unknown}; PPO rows: {list(RL_ROWS)}")
    seeds = list(cfg.seeds)
    if not seeds or len(set(seeds)) < len(seeds) or not all(isinstance(seed, int) and seed >= 0 for seed in seeds):
        raise ConfigError(f"seeds={seeds}: must be a non-empty list of distinct integers >= 0")
    unknown = [row for row in (cfg.get("row_overrides") or {}) if row not in RL_ROWS]
    if unknown:
        raise ConfigError(f"row_overrides: unknown row(s) {unknown}; PPO rows: {list(RL_ROWS)}")
    seed_cells: dict[int, dict[str, dict[str, Any]]] = {}
    for seed in cfg.seeds:  # seed by seed: a first seed's whole table comes before any second seed's cell
        seed_cells[seed] = {}
        for column in cfg.variants:
            seed_cells[seed][column] = cells = {}
            for row in [*rows, *(row for row in RL_ROWS if row not in rows)]:
                name = f"{column}/{row}/s{seed}"
                path = out_dir / "cells" / f"{column}-{row}-s{seed}.json"
                if path.is_file():
                    try:
                        cells[row] = _read_cell(path)
                        print(f"{name}: done before, skipped")
                        continue
                    except ValueError as error:  # damage from outside (writes are atomic): redo the cell
                        path.replace(path.with_name(path.name + ".corrupt"))
                        redo = "redoing the cell" if row in rows else "not redone: the row is not in rl_rows"
                        print(f"{path}: unreadable cell ({error}); moved to {path.name}.corrupt, {redo}")
                if row not in rows:
                    continue  # a PPO row left out of rl_rows: tabulated from a finished cell on disk, never run
                print(f"{name}: running")
                cell = run_cell(cfg, column, row, seed)
                if cell["status"] == "done":
                    write_json(cell, path)
                else:
                    print(f"{name}: skipped, encoder {cell['checkpoint']}: {cell['reason']} (make it with: {cell['command']})")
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


def merge_seeds(seed_cells: dict[int, dict[str, dict[str, Any]]]) -> dict[str, dict[str, Any]]:
    """``{column: {row: cell}}`` over seeds: a row done on some seeds gets the mean ``success_rate``
    and ``final_distance`` of those, ``seed_success_rates`` (seed -> rate), ``std`` / ``min`` /
    ``max``, the summed ``episodes``, every seed's training ``curves``, and the first seed's other
    keys; a row done on none keeps its first seed's cell (``missing``)."""
    merged: dict[str, dict[str, Any]] = {}
    for seed, columns in seed_cells.items():
        for column, rows in columns.items():
            for row, cell in rows.items():
                merged.setdefault(column, {}).setdefault(row, {"first": cell, "done": {}})
                if cell.get("status") == "done":
                    merged[column][row]["done"][seed] = cell
    cells: dict[str, dict[str, Any]] = {}
    for column, rows in merged.items():
        cells[column] = {}
        for row, entry in rows.items():
            done = entry["done"]
            if not done:
                cells[column][row] = entry["first"]
                continue
            rates = spread([float(cell["success_rate"]) for cell in done.values()])
            distances = [cell["final_distance"] for cell in done.values() if cell.get("final_distance") is not None]
            first = next(iter(done.values()))
            cells[column][row] = {
                **{key: value for key, value in first.items() if key != "curve"},
                "success_rate": rates["mean"], **{key: rates[key] for key in ("std", "min", "max", "n")},
                "seed_success_rates": {str(seed): cell["success_rate"] for seed, cell in done.items()},
                "episodes": sum(int(cell.get("episodes") or 0) for cell in done.values()) or None,
                "final_distance": sum(distances) / len(distances) if distances else None,
                "curves": [cell["curve"] for cell in done.values() if cell.get("curve")],
            }
    return cells



RL_TABLE_CLAIMS = (
    "PPO on the UPN latent distance beats PPO on RIL, AIL and VAE features, for fixed and varying goals",
    "UPN-RL solves the hard layout more often than the expert and than UPN imitation",
)


def _imitation_row_note(cells: dict[str, Any]) -> str:
    """What the "UPN-160 Imitation" row evaluated: how many planning steps the UPN was trained with
    (the paper's 40, or fewer) and how many it planned with at test time."""
    done = [column["upn_imitation"] for column in cells.values()
            if column.get("upn_imitation", {}).get("status") == "done"]
    trained = {c.get("trained_plan_steps") for c in done} - {None}
    if not trained:
        return ""
    tested = {c.get("plan_steps") for c in done}
    return (f" The UPN imitation row plans with {', '.join(map(str, sorted(tested)))} steps at test time, on a UPN "
            f"trained with {', '.join(map(str, sorted(trained)))} (the paper trains with 40).")


def _calibration_note(cells: dict[str, Any]) -> str:
    """Each latent reward's sigma where ``reward.start_reward`` set it (the first seed's; the same
    tasks give the same sigma), per column."""
    rows = {label: [f"{column} {cells[column][row]['reward_calibration']['sigma']:g}" for column in cells
                    if (cells[column].get(row) or {}).get("reward_calibration")]
            for row, label, *_ in PAPER_ROWS}
    parts = [f"{label} {', '.join(sigmas)}" for label, sigmas in rows.items() if sigmas]
    if not parts:
        return ""
    return (" Each latent reward is exp(-sigma H), its sigma set so that the median episode start reads the "
            "configured `reward.start_reward` on its own encoder (the paper's: sigma 1): " + "; ".join(parts) + ".")


def report_section(results: str, figures_dir: Path) -> Section:
    """The hard-reacher table (the paper's "Average Success Rate %" table), its bars and PPO curves."""
    title = "Reinforcement learning with latent-distance rewards (hard reacher)"
    loaded = load_results(results)
    if loaded is None:
        return not_run(title, "python -m upn_trl.experiments.rl_table", results, list(RL_TABLE_CLAIMS))
    summary = loaded["summary"]
    cells = summary["cells"]
    figure = plot(cells, Path(figures_dir) / "rl_table.png")
    parts = [f"![RL table and PPO curves]({figure.name})", "",
             "Success within 0.05 m on held-out test tasks of the hard layout (`reacher3_hard_fg` / `_vg`); the "
             "encoders were trained on reacher VOVG demonstrations and are frozen. The curves are the share of "
             "training episodes ending at the goal in each collected batch." + _imitation_row_note(cells)
             + _calibration_note(cells), "",
             markdown_table(cells, summary["budget"]).rstrip()]
    def done(column: str, row: str) -> dict[str, Any] | None:
        cell = cells.get(column, {}).get(row)
        return cell if cell and cell.get("status") == "done" else None

    def distance(column: str, row: str) -> float | None:
        return (done(column, row) or {}).get("final_distance")

    distance_rows = [[label, *[f"{distance(c, row):.3f}" if distance(c, row) is not None else "—" for c in cells]]
                     for row, label, *_ in PAPER_ROWS if any(distance(c, row) is not None for c in cells)]
    if distance_rows:  # still informative where success rates are all near 0
        parts += ["", "Mean final distance to the goal on the same test tasks (m; the paper reports none):", "",
                  md_table(["Feature space", *[f"{column} goals" for column in cells]], distance_rows)]

    def versus(claim_rows: tuple[str, ...]) -> tuple[list[int], list[str]]:
        outcomes, notes = [], []
        for column in cells:
            upn = done(column, "upn")
            for row in claim_rows:
                other = done(column, row)
                if upn is None or other is None:
                    continue
                outcomes.append(compare(upn["success_rate"], other["success_rate"], upn.get("episodes"),
                                        other.get("episodes")))
                notes.append(f"{column}: UPN-RL {pct(upn['success_rate'])} vs {row} {pct(other['success_rate'])}")
        return outcomes, notes

    claims = []
    for text, rows in zip(RL_TABLE_CLAIMS, (("ril", "ail", "vae"), ("expert", "upn_imitation"))):
        outcomes, notes = versus(rows)
        verdict, counts = tally(outcomes)
        claims.append(Claim(text, verdict if outcomes else "not run",
                            f"{counts}" + (f" ({'; '.join(notes)})" if notes else "; the cells have not run")))
    return Section(title, "\n".join(parts), claims, summary)


@entry_point("rl_table")
def main(cfg: DictConfig) -> None:
    configure_cpu(1)
    summary = run_table(cfg)
    print(json.dumps({column: {row: cell.get("success_rate", cell["status"]) for row, cell in cells.items()}
                      for column, cells in summary["cells"].items()}))


if __name__ == "__main__":
    main()
