"""Success on held-out tasks vs number of demonstrations, for UPN, RIL, AIL and the expert (the
paper's "UPNs Learn Effective Imitation Policies" figure and the supplementary's "Imitation
Learning Comparisons").

    python -m upn_trl.experiments.data_efficiency                       # CPU-sized: point_fovg, point_vovg
    python -m upn_trl.experiments.data_efficiency seeds=[0,1,2]          # extend: only the new cells run
    python -m upn_trl.experiments.data_efficiency --config-name experiments/data_efficiency_paper

Cells: per task one ``expert`` cell (the expert, the greedy controller and a random policy on the
test tasks) and one cell per (method, number of demos, seed), which composes the task's
``upn_trl.train`` config with ``model=<method>`` (``upn``: the config's own UPN, its recipe and
loss included, e.g. ``upn_reacher``'s pose read-outs or a ``*_paper`` config's uniform mean), merges the experiment's ``train`` values (then
``task_train[task]``, then ``method_train[method]``) into it and runs
:func:`upn_trl.train.train_and_evaluate` in ``<out_dir>/runs/<cell_id>``. Every cell of a task is
evaluated on the same ``episodes`` test tasks (``eval.seed = seed``); the methods of one (size,
seed) share one dataset. Results: ``<out_dir>/cells/*.json`` (one per cell), ``results.json``
(cells and the per-task summary, mean / std / min / max over seeds) and ``data_efficiency.png``.
"""
from __future__ import annotations

import statistics
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch
from omegaconf import DictConfig, OmegaConf

from upn_trl.cli import entry_point
from upn_trl.config_checks import validate_data_efficiency_config, validate_train_config
from upn_trl.envs import sample_layouts
from upn_trl.evaluate import reference_results
from upn_trl.experiments.grid import Cell, compose_config, merge_into, print_outcome, run_experiment
from upn_trl.plots import save_figure
from upn_trl.train import train_and_evaluate
from upn_trl.experiments.verdicts import Claim, PAPER, Section, compare, format_spread, load_results, md_table, not_run, pct, tally

#: The paper's panel order (Figure "Success on test tasks as a function of the dataset size").
PAPER_PANELS = ("point_vovg", "reacher3_vovg", "point_fovg", "reacher3_fovg")
TITLES = {"point_fovg": "Point robot, FOVG", "point_vovg": "Point robot, VOVG",
          "reacher3_fovg": "Reacher, FOVG", "reacher3_vovg": "Reacher, VOVG"}


def expert_cell(cfg: DictConfig, task: str, train_cfg: DictConfig) -> Cell:
    """The reference controllers (expert, greedy, random) on the ``cfg.episodes`` test tasks of
    ``cfg.seed``, at the image size and episode length of ``train_cfg``."""
    key = {"task": task, "method": "expert", "episodes": int(cfg.episodes), "eval_seed": int(cfg.seed)}

    def run() -> dict[str, Any]:
        layouts = sample_layouts(task, split="test", num=int(cfg.episodes), seed=int(cfg.seed))
        with torch.random.fork_rng():  # the random policy's actions: a function of the seed alone
            torch.manual_seed(int(cfg.seed))
            return reference_results(task, layouts, seed=int(cfg.seed), image_size=int(train_cfg.env.image_size),
                                     max_episode_steps=int(train_cfg.env.max_episode_steps),
                                     renderer=str(train_cfg.env.renderer))

    return Cell(f"{task}/expert", key, run)


def method_cell(cfg: DictConfig, task: str, method: str, num_demos: int, seed: int) -> tuple[Cell, DictConfig]:
    cell_id = f"{task}/{method}/n{num_demos}-s{seed}"
    out_dir = Path(cfg.out_dir)
    overrides = [
        *([f"model={method}"] if method != "upn" else []),
        f"seed={seed}",
        f"data.num_demos={num_demos}",
        f"data.seed={seed}",
        f"data.dir={out_dir / 'data' / f'{task}-n{num_demos}-s{seed}'}",
        f"eval.episodes={int(cfg.episodes)}",
        f"eval.seed={int(cfg.seed)}",
        # the experiment's thread count, fixed: cells side by side (shards) would otherwise change
        # their counts with each other's load, and with them the float rounding of a seed's run
        f"trainer.num_threads={int(cfg.num_threads)}",
        "trainer.adapt_threads=false",
        f"name={cfg.name}-{cell_id.replace('/', '-')}",
        f"out_dir={out_dir / 'runs' / cell_id}",
    ]
    extra = [cfg.train, cfg.task_train.get(task, {}), cfg.method_train.get(method, {})]
    train_cfg = merge_into(compose_config(cfg.train_configs[task], overrides), *extra)
    validate_train_config(train_cfg)
    key = {"task": task, "method": method, "num_demos": num_demos, "seed": seed,
           "train_config": str(cfg.train_configs[task]), "episodes": int(cfg.episodes), "eval_seed": int(cfg.seed),
           "settings": [OmegaConf.to_container(e, resolve=True) if isinstance(e, DictConfig) else dict(e) for e in extra]}

    def run() -> dict[str, Any]:
        results = train_and_evaluate(train_cfg, baselines=False)
        summary = results[method]
        return {"success_rate": summary["success_rate"], "final_distance": summary["final_distance"],
                "best_val_loss": results["train"]["best_val_loss"], "best_update": results["train"]["best_update"],
                "updates": results["train"]["updates"], "train_wall_s": results["train"]["train_wall_s"],
                "eval_wall_s": results["eval_wall_s"], "checkpoint": results["train"]["best_checkpoint"]}

    return Cell(cell_id, key, run, group=f"{task}/n{num_demos}-s{seed}"), train_cfg  # the methods share its dataset


def build_cells(cfg: DictConfig) -> list[Cell]:
    """Every cell of the experiment, in run order (per task: expert, then sizes, seeds, methods).
    All cell configs are composed and validated here, before any work."""
    cells = []
    for task in cfg.tasks:
        method_cells = [
            method_cell(cfg, task, method, int(n), int(seed))
            for n in cfg.num_demos[task] for seed in cfg.seeds for method in cfg.methods
        ]
        reference_cfg = method_cells[0][1] if method_cells else compose_config(cfg.train_configs[task])
        cells.append(expert_cell(cfg, task, reference_cfg))
        cells.extend(cell for cell, _ in method_cells)
    return cells


def spread(values: Sequence[float]) -> dict[str, Any]:
    """``{"values", "mean", "std", "min", "max", "n"}`` of per-seed values (population std; 0 for one seed)."""
    values = [float(v) for v in values]
    return {"values": values, "mean": statistics.fmean(values), "std": statistics.pstdev(values),
            "min": min(values), "max": max(values), "n": len(values)}


def summarize(records: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per task: the reference controllers and, per method, one point per number of demos with the
    spread of the success rate over seeds. ``{"tasks": {task: {"episodes", "expert": {...}, "greedy": {...},
    "random": {...}, "methods": {method: [{"num_demos", "success_rate": spread, "final_distance": spread}]}}}}``."""
    tasks: dict[str, Any] = {}
    for record in records:
        key, result = record["cell"], record["result"]
        entry = tasks.setdefault(key["task"], {"methods": {}})
        entry["episodes"] = int(key["episodes"])  # test tasks per evaluation (the same in every cell of a task)
        if key["method"] == "expert":
            entry.update({name: result[name] for name in ("expert", "greedy", "random") if name in result})
            continue
        by_size = entry["methods"].setdefault(key["method"], {})
        by_size.setdefault(int(key["num_demos"]), []).append((int(key["seed"]), result))
    for entry in tasks.values():
        for method, by_size in entry["methods"].items():
            points = []
            for n in sorted(by_size):
                runs = [r for _, r in sorted(by_size[n], key=lambda item: item[0])]
                points.append({"num_demos": n, "success_rate": spread([r["success_rate"] for r in runs]),
                               "final_distance": spread([r["final_distance"] for r in runs])})
            entry["methods"][method] = points
    return {"tasks": tasks}


METHOD_STYLE = {"upn": ("UPN", "tab:blue"), "ail": ("AIL", "tab:orange"), "ril": ("RIL", "tab:green")}


def plot(summary: dict[str, Any], path: str | Path) -> Path:
    """One panel per task, in the paper's order: success rate vs number of demos (log axis) per
    method, the mean over seeds with the min-max band, the expert as a dashed line."""
    import matplotlib.pyplot as plt

    tasks = [t for t in PAPER_PANELS if t in summary["tasks"]] + [t for t in summary["tasks"] if t not in PAPER_PANELS]
    fig, axes = plt.subplots(1, len(tasks), figsize=(3.6 * len(tasks), 3.2), squeeze=False)
    for ax, task in zip(axes[0], tasks):
        entry = summary["tasks"][task]
        for method, points in entry["methods"].items():
            label, color = METHOD_STYLE.get(method, (method.upper(), None))
            x = [p["num_demos"] for p in points]
            mean = [100 * p["success_rate"]["mean"] for p in points]
            ax.plot(x, mean, marker="o", label=label, color=color)
            if any(p["success_rate"]["n"] > 1 for p in points):
                ax.fill_between(x, [100 * p["success_rate"]["min"] for p in points],
                                [100 * p["success_rate"]["max"] for p in points], alpha=0.2, color=color)
        if "expert" in entry:
            ax.axhline(100 * entry["expert"]["success_rate"], color="k", linestyle="--", label="Expert")
        ax.set_xscale("log")
        sizes = sorted({p["num_demos"] for points in entry["methods"].values() for p in points})
        ax.set_xticks(sizes, [str(n) for n in sizes])
        ax.minorticks_off()
        ax.set_ylim(-2, 105)  # the expert's line at 100% stays visible
        ax.set_title(TITLES.get(task, task))
        ax.set_xlabel("demonstrations")
        ax.set_ylabel("success on test tasks (%)")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=8)
    return save_figure(fig, path)


def run(cfg: DictConfig) -> dict[str, Any]:
    """Runs (or resumes, or extends) the experiment of ``cfg`` and writes its results; returns them."""
    validate_data_efficiency_config(cfg)
    return run_experiment(cfg, "data_efficiency", build_cells(cfg), summarize,
                          lambda results, out: {"data_efficiency": plot(results["summary"], out / "data_efficiency.png")})



DATA_EFFICIENCY_CLAIMS = (
    "UPN outperforms RIL and AIL at every dataset size, in every setting",
    "AIL improves with more demonstrations",
)


def report_section(results: str, figures_dir: Path, title: str = "Imitation: success vs number of demonstrations",
                            figure: str = "data_efficiency.png", condition: str | None = None,
                            command: str = "python -m upn_trl.experiments.data_efficiency",
                            growth_claim: bool = True) -> Section:
    """Success vs number of demonstrations (the paper's four-panel figure). Another run of the
    experiment (e.g. ``experiments/data_efficiency_equal_updates``) is one more section with its
    own ``title``, ``figure`` file name and ``condition``, which its claims' text ends with
    (``growth_claim=False``: a run with one dataset size, which says nothing about AIL's growth)."""
    claim_texts = [text if condition is None else f"{text} ({condition})" for text in DATA_EFFICIENCY_CLAIMS]
    claim_texts = claim_texts if growth_claim else claim_texts[:1]
    loaded = load_results(results)
    if loaded is None:
        return not_run(title, command, results, claim_texts)
    summary = loaded["summary"]
    figure = plot(summary, Path(figures_dir) / figure)
    parts = [f"![success vs demonstrations]({figure.name})", "",
             "Success within 0.05 m on held-out test tasks (mean over seeds; ± std, range). The paper gives "
             "these curves as a figure only; the one number its text states is the expert's on reacher VOVG."]
    upn_vs_best: list[int] = []
    ail_growth: list[int] = []
    examples = []
    for task in [t for t in PAPER_PANELS if t in summary["tasks"]] + \
            [t for t in summary["tasks"] if t not in PAPER_PANELS]:
        entry = summary["tasks"][task]
        episodes = entry.get("episodes")
        methods = [m for m in ("upn", "ail", "ril") if m in entry["methods"]] + \
                  [m for m in entry["methods"] if m not in ("upn", "ail", "ril")]
        sizes = sorted({p["num_demos"] for m in methods for p in entry["methods"][m]})
        by = {m: {p["num_demos"]: p["success_rate"] for p in entry["methods"][m]} for m in methods}
        rows = []
        for n in sizes:
            rows.append([str(n)] + [format_spread(by[m][n]) if n in by[m] else "—" for m in methods])
            if "upn" in by and n in by["upn"] and any(n in by[m] for m in methods if m != "upn"):
                upn = by["upn"][n]
                best = max((by[m][n] for m in methods if m != "upn" and n in by[m]), key=lambda e: e["mean"])
                trials = (episodes * upn["n"] if episodes else None, episodes * best["n"] if episodes else None)
                upn_vs_best.append(compare(upn["mean"], best["mean"], *trials))
                examples.append(f"{task} n={n}: UPN {pct(upn['mean'])} vs best baseline {pct(best['mean'])}")
        paper_expert = PAPER.get(task, {}).get("expert")
        references = ", ".join(f"{name} {pct(entry[name]['success_rate'])}" for name in ("expert", "greedy", "random")
                               if name in entry)
        if paper_expert is not None:
            references += f"; paper's expert {pct(paper_expert)}"
        parts += ["", f"**{TITLES.get(task, task)}** ({references}; {episodes} test tasks per cell)", "",
                  md_table(["demos", *[m.upper() for m in methods]], rows)]
        if "ail" in by and len(by["ail"]) > 1:
            first, last = by["ail"][min(by["ail"])], by["ail"][max(by["ail"])]
            ail_growth.append(compare(last["mean"], first["mean"], episodes and episodes * last["n"],
                                      episodes and episodes * first["n"]))
    verdict_1, counts_1 = tally(upn_vs_best)
    verdict_2, counts_2 = tally(ail_growth)
    claims = [Claim(claim_texts[0], verdict_1,
                    f"UPN vs the better baseline at each (setting, size): {counts_1}"
                    + (f" ({'; '.join(examples[:4])})" if examples else ""))]
    if growth_claim:
        claims.append(Claim(claim_texts[1], verdict_2, f"AIL at its largest vs smallest size, per setting: {counts_2}"))
    return Section(title, "\n".join(parts), claims, summary)


@entry_point("experiments/data_efficiency")
def main(cfg: DictConfig) -> None:
    print_outcome(cfg, run(cfg))


if __name__ == "__main__":
    main()
