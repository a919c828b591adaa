"""The results report: ``python -m upn_trl.report`` writes ``report/README.md`` and its PNG plots.

The report is a list of sections (``configs/report.yaml``), each built by a function named by its
``_target_`` from one experiment's ``results.json``:

* :func:`data_efficiency_section`, :func:`planning_steps_section`, :func:`latent_map_section`: the
  imitation experiments (:mod:`upn_trl.experiments`);
* :func:`rl_table_section`: the hard-reacher RL table (:mod:`upn_trl.experiments.rl_table`);
* another results folder plugs in as one more entry of ``sections``, e.g. the RL experiments'
  ``+sections.rl={_target_: my_module.rl_section, results: outputs/rl/results.json}``: any callable
  ``(results: str, figures_dir: Path) -> Section``.

A section has a markdown body (tables in the layout of the paper's figures, the paper's reported
numbers beside ours where its text gives them, :data:`PAPER`), its figures (written into the report
folder) and its :class:`Claim` s: the paper's claim, a verdict computed from our numbers and a
sentence with the numbers behind it; the report opens with all the claims in one table. A section
whose results file does not exist yet says how to produce it, and its claims read "not run".
The README and the plots are written atomically, with each section's summary as ``<name>.json``
beside them (``name``: the section's key in ``sections``).
"""
from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.utils import instantiate
from omegaconf import DictConfig

from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_report_config
from upn_trl.evaluate import write_json
from upn_trl.experiments import data_efficiency, latent_map, planning_steps, rl_table

#: Numbers the paper's text reports (figures without numbers are not transcribed). Success rates.
PAPER: dict[str, Any] = {
    "reacher3_vovg": {
        "expert": 0.7312,  # "expert performance is only 73.12%" (Experiments, "UPNs Learn Effective Imitation Policies")
        # "Planning more helps": 20000 demos, 38.1% with 40 planning steps, 64.44% with 160;
        # 40000 demos: 64.78% with 40 steps.
        "upn_plan_steps": {20000: {40: 0.381, 160: 0.6444}, 40000: {40: 0.6478}},
    },
}


@dataclass
class Claim:
    """A claim of the paper and what our runs say about it.

    Attributes:
        text: the claim, in the paper's words or close to them.
        verdict: ``supported``, ``partly supported``, ``not supported``, ``inconclusive`` or ``not run``.
        evidence: one sentence with the numbers the verdict was computed from.
    """

    text: str
    verdict: str
    evidence: str


@dataclass
class Section:
    """One part of the report: ``title``, markdown ``body``, its ``claims`` and ``summary`` (JSON)."""

    title: str
    body: str
    claims: list[Claim] = field(default_factory=list)
    summary: dict[str, Any] | None = None


def _pct(value: float | None) -> str:
    return "—" if value is None else f"{100 * value:.1f}%"


def _spread(entry: dict[str, Any]) -> str:
    """``mean`` or ``mean ± std (min–max, n seeds)`` of a success-rate spread."""
    if entry["n"] == 1:
        return _pct(entry["mean"])
    return f"{_pct(entry['mean'])} ± {100 * entry['std']:.1f} ({_pct(entry['min'])}–{_pct(entry['max'])}, {entry['n']} seeds)"


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def _verdict(hits: int, total: int) -> str:
    if total == 0:
        return "inconclusive"
    return "supported" if hits == total else "not supported" if hits == 0 else "partly supported"


def compare(a: float, b: float, trials_a: int | None, trials_b: int | None) -> int:
    """+1 if success rate ``a`` is above ``b`` by more than two standard errors of their difference
    (two proportions from ``trials_a`` and ``trials_b`` test episodes, pooled), -1 if below, 0 if
    the difference is within that noise. Without trial counts, a plain comparison.

    Examples:
        >>> compare(0.01, 0.0, 100, 100), compare(0.40, 0.20, 100, 100), compare(0.2, 0.4, None, None)
        (0, 1, -1)
    """
    if not trials_a or not trials_b:
        return (a > b) - (a < b)
    pooled = (a * trials_a + b * trials_b) / (trials_a + trials_b)
    noise = 2 * math.sqrt(max(pooled * (1 - pooled), 0.0) * (1 / trials_a + 1 / trials_b))
    return 0 if abs(a - b) <= noise else (1 if a > b else -1)


def _tally(outcomes: list[int]) -> tuple[str, str]:
    """Verdict and counts for comparisons that should all come out +1 (the paper's claim)."""
    wins, losses, ties = outcomes.count(1), outcomes.count(-1), outcomes.count(0)
    if not outcomes or ties == len(outcomes):
        verdict = "inconclusive"
    elif wins == len(outcomes):
        verdict = "supported"
    elif wins:
        verdict = "partly supported"
    else:
        verdict = "not supported"
    return verdict, f"{wins} of {len(outcomes)} comparisons in favour, {losses} against, {ties} within the sampling noise"


class UnreadableResultsError(ValueError):
    """A section's results file exists but is not the JSON its experiment writes."""


def _load(results: str | Path) -> dict[str, Any] | None:
    path = Path(results)
    if not path.exists():
        return None
    try:
        loaded = json.loads(path.read_text())
        if not isinstance(loaded, dict) or "summary" not in loaded:
            raise ValueError("no 'summary' entry")
        return loaded
    except (ValueError, UnicodeDecodeError) as error:
        raise UnreadableResultsError(f"{path}: unreadable results ({error}); rerun the experiment to rewrite it") from None


def _not_run(title: str, command: str, results: str | Path, claims: list[str]) -> Section:
    body = f"_Not run yet: no `{results}`. Produce it with `{command}`._"
    return Section(title, body, [Claim(text, "not run", f"no results at {results}") for text in claims])


DATA_EFFICIENCY_CLAIMS = (
    "UPN outperforms RIL and AIL at every dataset size, in every setting",
    "AIL improves with more demonstrations",
)


def data_efficiency_section(results: str, figures_dir: Path, title: str = "Imitation: success vs number of demonstrations",
                            figure: str = "data_efficiency.png", condition: str | None = None,
                            command: str = "python -m upn_trl.experiments.data_efficiency",
                            growth_claim: bool = True) -> Section:
    """Success vs number of demonstrations (the paper's four-panel figure). Another run of the
    experiment (e.g. ``experiments/data_efficiency_equal_updates``) is one more section with its
    own ``title``, ``figure`` file name and ``condition``, which its claims' text ends with
    (``growth_claim=False``: a run with one dataset size, which says nothing about AIL's growth)."""
    claim_texts = [text if condition is None else f"{text} ({condition})" for text in DATA_EFFICIENCY_CLAIMS]
    claim_texts = claim_texts if growth_claim else claim_texts[:1]
    loaded = _load(results)
    if loaded is None:
        return _not_run(title, command, results, claim_texts)
    summary = loaded["summary"]
    figure = data_efficiency.plot(summary, Path(figures_dir) / figure)
    parts = [f"![success vs demonstrations]({figure.name})", "",
             "Success within 0.05 m on held-out test tasks (mean over seeds; ± std, range). The paper gives "
             "these curves as a figure only; the one number its text states is the expert's on reacher VOVG."]
    upn_vs_best: list[int] = []
    ail_growth: list[int] = []
    examples = []
    for task in [t for t in data_efficiency.PAPER_PANELS if t in summary["tasks"]] + \
            [t for t in summary["tasks"] if t not in data_efficiency.PAPER_PANELS]:
        entry = summary["tasks"][task]
        episodes = entry.get("episodes")
        methods = [m for m in ("upn", "ail", "ril") if m in entry["methods"]] + \
                  [m for m in entry["methods"] if m not in ("upn", "ail", "ril")]
        sizes = sorted({p["num_demos"] for m in methods for p in entry["methods"][m]})
        by = {m: {p["num_demos"]: p["success_rate"] for p in entry["methods"][m]} for m in methods}
        rows = []
        for n in sizes:
            rows.append([str(n)] + [_spread(by[m][n]) if n in by[m] else "—" for m in methods])
            if "upn" in by and n in by["upn"] and any(n in by[m] for m in methods if m != "upn"):
                upn = by["upn"][n]
                best = max((by[m][n] for m in methods if m != "upn" and n in by[m]), key=lambda e: e["mean"])
                trials = (episodes * upn["n"] if episodes else None, episodes * best["n"] if episodes else None)
                upn_vs_best.append(compare(upn["mean"], best["mean"], *trials))
                examples.append(f"{task} n={n}: UPN {_pct(upn['mean'])} vs best baseline {_pct(best['mean'])}")
        paper_expert = PAPER.get(task, {}).get("expert")
        references = ", ".join(f"{name} {_pct(entry[name]['success_rate'])}" for name in ("expert", "greedy", "random")
                               if name in entry)
        if paper_expert is not None:
            references += f"; paper's expert {_pct(paper_expert)}"
        parts += ["", f"**{data_efficiency.TITLES.get(task, task)}** ({references}; {episodes} test tasks per cell)", "",
                  _table(["demos", *[m.upper() for m in methods]], rows)]
        if "ail" in by and len(by["ail"]) > 1:
            first, last = by["ail"][min(by["ail"])], by["ail"][max(by["ail"])]
            ail_growth.append(compare(last["mean"], first["mean"], episodes and episodes * last["n"],
                                      episodes and episodes * first["n"]))
    verdict_1, counts_1 = _tally(upn_vs_best)
    verdict_2, counts_2 = _tally(ail_growth)
    claims = [Claim(claim_texts[0], verdict_1,
                    f"UPN vs the better baseline at each (setting, size): {counts_1}"
                    + (f" ({'; '.join(examples[:4])})" if examples else ""))]
    if growth_claim:
        claims.append(Claim(claim_texts[1], verdict_2, f"AIL at its largest vs smallest size, per setting: {counts_2}"))
    return Section(title, "\n".join(parts), claims, summary)


def _paper_planning_steps_note(task: str | None) -> str:
    """Where the paper's planning-steps numbers are: rows of the table when this run is on the
    paper's task, else a sentence (they are not comparable with another task's rows)."""
    if PAPER.get(task, {}).get("upn_plan_steps"):
        return "Rows marked (paper) are the paper's numbers for this task."
    parts = [f"{n:,} demos: {', '.join(f'{_pct(v)} with {k} steps' for k, v in sorted(values.items()))}"
             for task_name, entry in PAPER.items() for n, values in sorted(entry.get("upn_plan_steps", {}).items())]
    return ("The paper reports this only on reacher VOVG (" + "; ".join(parts) + "), a different task, so it has no row here."
            if parts else "")


PLANNING_STEPS_CLAIM = "More planning steps at test time help: 160 steps beat 40 (for a UPN trained with 40)"


def planning_steps_section(results: str, figures_dir: Path) -> Section:
    """Success vs test-time planning steps (the paper's planning-steps figure, both panels)."""
    title = "Planning steps at test time"
    loaded = _load(results)
    if loaded is None:
        return _not_run(title, "python -m upn_trl.experiments.planning_steps", results, [PLANNING_STEPS_CLAIM])
    summary = loaded["summary"]
    figure = planning_steps.plot(summary, Path(figures_dir) / "planning_steps.png")
    task = summary.get("task")
    steps = sorted({p["plan_steps"] for e in summary["sizes"] for p in e["points"]})
    rows = []
    for entry in summary["sizes"]:
        points = {p["plan_steps"]: p for p in entry["points"]}
        rows.append([str(entry["num_demos"])] + [
            f"{_spread(points[s]['success_rate'])} ({points[s]['final_distance']['mean']:.3f} m)" if s in points else "—"
            for s in steps])
    paper = PAPER.get(task, {}).get("upn_plan_steps", {})
    for n, values in sorted(paper.items()):
        rows.append([f"{n} (paper)"] + [_pct(values.get(s)) if s in values else "" for s in steps])
    parts = [f"![success vs planning steps]({figure.name})", "",
             f"{data_efficiency.TITLES.get(task, task)}, UPN trained with {summary.get('train_plan_steps')} planning "
             f"updates; success on held-out test tasks (mean final distance in brackets) for each number of "
             f"planning updates at test time. Expert: {_pct(summary.get('expert', {}).get('success_rate'))}"
             + (f" (paper: {_pct(PAPER[task]['expert'])})" if "expert" in PAPER.get(task, {}) else "")
             + ". " + _paper_planning_steps_note(task), "",
             _table(["demos", *[f"{s} steps" for s in steps]], rows)]
    pair = planning_steps.comparison_steps(summary)
    if pair is None:
        claim = Claim(PLANNING_STEPS_CLAIM, "inconclusive", "fewer than two planning-step values were swept")
    else:
        low, high = pair
        episodes = summary.get("episodes")
        outcomes, notes = [], []
        for entry in summary["sizes"]:
            points = {p["plan_steps"]: p for p in entry["points"]}
            a, b = points[low]["success_rate"], points[high]["success_rate"]
            outcomes.append(compare(b["mean"], a["mean"], episodes and episodes * b["n"], episodes and episodes * a["n"]))
            notes.append(f"{entry['num_demos']} demos: {_pct(a['mean'])} with {low} vs {_pct(b['mean'])} with {high} steps "
                         f"(final distance {points[low]['final_distance']['mean']:.3f} vs "
                         f"{points[high]['final_distance']['mean']:.3f} m)")
        verdict, counts = _tally(outcomes)
        claim = Claim(PLANNING_STEPS_CLAIM, verdict, f"{counts}: " + "; ".join(notes))
    return Section(title, "\n".join(parts), [claim], summary)


LATENT_MAP_CLAIM = "The learned latent distance is obstacle-aware"


def latent_map_section(results: str, figures_dir: Path) -> Section:
    """The latent distance on the arena (the paper's latent-space visualisation), per robot."""
    title = "Latent distance on the arena"
    loaded = _load(results)
    if loaded is None:
        return _not_run(title, "python -m upn_trl.experiments.latent_map checkpoints=[...]", results, [LATENT_MAP_CLAIM])
    summary = loaded["summary"]
    parts = ["Latent distance from the starred initial pose to random final poses, colour-mapped at each final "
             "end-effector position (lighter: larger), beside the Euclidean distance and the length of the "
             "shortest collision-free path. An obstacle-aware latent distance ranks the poses like the path length "
             "(a positive Spearman rank correlation) more than like the Euclidean distance; the claim is counted "
             "as supported for a robot when ρ(latent, path) > max(ρ(latent, Euclidean), 0)."]
    rows, hits, notes = [], 0, []
    for record in loaded["cells"]:
        result = record["result"]
        task = result["task"]
        image = latent_map.background(task, result, int(record["cell"]["seed"]), int(record["cell"]["layout_index"]))
        figure = latent_map.plot(result, image, Path(figures_dir) / f"latent_map_{task}.png")
        parts += ["", f"![latent map {task}]({figure.name})"]
        path_rho, euclid_rho = result["spearman_latent_vs_path"], result["spearman_latent_vs_euclidean"]
        rows.append([data_efficiency.TITLES.get(task, task), str(len(result["latent_distance"])), f"{path_rho:.2f}",
                     f"{euclid_rho:.2f}", f"{result['spearman_path_vs_euclidean']:.2f}"])
        hits += path_rho > max(euclid_rho, 0.0)
        notes.append(f"{task}: ρ(latent, path) = {path_rho:.2f} vs ρ(latent, Euclidean) = {euclid_rho:.2f}")
    parts += ["", _table(["robot", "poses", "ρ(latent, path length)", "ρ(latent, Euclidean)", "ρ(path, Euclidean)"], rows)]
    claim = Claim(LATENT_MAP_CLAIM, _verdict(hits, len(rows)), "; ".join(notes) or "no checkpoints")
    return Section(title, "\n".join(parts), [claim], summary)


RL_TABLE_CLAIMS = (
    "PPO on the UPN latent distance beats PPO on RIL, AIL and VAE features, for fixed and varying goals",
    "UPN-RL solves the hard layout more often than the expert and than UPN imitation",
)


def _imitation_row_note(cells: dict[str, Any]) -> str:
    """What the "UPN-160 Imitation" row evaluated: how many planning steps the UPN was trained with
    (the paper's 40, or fewer) and how many it planned with at test time."""
    trained = {c.get("trained_plan_steps") for column in cells.values() for row, c in column.items()
               if row == "upn_imitation" and c.get("status") == "done"} - {None}
    if not trained:
        return ""
    tested = {c.get("plan_steps") for column in cells.values() for row, c in column.items()
              if row == "upn_imitation" and c.get("status") == "done"}
    return (f" The UPN imitation row plans with {', '.join(map(str, sorted(tested)))} steps at test time, on a UPN "
            f"trained with {', '.join(map(str, sorted(trained)))} (the paper trains with 40).")


def rl_table_section(results: str, figures_dir: Path) -> Section:
    """The hard-reacher table (the paper's "Average Success Rate %" table), its bars and PPO curves."""
    title = "Reinforcement learning with latent-distance rewards (hard reacher)"
    loaded = _load(results)
    if loaded is None:
        return _not_run(title, "python -m upn_trl.experiments.rl_table", results, list(RL_TABLE_CLAIMS))
    summary = loaded["summary"]
    cells = summary["cells"]
    figure = rl_table.plot(cells, Path(figures_dir) / "rl_table.png")
    parts = [f"![RL table and PPO curves]({figure.name})", "",
             "Success within 0.05 m on held-out test tasks of the hard layout (`reacher3_hard_fg` / `_vg`); the "
             "encoders were trained on reacher VOVG demonstrations and are frozen. The curves are the share of "
             "training episodes ending at the goal in each collected batch." + _imitation_row_note(cells), "",
             rl_table.markdown_table(cells, summary["budget"]).rstrip()]
    def done(column: str, row: str) -> dict[str, Any] | None:
        cell = cells.get(column, {}).get(row)
        return cell if cell and cell.get("status") == "done" else None

    def distance(column: str, row: str) -> float | None:
        return (done(column, row) or {}).get("final_distance")

    distance_rows = [[label, *[f"{distance(c, row):.3f}" if distance(c, row) is not None else "—" for c in cells]]
                     for row, label, *_ in rl_table.PAPER_ROWS if any(distance(c, row) is not None for c in cells)]
    if distance_rows:  # still informative where success rates are all near 0
        parts += ["", "Mean final distance to the goal on the same test tasks (m; the paper reports none):", "",
                  _table(["Feature space", *[f"{column} goals" for column in cells]], distance_rows)]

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
                notes.append(f"{column}: UPN-RL {_pct(upn['success_rate'])} vs {row} {_pct(other['success_rate'])}")
        return outcomes, notes

    claims = []
    for text, rows in zip(RL_TABLE_CLAIMS, (("ril", "ail", "vae"), ("expert", "upn_imitation"))):
        outcomes, notes = versus(rows)
        verdict, counts = _tally(outcomes)
        claims.append(Claim(text, verdict if outcomes else "not run",
                            f"{counts}" + (f" ({'; '.join(notes)})" if notes else "; the cells have not run")))
    return Section(title, "\n".join(parts), claims, summary)


def render(sections: Mapping[str, Section]) -> str:
    """The report's markdown: the claims table, then each section."""
    claims = [c for s in sections.values() for c in s.claims]
    lines = ["# Results", "", "Written by `python -m upn_trl.report` from the experiments' results "
             "(`configs/report.yaml` lists the sections). Verdicts are computed from the numbers below.", "",
             _table(["claim (paper)", "our runs", "evidence"], [[c.text, f"**{c.verdict}**", c.evidence] for c in claims])]
    for section in sections.values():
        lines += ["", f"## {section.title}", "", section.body]
    return "\n".join(lines) + "\n"


def write_report(sections: Mapping[str, Section], out_dir: str | Path) -> Path:
    """Writes ``README.md`` (atomically) and each section's summary as ``<name>.json`` into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, section in sections.items():
        if section.summary is not None:
            write_json(section.summary, out_dir / f"{name}.json")
    path = out_dir / "README.md"
    tmp = path.with_name(".README.md.tmp")
    tmp.write_text(render(sections))
    os.replace(tmp, path)
    return path


def build_report(cfg: DictConfig) -> Path:
    """Builds every section of ``cfg.sections`` (in order) and writes the report to ``cfg.out_dir``;
    nothing is written if a section fails.

    Raises:
        ConfigError: a section's results file is unreadable (named, with the section's key).
    """
    out_dir = Path(cfg.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sections = {}
    for name, section_cfg in cfg.sections.items():
        build = instantiate(section_cfg, _partial_=True)  # called here, so its errors are not wrapped by Hydra
        try:
            sections[str(name)] = build(figures_dir=out_dir)
        except UnreadableResultsError as error:
            raise ConfigError(f"sections.{name}.results: {error}") from None
    return write_report(sections, out_dir)


@entry_point("report")
def main(cfg: DictConfig) -> None:
    validate_report_config(cfg)
    path = build_report(cfg)
    print(path)


if __name__ == "__main__":
    main()
