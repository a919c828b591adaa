"""The hard-reacher RL table as read: its markdown (the paper's layout, its numbers beside ours),
its plot, the merge of the seeds' cells and the report's section with the verdicts. The runner,
``upn_trl.experiments.rl_table``, writes the cells these read."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from upn_trl.experiments.data_efficiency import spread
from upn_trl.experiments.verdicts import Claim, Section, compare, load_results, md_table, not_run, pct, tally
from upn_trl.plots import save_figure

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
