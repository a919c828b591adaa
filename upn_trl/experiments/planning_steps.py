"""Success vs planning steps at test time for a UPN trained with 40 (the paper's "Planning more
helps" figure: on reacher VOVG, 38.1% with 40 steps vs 64.44% with 160 for 20k demos).

    python -m upn_trl.experiments.planning_steps                       # CPU-sized (see the config)
    python -m upn_trl.experiments.planning_steps --config-name experiments/planning_steps_paper

Cells: one ``expert`` cell (the reference controllers on the test tasks); per (number of demos,
seed) one ``train`` cell (:func:`upn_trl.train.train` of the task's training config with the
experiment's ``train`` values, 40 planning updates by default) and one ``eval`` cell per number of
test-time planning updates (the best checkpoint's planner rebuilt with ``optim_steps=k``, MPC on
the same ``episodes`` test tasks). Results: ``<out_dir>/cells/*.json``, ``results.json`` and
``planning_steps.png``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from upn_trl.checkpoint import load_planner
from upn_trl.cli import entry_point
from upn_trl.config_checks import validate_planning_steps_config, validate_train_config
from upn_trl.evaluate import evaluate
from upn_trl.experiments.data_efficiency import TITLES, expert_cell, spread
from upn_trl.experiments.grid import Cell, compose_config, merge_into, print_outcome, run_experiment
from upn_trl.plots import save_figure
from upn_trl.train import train
from upn_trl.experiments.verdicts import Claim, PAPER, Section, compare, format_spread, load_results, md_table, not_run, pct, tally


def cell_train_config(cfg: DictConfig, num_demos: int, seed: int, run_id: str) -> DictConfig:
    out_dir = Path(cfg.out_dir)
    overrides = [
        f"seed={seed}",
        f"data.num_demos={num_demos}",
        f"data.seed={seed}",
        f"data.dir={out_dir / 'data' / f'{cfg.task}-n{num_demos}-s{seed}'}",
        f"eval.episodes={int(cfg.episodes)}",
        f"eval.seed={int(cfg.seed)}",
        f"name={cfg.name}-{run_id.replace('/', '-')}",
        f"out_dir={out_dir / 'runs' / run_id}",
    ]
    train_cfg = merge_into(compose_config(cfg.train_config, overrides), cfg.train)
    validate_train_config(train_cfg)
    return train_cfg


def build_cells(cfg: DictConfig) -> list[Cell]:
    """Every cell, in run order: the expert, then per (size, seed) its training and its evaluations."""
    task = str(cfg.task)
    settings = OmegaConf.to_container(cfg.train, resolve=True)
    first = None
    cells: list[Cell] = []
    for n in cfg.num_demos:
        for seed in cfg.seeds:
            run_id = f"{task}/n{n}-s{seed}"
            train_cfg = cell_train_config(cfg, int(n), int(seed), run_id)
            first = first or train_cfg
            base = {"task": task, "num_demos": int(n), "seed": int(seed), "train_config": str(cfg.train_config),
                    "settings": settings}
            checkpoint = Path(train_cfg.out_dir) / "checkpoints" / "best"

            def run_train(train_cfg=train_cfg) -> dict[str, Any]:
                return train(train_cfg)

            group = f"{task}/n{n}-s{seed}"  # the training and its evaluations: one shard
            cells.append(Cell(f"{task}/train/n{n}-s{seed}", {**base, "stage": "train",
                                                              "train_plan_steps": int(train_cfg.planner.optim_steps)}, run_train,
                              group))
            for steps in cfg.test_plan_steps:
                def run_eval(steps=int(steps), checkpoint=checkpoint, train_cfg=train_cfg) -> dict[str, Any]:
                    planner, config = load_planner(checkpoint, optim_steps=steps)
                    results = evaluate(planner, config["task"], episodes=int(cfg.episodes), seed=int(cfg.seed),
                                       image_size=config["image_size"],
                                       max_episode_steps=int(train_cfg.eval.max_episode_steps),
                                       renderer=str(train_cfg.env.renderer), baselines=False, gif_path=None)
                    return {"plan_steps": steps, "success_rate": results["upn"]["success_rate"],
                            "final_distance": results["upn"]["final_distance"], "eval_wall_s": results["eval_wall_s"]}

                key = {**base, "stage": "eval", "train_plan_steps": int(train_cfg.planner.optim_steps),
                       "plan_steps": int(steps), "episodes": int(cfg.episodes), "eval_seed": int(cfg.seed)}
                cells.append(Cell(f"{task}/eval/n{n}-s{seed}/steps{steps}", key, run_eval, group))
    return [expert_cell(cfg, task, first), *cells]


def summarize(records) -> dict[str, Any]:
    """``{"task", "episodes", "expert": {...}, "train_plan_steps", "sizes": [{"num_demos", "points": [{"plan_steps",
    "seeds", "success_rate": spread, "final_distance": spread}]}]}`` (spreads over the training seeds
    ``seeds``, their values in that order)."""
    summary: dict[str, Any] = {"sizes": []}
    evals: dict[int, dict[int, list]] = {}
    for record in records:
        key, result = record["cell"], record["result"]
        summary["task"] = key["task"]
        summary["episodes"] = int(key.get("episodes", 0)) or summary.get("episodes")
        if key.get("method") == "expert":
            summary.update({name: result[name] for name in ("expert", "greedy", "random")})
        elif key.get("stage") == "eval":
            summary["train_plan_steps"] = key["train_plan_steps"]
            evals.setdefault(key["num_demos"], {}).setdefault(key["plan_steps"], []).append((key["seed"], result))
    for n in sorted(evals):
        points = []
        for steps in sorted(evals[n]):
            ordered = sorted(evals[n][steps], key=lambda item: item[0])
            runs = [r for _, r in ordered]
            points.append({"plan_steps": steps, "seeds": [seed for seed, _ in ordered],
                           "success_rate": spread([r["success_rate"] for r in runs]),
                           "final_distance": spread([r["final_distance"] for r in runs])})
        summary["sizes"].append({"num_demos": n, "points": points})
    return summary


def plot(summary: dict[str, Any], path: str | Path) -> Path:
    """The paper's two panels: (a) success vs test-time planning steps per dataset size, the expert
    dashed; (b) success with 40 vs 160 steps (the two nearest swept values) per dataset size. A
    third panel shows the mean final distance, which still moves when success rates are near 0."""
    import matplotlib.pyplot as plt

    fig, (ax_a, ax_b, ax_c) = plt.subplots(1, 3, figsize=(11, 3.3))
    for entry in summary["sizes"]:
        steps = [p["plan_steps"] for p in entry["points"]]
        ax_a.plot(steps, [100 * p["success_rate"]["mean"] for p in entry["points"]], marker="o",
                  label=f"{entry['num_demos']} demos")
        ax_c.plot(steps, [p["final_distance"]["mean"] for p in entry["points"]], marker="o",
                  label=f"{entry['num_demos']} demos")
    if "expert" in summary:
        ax_a.axhline(100 * summary["expert"]["success_rate"], color="k", linestyle="--", label="Expert")
    for ax in (ax_a, ax_c):
        ax.set_xscale("log", base=2)
        swept = sorted({p["plan_steps"] for e in summary["sizes"] for p in e["points"]})
        ax.set_xticks(swept, [str(s) for s in swept])
        ax.minorticks_off()
        ax.set_xlabel("planning steps at test time")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    ax_a.set_ylabel("success on test tasks (%)")
    ax_a.set_ylim(-2, 105)
    ax_a.set_title(f"(a) {TITLES.get(summary.get('task'), summary.get('task'))}, trained with {summary.get('train_plan_steps')}")
    ax_c.set_ylabel("mean final distance (m)")
    ax_c.set_title("final distance to the goal")
    pair = comparison_steps(summary)
    if pair:
        low, high = pair
        sizes = [str(e["num_demos"]) for e in summary["sizes"]]
        x = range(len(sizes))
        for offset, steps, color in ((-0.2, low, "tab:gray"), (0.2, high, "tab:blue")):
            values = [100 * next(p["success_rate"]["mean"] for p in e["points"] if p["plan_steps"] == steps)
                      for e in summary["sizes"]]
            ax_b.bar([i + offset for i in x], values, width=0.4, color=color, label=f"{steps} steps")
        ax_b.set_xticks(list(x), sizes)
        ax_b.set_xlabel("demonstrations")
        ax_b.set_ylim(0, 105)
        ax_b.legend(fontsize=8)
    else:
        ax_b.text(0.5, 0.5, "no swept values near 40 and 160", ha="center", va="center", transform=ax_b.transAxes)
        ax_b.set_axis_off()
    ax_b.set_title(f"(b) {pair[0]} vs {pair[1]} steps" if pair else "(b)")
    ax_b.set_ylabel("success on test tasks (%)")
    return save_figure(fig, path)


def comparison_steps(summary: dict[str, Any]) -> tuple[int, int] | None:
    """The paper's comparison, 40 vs 160 steps, or the swept values nearest to them (None with
    fewer than two)."""
    swept = sorted({p["plan_steps"] for e in summary["sizes"] for p in e["points"]})
    if len(swept) < 2:
        return None
    low = min(swept, key=lambda s: abs(s - 40))
    high = min((s for s in swept if s > low), key=lambda s: abs(s - 160), default=None)
    return (low, high) if high is not None else None


def run(cfg: DictConfig) -> dict[str, Any]:
    """Runs (or resumes, or extends) the experiment of ``cfg`` and writes its results; returns them."""
    validate_planning_steps_config(cfg)
    return run_experiment(cfg, "planning_steps", build_cells(cfg), summarize,
                          lambda results, out: {"planning_steps": plot(results["summary"], out / "planning_steps.png")})



def _paper_planning_steps_note(task: str | None) -> str:
    """Where the paper's planning-steps numbers are: rows of the table when this run is on the
    paper's task, else a sentence (they are not comparable with another task's rows)."""
    if PAPER.get(task, {}).get("upn_plan_steps"):
        return "Rows marked (paper) are the paper's numbers for this task."
    parts = [f"{n:,} demos: {', '.join(f'{pct(v)} with {k} steps' for k, v in sorted(values.items()))}"
             for task_name, entry in PAPER.items() for n, values in sorted(entry.get("upn_plan_steps", {}).items())]
    return ("The paper reports this only on reacher VOVG (" + "; ".join(parts) + "), a different task, so it has no row here."
            if parts else "")


PLANNING_STEPS_CLAIM = "More planning steps at test time help: 160 steps beat 40 (for a UPN trained with 40)"


def report_section(results: str, figures_dir: Path) -> Section:
    """Success vs test-time planning steps (the paper's planning-steps figure, both panels)."""
    title = "Planning steps at test time"
    loaded = load_results(results)
    if loaded is None:
        return not_run(title, "python -m upn_trl.experiments.planning_steps", results, [PLANNING_STEPS_CLAIM])
    summary = loaded["summary"]
    figure = plot(summary, Path(figures_dir) / "planning_steps.png")
    task = summary.get("task")
    steps = sorted({p["plan_steps"] for e in summary["sizes"] for p in e["points"]})
    rows = []
    for entry in summary["sizes"]:
        points = {p["plan_steps"]: p for p in entry["points"]}
        rows.append([str(entry["num_demos"])] + [
            f"{format_spread(points[s]['success_rate'])} ({points[s]['final_distance']['mean']:.3f} m)" if s in points else "—"
            for s in steps])
        seeds = entry["points"][0].get("seeds", [])
        if len(seeds) > 1:  # each training seed's own row: one seed's training can fail where another's works
            for i, seed in enumerate(seeds):
                rows.append([f"{entry['num_demos']}, seed {seed}"] + [
                    f"{pct(points[s]['success_rate']['values'][i])} ({points[s]['final_distance']['values'][i]:.3f} m)"
                    if s in points and points[s].get("seeds") == seeds else "—" for s in steps])
    paper = PAPER.get(task, {}).get("upn_plan_steps", {})
    for n, values in sorted(paper.items()):
        rows.append([f"{n} (paper)"] + [pct(values.get(s)) if s in values else "" for s in steps])
    parts = [f"![success vs planning steps]({figure.name})", "",
             f"{TITLES.get(task, task)}, UPN trained with {summary.get('train_plan_steps')} planning "
             f"updates; success on held-out test tasks (mean final distance in brackets) for each number of "
             f"planning updates at test time. Expert: {pct(summary.get('expert', {}).get('success_rate'))}"
             + (f" (paper: {pct(PAPER[task]['expert'])})" if "expert" in PAPER.get(task, {}) else "")
             + ". " + _paper_planning_steps_note(task), "",
             md_table(["demos", *[f"{s} steps" for s in steps]], rows)]
    pair = comparison_steps(summary)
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
            notes.append(f"{entry['num_demos']} demos: {pct(a['mean'])} with {low} vs {pct(b['mean'])} with {high} steps "
                         f"(final distance {points[low]['final_distance']['mean']:.3f} vs "
                         f"{points[high]['final_distance']['mean']:.3f} m)")
        verdict, counts = tally(outcomes)
        claim = Claim(PLANNING_STEPS_CLAIM, verdict, f"{counts}: " + "; ".join(notes))
    return Section(title, "\n".join(parts), [claim], summary)


@entry_point("experiments/planning_steps")
def main(cfg: DictConfig) -> None:
    print_outcome(cfg, run(cfg))


if __name__ == "__main__":
    main()
