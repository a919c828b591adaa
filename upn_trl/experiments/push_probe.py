"""Does a poke encoder's reward follow a push? The premise of the paper's poking -> pushing transfer
(Sec. 5.5), measured before any PPO: PPO can learn to push from ``0.6 e^{-H} + 0.4 e^{-2.5 H}`` of
``H = Huber(f(o_t), f(o_g))`` only if that reward rises as the object nears its goal.

    python -m upn_trl.experiments.push_probe checkpoints=[outputs/upn_poke-s0/checkpoints/best]

On ``num_tasks`` pushing test tasks of ``seed``, the arm's scripted poke controller
(:func:`~upn_trl.envs.pusher.poke_rollout`) pushes the object straight at the goal, stopping
``shorten`` metres short of it (the object slides on); the pushes that leave it within the task's
success distance (0.08 m) are kept. Along each kept push, every state's image ``o_t`` is scored
against the pushing task's goal image (the object at the goal, the hand against it: what
``PushEnv`` shows) with each checkpoint's reward, the paper's mixture as the ``reward=upn_poke`` /
``vae_poke`` configs have it, and with Gymnasium's shaped reward on the same states
(:class:`~upn_trl.rewards.ShapedPushReward`). Per reward: the Spearman rank correlation of the
reward with the object's closeness to the goal (``-distance``) from the moment the object starts to
move (mean over pushes), the same over each whole push and over all states pooled, and the share of
the reward's change from start to end that comes before the object moves (the approach: the hand
alone, which the shaped reward rewards by design through its hand-object term).

A checkpoint's reward counts as following the push when its correlation while the object moves
reaches ``RELATIVE_RHO`` times that of the shaped reward's position terms (without its control cost,
which scores the scripted controller's torques, not the push's progress). Results: ``cells/*.json``, ``results.json`` and
``push_probe.png``.
"""
from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import torch
from omegaconf import DictConfig
from scipy.stats import spearmanr
from tensordict import TensorDict

from upn_trl.builders import model_name
from upn_trl.checkpoint import load_config
from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_push_probe_config
from upn_trl.envs.pusher import goal_qpos, sample_push_layouts
from upn_trl.envs.pusher.env import POSITION_KEYS
from upn_trl.envs.pusher.poke import ArmController, PokePhases, poke_rollout
from upn_trl.envs.pusher.render import render_push_scenes
from upn_trl.envs.pusher.scene import push_model
from upn_trl.envs.pusher.tasks import GOAL_POSITION, SUCCESS_DISTANCE
from upn_trl.experiments.grid import Cell, print_outcome, run_experiment
from upn_trl.experiments.latent_map import checkpoint_digest
from upn_trl.experiments.verdicts import Claim, Section, load_results, md_table, not_run, verdict_of
from upn_trl.plots import save_figure
from upn_trl.rewards import ShapedPushReward, latent_reward_from_checkpoint

PUSH_CLAIM = "A poke encoder's latent reward rises as a push brings the object to its goal (the premise of poking -> pushing)"
#: a latent reward's within-push rank correlation must reach this share of the shaped reward's
RELATIVE_RHO = 0.9
SHAPED = "shaped"
#: the shaped reward without its control cost: its terms that see positions only (the claim's reference)
SHAPED_POSITIONS = "shaped_positions"


@functools.lru_cache(maxsize=4)
def scripted_pushes(num_tasks: int, seed: int, shorten: float, phases: tuple[int, int, int, int]) -> dict[str, Any]:
    """The kept pushes: ``layouts`` ``[K]``, ``qpos [K, T + 1, 13]``, ``action [K, T, 7]``, the
    goal images' states ``goal_qpos [K, 13]``, and ``tried`` (``num_tasks``)."""
    layouts = sample_push_layouts("test", num_tasks, seed)
    goal, controller, kept, pushes = np.asarray(GOAL_POSITION), ArmController(), [], []
    for i in range(num_tasks):
        layout = {key: value[i].numpy() for key, value in layouts.items()}
        to_goal = goal - layout["object_start"].astype(np.float64)
        push = poke_rollout(layout, float(np.arctan2(to_goal[1], to_goal[0])), float(np.linalg.norm(to_goal)) - shorten,
                            phases=PokePhases(*phases), controller=controller)
        if np.linalg.norm(push["object_end"] - goal) < SUCCESS_DISTANCE:
            kept.append(i)
            pushes.append(push)
    if not kept:
        raise RuntimeError(f"none of the {num_tasks} scripted pushes reached the goal (shorten={shorten})")
    kept_layouts = layouts[torch.as_tensor(kept)]
    return {"layouts": kept_layouts, "qpos": np.stack([p["qpos"] for p in pushes]),
            "action": np.stack([p["action"] for p in pushes]), "goal_qpos": goal_qpos(kept_layouts),
            "tried": num_tasks, "kept": kept}


def body_positions(qpos: np.ndarray) -> dict[str, torch.Tensor]:
    """``PushEnv``'s position observations (``fingertip_position``, ``object_position``,
    ``goal_body_position``: float32 ``[N, 3]``) of states ``qpos [N, 13]``."""
    model = push_model()
    data = mujoco.MjData(model)
    out = {key: np.empty((len(qpos), 3)) for key in POSITION_KEYS}
    for n, state in enumerate(qpos):
        data.qpos[:] = state
        mujoco.mj_kinematics(model, data)
        for key, body in POSITION_KEYS.items():
            out[key][n] = data.xpos[model.body(body).id]
    return {key: torch.from_numpy(value).float() for key, value in out.items()}


@torch.no_grad()
def probe(reward: str, *, num_tasks: int, seed: int, shorten: float, phases: tuple[int, int, int, int],
          form: str, huber_delta: float) -> dict[str, Any]:
    """The cell's computation: one reward (a checkpoint's path, or ``"shaped"``) along the kept pushes."""
    pushes = scripted_pushes(num_tasks, seed, shorten, phases)
    qpos = pushes["qpos"]                                             # [K, T + 1, 13]
    num_pushes, num_states = qpos.shape[:2]
    flat = qpos.reshape(-1, qpos.shape[-1])
    positions = body_positions(flat)
    distance = torch.linalg.vector_norm(positions["object_position"] - positions["goal_body_position"], dim=-1)
    if reward in (SHAPED, SHAPED_POSITIONS):
        transform = ShapedPushReward(control_weight=0.0) if reward == SHAPED_POSITIONS else ShapedPushReward()
        # the action that led to each state (none to the first)
        action = np.concatenate([np.zeros_like(pushes["action"][:, :1]), pushes["action"]], 1)
        values = transform.step_reward(TensorDict(positions, [len(flat)]), torch.zeros(len(flat), 0),
                                       TensorDict({"action": torch.from_numpy(action.reshape(-1, action.shape[-1]))},
                                                  [len(flat)]))
        name = reward
    else:
        transform = latent_reward_from_checkpoint(reward, form=form, huber_delta=huber_delta)
        size = int(transform.encoder_config["image_size"])
        goal_feature = transform.encode(render_push_scenes(pushes["goal_qpos"], size))
        features = torch.cat([transform.encode(render_push_scenes(chunk, size))
                              for chunk in np.array_split(flat, max(1, len(flat) // 512))])
        values = transform.reward(features, goal_feature.repeat_interleave(num_states, 0))
        name = model_name(transform.encoder_config["model"])
    values = values.squeeze(-1).double().numpy().reshape(num_pushes, num_states)
    distance = distance.double().numpy().reshape(num_pushes, num_states)
    within = [float(spearmanr(v, -d).statistic) for v, d in zip(values, distance)]
    moved = np.abs(distance - distance[:, :1]) > 1e-3                 # the object has left its start
    first_move = np.where(moved.any(1), moved.argmax(1), num_states - 1)
    while_moving = [float(spearmanr(v[k:], -d[k:]).statistic) for v, d, k in zip(values, distance, first_move)
                    if num_states - k >= 3]
    change = values[:, -1] - values[:, 0]
    before = values[np.arange(num_pushes), first_move] - values[:, 0]
    return {
        "reward": reward, "model": name, "pushes_tried": pushes["tried"], "pushes_kept": num_pushes,
        "steps": num_states - 1, "mean": values.mean(0).tolist(), "std": values.std(0).tolist(),
        "object_distance_mean": distance.mean(0).tolist(),
        "spearman_while_moving": float(np.nanmean(while_moving)),
        "spearman_within_push": float(np.nanmean(within)),
        "spearman_all_states": float(spearmanr(values.ravel(), -distance.ravel()).statistic),
        "reward_at_start": float(values[:, 0].mean()), "reward_at_end": float(values[:, -1].mean()),
        "share_before_object_moves": float(np.median(before / np.where(np.abs(change) > 1e-12, change, np.nan))),
    }


def _settings(cfg: DictConfig) -> dict[str, Any]:
    return {"num_tasks": int(cfg.num_tasks), "seed": int(cfg.seed), "shorten": float(cfg.shorten),
            "phases": tuple(int(p) for p in cfg.phases), "form": str(cfg.form), "huber_delta": float(cfg.huber_delta)}


def build_cells(cfg: DictConfig) -> list[Cell]:
    """One cell per reward: the shaped one, its position terms alone, then each checkpoint's."""
    settings = _settings(cfg)
    key = {**settings, "phases": list(settings["phases"])}
    cells = [Cell(name, {**key, "reward": name, "form": None, "huber_delta": None},
                  functools.partial(probe, name, **settings)) for name in (SHAPED, SHAPED_POSITIONS)]
    for checkpoint in cfg.checkpoints:
        task = load_config(checkpoint)["task"]
        if not str(task).startswith("poke"):
            raise ConfigError(f"checkpoints: {checkpoint} is a {task} checkpoint; the push is scored by poke encoders")
        digest = checkpoint_digest(checkpoint)
        cells.append(Cell(f"{task}-{digest}", {**key, "checkpoint_digest": digest},
                          functools.partial(probe, str(checkpoint), **settings)))
    return cells


def summarize(records) -> dict[str, Any]:
    """Per reward: its rank correlations, the reward at the start and end, and the approach's share."""
    keys = ("model", "pushes_kept", "pushes_tried", "spearman_while_moving", "spearman_within_push", "spearman_all_states", "reward_at_start",
            "reward_at_end", "share_before_object_moves")
    return {"rewards": {record["result"]["reward"]: {k: record["result"][k] for k in keys} for record in records}}


def _label(result: dict[str, Any]) -> str:
    if result["reward"] == SHAPED:
        return "shaped (Gymnasium's Pusher)"
    if result["reward"] == SHAPED_POSITIONS:
        return "shaped, without its control cost"
    return f"{result['model'].upper()} ({Path(result['reward']).parent.parent.name})"


def plot(results: dict[str, Any], path: str | Path) -> Path:
    """Each reward along the push, scaled to run from 0 at its start to 1 at its end (mean ± std over
    pushes), beside the object's distance to the goal. The full shaped reward is left out: the
    scripted controller's torques make it fall from start to end (the table has it)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    twin = ax.twinx()
    for record in results["cells"]:
        result = record["result"]
        if result["reward"] == SHAPED:
            continue
        mean, std = np.asarray(result["mean"]), np.asarray(result["std"])
        span = mean[-1] - mean[0] if abs(mean[-1] - mean[0]) > 1e-12 else 1.0
        steps = np.arange(len(mean))
        ax.plot(steps, (mean - mean[0]) / span, label=f"{_label(result)}: ρ={result['spearman_while_moving']:.2f}")
        ax.fill_between(steps, (mean - std - mean[0]) / span, (mean + std - mean[0]) / span, alpha=0.15)
    first = results["cells"][0]["result"]
    twin.plot(np.arange(len(first["object_distance_mean"])), first["object_distance_mean"], "k--", lw=1)
    twin.set_ylabel("object's distance to the goal (m, dashed)")
    ax.set_xlabel("control step of the scripted push")
    ax.set_ylabel("reward, scaled: 0 at the start, 1 at the end")
    ax.legend(fontsize=7, loc="center left")
    fig.tight_layout()
    return save_figure(fig, path)


def run(cfg: DictConfig) -> dict[str, Any]:
    """Runs (or resumes) the probe of ``cfg`` and writes its results; returns them."""
    validate_push_probe_config(cfg)
    return run_experiment(cfg, "push_probe", build_cells(cfg), summarize,
                          lambda results, out_dir: {"push_probe": plot(results, out_dir / "push_probe.png")})


def report_section(results: str, figures_dir: Path) -> Section:
    """How closely each poke encoder's reward follows a successful push, beside the shaped reward."""
    title = "Poking -> pushing: does a poke encoder's reward follow a push?"
    loaded = load_results(results)
    if loaded is None:
        return not_run(title, "python -m upn_trl.experiments.push_probe", results, [PUSH_CLAIM])
    figure = plot(loaded, Path(figures_dir) / "push_probe.png")
    cells = [record["result"] for record in loaded["cells"]]
    shaped = next((r for r in cells if r["reward"] == SHAPED_POSITIONS), None)
    first = cells[0]
    parts = [f"The arm's scripted controller pushes the object straight at the goal on {first['pushes_tried']} test "
             f"tasks; the {first['pushes_kept']} pushes that end within 0.08 m of it are scored, state by state, by "
             "each reward against the pushing task's goal image. ρ while moving: Spearman correlation of the reward "
             "with the object's closeness to the goal from the step the object starts to move, mean over pushes; "
             "within a push: the same over the whole push; all states: pooled. Approach share: the median share of "
             "the reward's change from start to end that comes before the object moves (the hand alone; the shaped "
             "reward's hand-object term pays for that by design). A latent reward counts as following the push "
             f"when its ρ while moving reaches {RELATIVE_RHO} times that of the shaped reward's position terms "
             "(the control cost of the scripted controller's torques is the same for every reward's push). The plot "
             "scales each reward to run from 0 at the start to 1 at the end and leaves out the full shaped reward, "
             "which those torques make fall from start to end.", "", f"![push probe]({figure.name})", ""]
    rows = [[_label(r), f"{r['spearman_while_moving']:.2f}", f"{r['spearman_within_push']:.2f}", f"{r['spearman_all_states']:.2f}",
             f"{r['reward_at_start']:.3f}", f"{r['reward_at_end']:.3f}", f"{r['share_before_object_moves']:.2f}"]
            for r in cells]
    parts.append(md_table(["reward", "ρ while moving", "ρ within a push", "ρ over all states", "at start", "at end", "approach share"],
                          rows))
    latent = [r for r in cells if r["model"] == "upn"]
    hits = sum(shaped is not None and r["spearman_while_moving"] >= RELATIVE_RHO * shaped["spearman_while_moving"]
               for r in latent)
    notes = "; ".join(f"{_label(r)}: ρ {r['spearman_while_moving']:.2f}" for r in latent)
    if shaped is not None:
        notes += f"; shaped without its control cost: ρ {shaped['spearman_while_moving']:.2f}"
    claim = Claim(PUSH_CLAIM, verdict_of(hits, len(latent)), notes or "no UPN checkpoint")
    return Section(title, "\n".join(parts), [claim], loaded["summary"])


@entry_point("experiments/push_probe")
def main(cfg: DictConfig) -> None:
    print_outcome(cfg, run(cfg))


if __name__ == "__main__":
    main()
