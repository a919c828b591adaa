"""Does the planner exploit its model? What a UPN's plans promise in latent space against what the
robot does with them, at each number of planning updates.

    python -m upn_trl.experiments.plan_fidelity checkpoint=outputs/upn_reacher_vovg_tip_metric-s0/checkpoints/best

Gradient descent on a plan (Algorithm 1) lowers the planning loss the *model* predicts. When more
updates at test time make MPC worse (README, "UPN imitation fell with the new encoder"), either
the model's promise stops holding (the plan leaves the states and actions the dynamics were trained
on, and the model's rollout no longer predicts the encoding of the frame the robot reaches), or the
promise holds and the latent distance itself misleads (a frame near the goal latent that is not
near the goal). This experiment tells the two apart. On ``episodes`` held-out tasks of ``task``
(a task of the checkpoint's robot), from each task's first observation and one initial plan per
task (seeded; the same for every update count, so the plans lie along one descent):

* ``start_loss``: ``Huber(f(o_0), f(o_g))``, where the robot starts, in the same units;
* ``model_loss``: ``L_plan`` of the plan after ``n`` updates under the model (what the planner
  minimises), and ``model_loss_executed`` for the plan clipped to the action bounds (what the
  robot executes);
* ``out_of_bounds``: the fraction of the plan's entries outside the action bounds;
* the clipped plan executed open loop in the real env for the plan's ``T`` steps, then
  ``real_loss = Huber(f(o_T), f(o_g))`` (the promise: the encoding of the frame reached against the
  goal's), ``prediction_error = Huber(x̂_T, f(o_T))`` (the model's rollout against that encoding)
  and ``open_loop_distance``, the robot's distance to the goal in metres;
* with ``mpc``, the same planner at ``n`` updates as MPC over the task's whole episode
  (re-planning at every step, as :func:`upn_trl.evaluate.evaluate` runs it): its success and final
  distance, how many tasks it reached at some step, and how it ends (:func:`mpc_outcome`).

With ``start=goal`` every task starts at its own goal pose instead: the same measures then say
whether the planner holds a goal it has reached (``model_loss`` at 0 updates is what the model
predicts for keeping still, and MPC success is the share of tasks on which the arm stays).

One cell per update count (resumable); ``results.json`` and ``plan_fidelity.png``.
"""
from __future__ import annotations

import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from omegaconf import DictConfig

from upn_trl.checkpoint import load_config, load_planner
from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_plan_fidelity_config
from upn_trl.envs import make_env, sample_task_layouts
from upn_trl.evaluate import SUCCESS_RADIUS, rollout_policy
from upn_trl.experiments.data_efficiency import TITLES
from upn_trl.experiments.grid import Cell, print_outcome, run_experiment
from upn_trl.experiments.latent_map import checkpoint_digest, probed_task
from upn_trl.experiments.verdicts import Section, load_results, md_table, pct
from upn_trl.modules.planners.gdp import horizon_mask, planning_loss, rollout_latent
from upn_trl.plots import save_figure

#: the per-task figures a cell records, averaged over tasks in the summary
MEASURES = ("start_loss", "model_loss", "model_loss_executed", "real_loss", "prediction_error", "out_of_bounds", "open_loop_distance")


#: what :func:`mpc_outcome` records, ``mpc_<name>`` in the summary
MPC_MEASURES = ("success_rate", "final_distance", "reached_rate", "saturated_last_quarter", "final_speed")


def action_bounds(env) -> tuple[torch.Tensor, torch.Tensor]:
    """The lower and upper bound of one action, ``[A]`` each, from a batched env's action spec."""
    space = env.action_spec.space
    return space.low.reshape(-1, space.low.shape[-1])[0], space.high.reshape(-1, space.high.shape[-1])[0]


def execute_open_loop(env, actions: torch.Tensor):
    """Resets ``env`` (batch ``[B]``, fixed layouts) and steps it through ``actions`` ``[B, T, A]``;
    returns the last step's ``next`` tensordict (``pixels``, ``goal_distance``, ...)."""
    tensordict = env.reset()
    for step in range(actions.shape[1]):
        tensordict = env.step(tensordict.set("action", actions[:, step]))["next"]
    return tensordict


@torch.no_grad()
def plan_fidelity(checkpoint: str | Path, *, plan_steps: int, task: str | None, episodes: int, seed: int,
                  mpc: bool = True, start: str = "task") -> dict[str, Any]:
    """The cell's computation at ``plan_steps`` updates (see the module docstring): per-task figures
    as lists and, with ``mpc``, the MPC summary; ``start="goal"`` starts every task at its goal pose."""
    config = load_config(checkpoint)
    task = probed_task(config["task"], task)
    image_size = int(config["image_size"])
    planner, _ = load_planner(checkpoint, optim_steps=plan_steps)
    model, horizon, delta = planner.model, planner.planning_horizon, planner.huber_delta
    layouts = sample_task_layouts(task, split="test", num=episodes, seed=seed)
    if start == "goal":
        layouts = start_at_goal(layouts, task)
    env = make_env(task, seed=seed, image_size=image_size, batch_size=(episodes,), layouts=layouts,
                   max_episode_steps=int(config["max_episode_steps"]))  # the episode MPC runs, as evaluate does
    if horizon > env.max_episode_steps:
        raise ConfigError(f"task={task}: the planner's horizon ({horizon}) is longer than {task}'s episode ({env.max_episode_steps} steps)")
    first = env.reset()
    x0, x_goal, start_latent = model.encode_with_features(first["pixels"], first["goal_pixels"], first["joint_state"])
    init_plan = planner.initial_plan(episodes, horizon, like=x0, generator=torch.Generator().manual_seed(seed))
    target = planner.planning_goal(x0, x_goal, start_latent, horizon=horizon)
    plan = planner.plan(x0, target, horizon=horizon, init_plan=init_plan)
    low, high = action_bounds(env)
    executed = torch.maximum(torch.minimum(plan, high), low)
    mask = horizon_mask(horizon, horizon, episodes)
    # The model's prediction of the reached frame's encoding: its rollout, less the offset between
    # the latent planned to and f(o_g) (none for the paper's goal; relative_goal's otherwise), so
    # that every latent below is compared in the encoder's space and model_loss is L_plan itself.
    offset = target - x_goal
    rolled_out = lambda actions: rollout_latent(model.dynamics, x0, actions, mask) - offset  # noqa: E731
    predicted = rolled_out(executed)
    reached = execute_open_loop(env, executed)
    reached_latent = model.encoder(reached["pixels"])
    result = {
        "task": task, "start": start, "plan_steps": plan_steps, "planning_horizon": horizon,
        "start_loss": planning_loss(start_latent, x_goal, delta).tolist(),
        "model_loss": planning_loss(rolled_out(plan), x_goal, delta).tolist(),
        "model_loss_executed": planning_loss(predicted, x_goal, delta).tolist(),
        "real_loss": planning_loss(reached_latent, x_goal, delta).tolist(),
        "prediction_error": planning_loss(predicted, reached_latent, delta).tolist(),
        "out_of_bounds": ((plan < low) | (plan > high)).float().mean((-1, -2)).tolist(),
        "open_loop_distance": reached["goal_distance"].reshape(-1).tolist(),
    }
    if mpc:
        result["mpc"] = mpc_outcome(planner, env, seed=seed)
    return result


def start_at_goal(layouts, task: str):
    """``layouts`` with each task's start pose replaced by its goal pose (``init_qpos`` <- ``goal_qpos``)."""
    if "init_qpos" not in layouts.keys() or "goal_qpos" not in layouts.keys():
        raise ConfigError(f"start=goal: {task}'s tasks have no goal pose to start from (init_qpos / goal_qpos)")
    layouts = layouts.clone()
    layouts["init_qpos"] = layouts["goal_qpos"].clone()
    return layouts


def mpc_outcome(planner, env, *, seed: int) -> dict[str, Any]:
    """MPC in ``env`` (batched, fixed layouts) over its whole episode, as :func:`upn_trl.evaluate.evaluate`
    runs it, and how it ends: ``success_rate`` / ``final_distance`` (evaluate's), ``reached_rate``
    (within the success radius at any step), ``saturated_last_quarter`` (the share of executed
    action entries at a bound over the episode's last quarter: a plan pushing at full force where
    the arm should stop) and ``final_speed`` (the norm of the joint velocities at the end)."""
    start = time.time()
    max_episode_steps, (low, high) = env.max_episode_steps, action_bounds(env)
    torch.manual_seed(seed)  # the MPC planner's initial plans come from the global generator
    rollout = rollout_policy(env, planner, max_episode_steps, progress=f"MPC at {planner.optim_steps} updates")
    distance = rollout["next", "goal_distance"][..., 0]  # [B, steps]
    actions = rollout["action"][:, -max(max_episode_steps // 4, 1):]
    velocity = rollout["next", "joint_state"][:, -1, env.spec_task.pose_dim:]  # the pose first, then the velocities
    at_bound = (actions <= low + 1e-3) | (actions >= high - 1e-3)
    return {
        "success_rate": float((distance[:, -1] < SUCCESS_RADIUS).float().mean()),
        "final_distance": float(distance[:, -1].mean()),
        "reached_rate": float((distance.min(-1).values < SUCCESS_RADIUS).float().mean()),
        "saturated_last_quarter": float(at_bound.float().mean()),
        "final_speed": float(velocity.norm(dim=-1).mean()),
        "eval_wall_s": round(time.time() - start, 1),
    }


def build_cells(cfg: DictConfig) -> list[Cell]:
    """One cell per update count, keyed by the task, a digest of the weights and the settings."""
    task = probed_task(load_config(cfg.checkpoint)["task"], cfg.get("task"))
    digest = checkpoint_digest(cfg.checkpoint)
    start = str(cfg.start)
    folder = f"{task}-{digest}" + ("-from_goal" if start == "goal" else "")
    cells = []
    for steps in cfg.plan_steps:
        key = {"task": task, "checkpoint_digest": digest, "plan_steps": int(steps), "episodes": int(cfg.episodes),
               "seed": int(cfg.seed), "mpc": bool(cfg.mpc), "start": start}

        def run(steps=int(steps)) -> dict[str, Any]:
            return plan_fidelity(cfg.checkpoint, plan_steps=steps, task=task, episodes=int(cfg.episodes),
                                 seed=int(cfg.seed), mpc=bool(cfg.mpc), start=start)

        cells.append(Cell(f"{folder}/steps{int(steps)}", key, run, group=digest))
    return cells


def summarize(records) -> dict[str, Any]:
    """One row per update count: each measure's mean over tasks, the open-loop success rate and the
    MPC outcome (``mpc_<name>`` for each of :data:`MPC_MEASURES`)."""
    rows = []
    for record in sorted(records, key=lambda r: r["result"]["plan_steps"]):
        result = record["result"]
        row = {"plan_steps": result["plan_steps"], **{m: float(np.mean(result[m])) for m in MEASURES},
               "open_loop_success": float(np.mean(np.asarray(result["open_loop_distance"]) < SUCCESS_RADIUS))}
        if "mpc" in result:
            row |= {f"mpc_{key}": result["mpc"][key] for key in MPC_MEASURES}
        rows.append(row)
    first = records[0]["result"] if records else {}
    return {"task": first.get("task"), "start": first.get("start"), "rows": rows}


def plot(summary: dict[str, Any], path: str | Path) -> Path:
    """Left: the planning loss the model predicts (plan as planned, as executed) against the one the
    robot's frame gives, and the model's prediction error, per update count. Right: success (MPC,
    open loop) and the share of plan entries out of bounds."""
    import matplotlib.pyplot as plt

    rows = summary["rows"]
    steps = [max(r["plan_steps"], 0.5) for r in rows]  # 0 updates drawn at 0.5 on the log axis
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for key, label, style in (("model_loss", "model: as planned", "o-"), ("model_loss_executed", "model: as executed (clipped)", "s--"),
                              ("real_loss", "real: f(frame reached)", "^-"), ("prediction_error", "model vs real frame", "x:"),
                              ("start_loss", "real: f(first frame)", "k-")):
        left.plot(steps, [r[key] for r in rows], style, label=label)
    left.set(xscale="log", xlabel="planning updates", ylabel="Huber latent distance (sum over features)",
             title="what the plan promises and what it reaches")
    left.legend(fontsize=8)
    for key, label, style in (("mpc_success_rate", "MPC: ends within 0.05 m", "o-"),
                              ("mpc_reached_rate", "MPC: within 0.05 m at some step", "o--"),
                              ("mpc_saturated_last_quarter", "MPC: actions at a bound, last quarter", "d:"),
                              ("open_loop_success", "open loop (first plan): within 0.05 m", "s--"),
                              ("out_of_bounds", "first plan: entries out of bounds", "x:")):
        if all(key in r for r in rows):
            right.plot(steps, [r[key] for r in rows], style, label=label)
    right.set(xscale="log", xlabel="planning updates", ylabel="fraction", ylim=(0, 1), title="outcome")
    right.legend(fontsize=8)
    start = " (every task starts at its goal)" if summary.get("start") == "goal" else ""
    fig.suptitle(f"{TITLES.get(summary['task'], summary['task'])}: plan fidelity{start}", fontsize=11)
    return save_figure(fig, path)


def run(cfg: DictConfig) -> dict[str, Any]:
    """Runs (or resumes) the experiment of ``cfg`` and writes its results; returns them."""
    validate_plan_fidelity_config(cfg)
    return run_experiment(cfg, "plan_fidelity", build_cells(cfg), summarize,
                          lambda results, out_dir: {"plan_fidelity": plot(results["summary"], out_dir / "plan_fidelity.png")})


REPORT_COLUMNS = (
    ("model_loss", "model's L_plan", "{:.2f}"), ("real_loss", "L_plan of the frame reached", "{:.2f}"),
    ("prediction_error", "model vs frame reached", "{:.2f}"), ("out_of_bounds", "first plan out of bounds", "pct"),
    ("open_loop_distance", "open loop: distance", "{:.3f} m"), ("mpc_success_rate", "MPC ends within 0.05 m", "pct"),
    ("mpc_reached_rate", "MPC within 0.05 m at some step", "pct"),
    ("mpc_saturated_last_quarter", "MPC actions at a bound, last quarter", "pct"),
)
"""The report's columns: a row's key, its header and its format ("pct": a percentage)."""


def report_section(results: str, figures_dir: Path, label: str = "plan_fidelity",
                   runs: Mapping[str, str] | None = None,
                   title: str = "Plan fidelity: what more planning updates do to a UPN's plans") -> Section:
    """One table and plot per plan_fidelity run: ``results`` (named ``label``) and each of ``runs``
    (label -> results.json), in that order; a run not yet on disk is named with its command. No
    claims: the section explains the planning-steps results, it does not test the paper."""
    parts = ["`python -m upn_trl.experiments.plan_fidelity`: from each held-out task's first frame and one seeded "
             "initial plan, the plan after n updates, its L_plan under the model, the frame the robot reaches "
             "executing it open loop (its L_plan, and the model's prediction error against its encoding), then MPC "
             "at n updates over the whole episode. With `start=goal` every task starts at its goal pose, so MPC "
             "success is the share of arms that stay there. Latents are compared in the encoder's space (for "
             "`planner.goal_target=relative` the model's rollout less the relative goal's offset)."]
    summaries = {}
    for index, (name, path) in enumerate({label: results, **dict(runs or {})}.items()):
        loaded = load_results(path)
        if loaded is None:
            parts += ["", f"**{name}**: _not run yet (no `{path}`); `python -m upn_trl.experiments.plan_fidelity ...`, "
                      f"its config's `name` giving the folder._"]
            continue
        summary = summaries[name] = loaded["summary"]
        figure = plot(summary, Path(figures_dir) / f"plan_fidelity_{index}.png")
        rows = summary["rows"]
        start = "every task starts at its goal" if summary.get("start") == "goal" else "each task's own start"
        config = loaded.get("config", {})
        outcome = "no MPC (`mpc=false`)"
        if all("mpc_success_rate" in row for row in rows):
            best = max(rows, key=lambda row: row["mpc_success_rate"])
            outcome = (f"MPC is best at {best['plan_steps']} updates ({pct(best['mpc_success_rate'])}) and ends at "
                       f"{pct(rows[-1]['mpc_success_rate'])} at {rows[-1]['plan_steps']}")
        parts += ["", f"**{name}** (`{config.get('checkpoint', '?')}`, `{summary['task']}`, {start}, "
                  f"{config.get('episodes', '?')} tasks, test seed {config.get('seed', '?')}): {outcome}.", "",
                  md_table(["updates"] + [header for _, header, _ in REPORT_COLUMNS],
                           [[str(row["plan_steps"])] + [_cell(row.get(key), form) for key, _, form in REPORT_COLUMNS]
                            for row in rows]),
                  "", f"![plan fidelity: {name}]({figure.name})"]
    return Section(title, "\n".join(parts), [], summaries or None)


def _cell(value, form: str) -> str:
    if value is None:
        return "—"
    return pct(value) if form == "pct" else form.format(value)


@entry_point("experiments/plan_fidelity")
def main(cfg: DictConfig) -> None:
    print_outcome(cfg, run(cfg))


if __name__ == "__main__":
    main()
