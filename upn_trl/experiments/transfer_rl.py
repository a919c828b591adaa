"""PPO with a transferred reward, over training seeds: ``python -m upn_trl.experiments.transfer_rl``.

The paper's transfer experiments (Sec. 5.3, "Transfer Across Robots") train PPO on a robot the
encoder never saw, rewarded by the encoder's latent distance to a goal image, and compare that
reward with others (RIL's, AIL's and VAE's features; a privileged spatial distance). This runner is
that comparison on one ``train_rl`` config (``train_config``, e.g. ``ppo_ant``): one cell per
(row, training seed), where a row is a reward, given as ``train_rl`` overrides
(``reward=upn_point``), and every cell gets the budget ``overrides`` too.

Each cell is one ``upn_trl.train_rl`` run in ``<out_dir>/runs/<row>-s<seed>``, its result (the
held-out evaluation: success, start and final distance, steps before the first done, and, for a
robot without an expert, a random policy on the same tasks) and its training curves in
``<out_dir>/cells/<row>-s<seed>.json``. A rerun skips finished cells; a cell killed half-way
resumes from its PPO checkpoint (``train_rl``'s own); more seeds or rows extend the grid. A row
whose encoder checkpoint is missing is skipped with the command that makes it (``encoders``) and
runs on the next call; its finished cells are gathered all the same, so cells kept from another
machine (``report/cells/<name>/``, copied into ``<out_dir>/cells/``) rebuild the results. Each
training seed is evaluated on its own held-out test tasks (the test split, sampled with that
seed), so the seeds also vary the test set.

Results: ``results.json`` (per row: mean, std and range over seeds), ``transfer_rl.png`` (training
success and final distance against env steps, the mean over seeds with its range) and the report
section.
"""
from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from upn_trl.checkpoint import verify_checkpoint
from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_train_rl_config, validate_transfer_rl_config
from upn_trl.experiments.data_efficiency import spread
from upn_trl.experiments.grid import Cell, cell_path, compose_config, print_outcome, run_experiment
from upn_trl.experiments.latent_map import checkpoint_digest
from upn_trl.experiments.rl_table import training_curve
from upn_trl.experiments.verdicts import Claim, Section, compare, load_results, md_table, not_run, pct, tally
from upn_trl.plots import save_figure
from upn_trl.train_rl import train_rl

CLAIMS = (
    "PPO on the transferred UPN reward reaches goals more often than a random policy",
    "PPO on the transferred UPN reward beats PPO on the other learned rewards",
)
#: the claim a ``reference_row`` (a privileged reward) adds: the paper's pushing result
REFERENCE_CLAIM = "PPO on the transferred UPN reward approaches PPO on the privileged reward"
CURVES = (("success_rate", "training success (%)", 100.0), ("final_distance", "final distance to the goal", 1.0))


def rl_config(cfg: DictConfig, row: str, seed: int) -> DictConfig:
    """The composed ``train_rl`` config of one cell."""
    overrides = [*cfg.rows[row], *cfg.overrides, f"seed={seed}",
                 f"out_dir={Path(cfg.out_dir) / 'runs' / f'{row}-s{seed}'}"]
    return compose_config(cfg.train_config, overrides)


def run_cell(rl_cfg: DictConfig) -> dict[str, Any]:
    """One PPO run (resumed if it was cut short) and its training curves."""
    result = train_rl(rl_cfg)
    result.pop("gif", None)  # a path, in the run's folder
    return {**result, "curves": {name: training_curve(rl_cfg, name) for name, *_ in CURVES}}


def build_cells(cfg: DictConfig) -> tuple[list[Cell], dict[str, str]]:
    """The cells of every row whose encoder exists, seeds inner; and ``{row: command}`` for the rows
    whose encoder checkpoint is missing. A missing encoder's finished cells (kept from another
    machine, e.g. ``report/cells/``) are still gathered: a finished cell needs no encoder."""
    cells, missing = [], {}
    for row in cfg.rows:
        first = rl_config(cfg, row, int(cfg.seeds[0]))
        checkpoint = OmegaConf.select(first, "reward.transform.checkpoint")
        digest = None
        if checkpoint is not None:
            try:
                digest = checkpoint_digest(checkpoint)
            except FileNotFoundError:
                command = str(OmegaConf.select(cfg, f"encoders.{row}", default=None) or f"(no command for {checkpoint})")
                kept = finished_cells_without_encoder(cfg, row, command)
                cells += kept
                if len(kept) < len(cfg.seeds):
                    missing[row] = command
                    print(f"{row}: encoder {checkpoint} is missing; make it with: {command}")
                continue
        for seed in cfg.seeds:
            rl_cfg = rl_config(cfg, row, int(seed)) if seed != cfg.seeds[0] else first
            validate_train_rl_config(rl_cfg)
            cells.append(Cell(f"{row}-s{seed}", cell_key(cfg, row, int(seed), digest), functools.partial(run_cell, rl_cfg)))
    return cells, missing


def cell_key(cfg: DictConfig, row: str, seed: int, encoder_digest: str | None) -> dict[str, Any]:
    """What a cell is: compared with a finished cell's record on every rerun."""
    return {"row": row, "seed": seed, "train_config": str(cfg.train_config),
            "overrides": [*cfg.rows[row], *cfg.overrides], "encoder_digest": encoder_digest}


def finished_cells_without_encoder(cfg: DictConfig, row: str, command: str) -> list[Cell]:
    """The row's finished cells in ``<out_dir>/cells/``, keyed by the encoder digest each recorded
    (its encoder is gone, so it cannot be checked; every other setting still is, by the grid). A
    cell that cannot run (its file turned out unreadable) says how to make the encoder."""
    def needs_encoder() -> dict[str, Any]:
        raise ConfigError(f"{row}: its encoder is missing and its kept cell is unreadable; make the encoder with: {command}")

    cells = []
    for seed in cfg.seeds:
        path = cell_path(cfg.out_dir, f"{row}-s{seed}")
        try:
            record = json.loads(path.read_text())
            digest = record["cell"]["encoder_digest"]
            if not isinstance(record["result"], dict):
                continue
        except (OSError, ValueError, TypeError, KeyError):  # absent or unreadable: the seed waits for its encoder
            continue
        cells.append(Cell(f"{row}-s{seed}", cell_key(cfg, row, int(seed), digest), needs_encoder))
    return cells


def _by_row(records: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    """The cells' results per row, in the order the rows first appear."""
    by_row: dict[str, list[dict[str, Any]]] = {}
    for record in records:
        by_row.setdefault(record["cell"]["row"], []).append(record["result"])
    return by_row


def summarize(records: list[dict[str, Any]], missing: dict[str, str] | None = None) -> dict[str, Any]:
    """Per row (in order): success, distances and steps over seeds, and the random policy on the same
    tasks; the episodes behind each row (for the two-proportion comparisons)."""
    rows = {}
    for row, results in _by_row(records).items():
        entry = {key: spread([r[key] for r in results])
                 for key in ("success_rate", "start_distance", "final_distance", "episode_steps", "train_wall_s")}
        entry["seeds"] = len(results)
        entry["episodes"] = int(sum(r["episodes"] for r in results))
        entry["reward"] = results[0]["reward"]
        if results[0].get("random_success_rate") is not None:
            entry["random"] = {key: spread([r[f"random_{key}"] for r in results])
                               for key in ("success_rate", "final_distance", "episode_steps")}
        if results[0].get("expert_success_rate") is not None:
            entry["expert"] = spread([r["expert_success_rate"] for r in results])
        entry["env_steps"] = int(results[0]["env_steps"])
        rows[row] = entry
    return {"rows": rows, "missing": dict(missing or {})}


def _mean_curve(results: list[dict[str, Any]], name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """Steps and the mean, min and max over seeds of one training curve (cut to the shortest)."""
    curves = [r.get("curves", {}).get(name) or [] for r in results]
    length = min(len(c) for c in curves) if curves else 0
    if not length:
        return None
    values = np.asarray([[v for _, v in c[:length]] for c in curves], np.float64)
    steps = np.asarray([s for s, _ in curves[0][:length]], np.float64)
    return steps, values.mean(0), values.min(0), values.max(0)


def plot(results: dict[str, Any], path: str | Path) -> Path:
    """Each row's training success and final distance against env steps: the mean over seeds and
    its range."""
    import matplotlib.pyplot as plt

    by_row = _by_row(results["cells"])
    fig, axes = plt.subplots(1, len(CURVES), figsize=(5.2 * len(CURVES), 3.6), squeeze=False)
    for ax, (name, label, scale) in zip(axes[0], CURVES):
        for row, row_results in by_row.items():
            curve = _mean_curve(row_results, name)
            if curve is None:
                continue
            steps, mean, low, high = curve
            line, = ax.plot(steps, scale * mean, label=f"{row} ({len(row_results)} seeds)")
            ax.fill_between(steps, scale * low, scale * high, color=line.get_color(), alpha=0.2)
        ax.set_xlabel("environment steps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{results['config']['train_config']}: PPO, mean over training seeds (band: their range)", fontsize=9)
    return save_figure(fig, path)


def run(cfg: DictConfig) -> dict[str, Any]:
    """Runs (or resumes) the grid of ``cfg`` and writes its results; returns them."""
    validate_transfer_rl_config(cfg)
    cells, missing = build_cells(cfg)
    return run_experiment(cfg, "transfer_rl", cells, functools.partial(summarize, missing=missing),
                          lambda results, out_dir: {"transfer_rl": plot(results, out_dir / "transfer_rl.png")})


def _fmt(entry: dict[str, float], unit: str = "", scale: float = 1.0, digits: int = 2) -> str:
    mean = f"{scale * entry['mean']:.{digits}f}{unit}"
    if entry["n"] == 1:
        return mean
    return f"{mean} ± {scale * entry['std']:.{digits}f} ({scale * entry['min']:.{digits}f}–{scale * entry['max']:.{digits}f})"


def report_section(results: str, figures_dir: Path, title: str = "Transfer across robots: PPO on the ant",
                   command: str = "python -m upn_trl.experiments.transfer_rl", figure: str = "transfer_rl.png",
                   reference_row: str | None = None, paper: str | None = None) -> Section:
    """The rows' evaluation over seeds, beside a random policy, the curves and the computed verdicts
    (``figure``: the curves' file name in ``figures_dir``; ``reference_row``: the claim a privileged
    row adds, listed as not run before the results exist; ``paper``: the paper's result, quoted
    beside ours). Each claim names the ``train_config`` and the budget ``overrides`` it was measured on."""
    loaded = load_results(results)
    if loaded is None:
        return not_run(title, command, results, [*CLAIMS, *([REFERENCE_CLAIM] if reference_row else [])])
    summary, config = loaded["summary"], loaded["config"]
    figure = plot(loaded, Path(figures_dir) / figure)
    rows = summary["rows"]
    table = []
    for row, entry in rows.items():
        table.append([f"`{row}`", str(entry["seeds"]), _fmt(entry["success_rate"], "%", 100, 1),
                      _fmt(entry["start_distance"]), _fmt(entry["final_distance"]), _fmt(entry["episode_steps"], digits=0)])
    first = next((entry for entry in rows.values() if "random" in entry), None)
    if first is not None:
        table.append(["random policy (the same tasks)", str(first["seeds"]), _fmt(first["random"]["success_rate"], "%", 100, 1),
                      _fmt(first["start_distance"]), _fmt(first["random"]["final_distance"]),
                      _fmt(first["random"]["episode_steps"], digits=0)])
    expert = next((entry for entry in rows.values() if "expert" in entry), None)
    if expert is not None:
        table.append(["expert (the same tasks)", str(expert["seeds"]), _fmt(expert["expert"], "%", 100, 1), "", "", ""])
    budget = ", ".join(config["overrides"]) or "the config's own budget"
    per_seed = {entry["episodes"] // entry["seeds"] for entry in rows.values()}
    parts = [f"`{command}`: PPO (`{config['train_config']}`) on each row's reward, {budget}, training seeds "
             f"{list(config['seeds'])}; each seed evaluated on {'/'.join(map(str, sorted(per_seed)))} held-out test "
             "tasks of its own (mean ± std over seeds, range in brackets). Distances in the "
             "robot's metres; steps: to the first done (a fall ends an ant's or a humanoid's episode) or the horizon.", "",
             f"![PPO curves]({figure.name})", "",
             md_table(["reward (row)", "seeds", "success", "start distance", "final distance", "steps"], table)]
    if paper:
        parts += ["", f"The paper: {paper}"]
    if summary.get("missing"):
        parts += ["", "Rows not run, their encoder missing (make it, then rerun):", ""]
        parts += [f"- `{row}`: `{make}`" for row, make in summary["missing"].items()]
    # the budget too: one train_config may run at several (transfer_push, transfer_push_long)
    measured_on = ", ".join([config["train_config"], *config["overrides"]])
    claims = [dataclasses.replace(claim, text=f"{claim.text} ({measured_on})") for claim in _claims(rows, config)]
    return Section(title, "\n".join(parts), claims, summary)


def _claims(rows: dict[str, Any], config: dict[str, Any]) -> list[Claim]:
    upn = rows.get(config["claim_row"])
    if upn is None:
        return [Claim(text, "not run", f"row {config['claim_row']!r} has not run") for text in CLAIMS]
    distance = (f"; final distance {upn['final_distance']['mean']:.2f} from {upn['start_distance']['mean']:.2f}")
    if "random" in upn:
        random = upn["random"]
        outcome = compare(upn["success_rate"]["mean"], random["success_rate"]["mean"], upn["episodes"], upn["episodes"])
        verdict, counts = tally([outcome])
        first = Claim(CLAIMS[0], verdict, f"{counts} ({config['claim_row']} {pct(upn['success_rate']['mean'])} vs random "
                                          f"{pct(random['success_rate']['mean'])} over {upn['episodes']} episodes{distance}, "
                                          f"random {random['final_distance']['mean']:.2f})")
    else:
        first = Claim(CLAIMS[0], "not run", "no random-policy baseline in these results (the robot has an expert)")
    others = [row for row in config["compare_rows"] if row in rows]
    outcomes = [compare(upn["success_rate"]["mean"], rows[row]["success_rate"]["mean"], upn["episodes"], rows[row]["episodes"])
                for row in others]
    verdict, counts = tally(outcomes)
    notes = "; ".join(f"{config['claim_row']} {pct(upn['success_rate']['mean'])} vs {row} {pct(rows[row]['success_rate']['mean'])}"
                      for row in others)
    second = Claim(CLAIMS[1], verdict if outcomes else "not run",
                   f"{counts} ({notes})" if outcomes else
                   f"none of {', '.join(config['compare_rows'])} has run" if config["compare_rows"] else
                   "no other learned reward to compare with yet (compare_rows is empty)")
    reference = config.get("reference_row")
    if not reference:
        return [first, second]
    if reference not in rows:
        return [first, second, Claim(REFERENCE_CLAIM, "not run", f"row {reference!r} has not run")]
    ref = rows[reference]
    outcome = compare(upn["success_rate"]["mean"], ref["success_rate"]["mean"], upn["episodes"], ref["episodes"])
    beats_random = "random" in ref and compare(ref["success_rate"]["mean"], ref["random"]["success_rate"]["mean"],
                                               ref["episodes"], ref["episodes"]) > 0
    # approaching a reference that itself learnt nothing says nothing
    verdict = "not supported" if outcome < 0 else "supported" if beats_random else "inconclusive"
    note = (f"{config['claim_row']} {pct(upn['success_rate']['mean'])} vs {reference} {pct(ref['success_rate']['mean'])}"
            f" over {upn['episodes']} / {ref['episodes']} episodes"
            + ("" if beats_random else f"; {reference} itself is not above a random policy"))
    return [first, second, Claim(REFERENCE_CLAIM, verdict, note)]


@entry_point("experiments/transfer_ant")
def main(cfg: DictConfig) -> None:
    print_outcome(cfg, run(cfg))


if __name__ == "__main__":
    main()
