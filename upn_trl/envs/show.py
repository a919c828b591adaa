"""Save a PNG grid of random tasks: each row is a task's observation beside its goal image.

    python -m upn_trl.envs.show task=point_fovg num=8 out=show_point_fovg.png
    python -m upn_trl.envs.show task=ant_fovg      (the ant in the point robot's arena)
"""
from __future__ import annotations

import cv2
import numpy as np

from upn_trl.envs.ant_tasks import ANT_TASK_NAMES
from upn_trl.envs.humanoid import HUMANOID_TASK_NAMES
from upn_trl.envs.layouts import sample_layouts
from upn_trl.envs.factory import make_env, sample_task_layouts
from upn_trl.envs.pusher import POKE_TASK_NAMES, PUSH_TASK_NAMES
from upn_trl.envs.render import render_scenes
from upn_trl.envs.tasks import TASK_NAMES, get_task


def task_grid(task: str, num: int = 8, seed: int = 0, split: str = "train", image_size: int = 84,
              backend: str = "opencv", columns: int = 4) -> np.ndarray:
    """RGB uint8 image: ``num`` tasks as (observation | goal) pairs, ``columns`` pairs per row. The
    observation is the task's env at its start (``make_env``), so an ant task shows the ant (a
    humanoid task, the point robot at its centre of mass). The
    pusher's tasks (``push``, ``poke``) are drawn by MuJoCo's perspective camera whatever ``backend``."""
    if task not in TASK_NAMES:  # the ant's and the pusher's: their env draws them
        layouts = sample_task_layouts(task, split, num, seed)
        renderer = backend if task in (*ANT_TASK_NAMES, *HUMANOID_TASK_NAMES) else None
        start = make_env(task, seed=seed, image_size=image_size, batch_size=(num,), split=split, renderer=renderer,
                         layouts=layouts).reset()
        observations, goals = start["pixels"], start["goal_pixels"]
    else:
        layouts = sample_layouts(task, split, num, seed)
        observations = render_scenes(task, layouts, layouts["init_qpos"], image_size, backend)
        goals = render_scenes(task, layouts, layouts["goal_qpos"], image_size, backend)
    gap = np.full((image_size, 2, 3), 255, np.uint8)
    pairs = [np.concatenate([o.permute(1, 2, 0).numpy(), gap, g.permute(1, 2, 0).numpy()], 1)
             for o, g in zip(observations, goals)]
    blank = np.zeros_like(pairs[0])
    pairs += [blank] * (-len(pairs) % columns)
    spacer = np.full((image_size, 8, 3), 255, np.uint8)
    rows = [np.concatenate(sum(([p, spacer] for p in pairs[r : r + columns]), [])[:-1], 1)
            for r in range(0, len(pairs), columns)]
    return np.concatenate(sum(([r, np.full((8, r.shape[1], 3), 255, np.uint8)] for r in rows), [])[:-1], 0)


def save_task_grid(task: str, out: str | None = None, *, num: int = 8, seed: int = 0, split: str = "train",
                   image_size: int = 84, backend: str = "opencv", scale: int = 2) -> str:
    """Writes :func:`task_grid` as a PNG, upscaled ``scale`` times (nearest neighbour), to ``out``
    (default ``show_<task>.png``); returns the path."""
    if task not in (*TASK_NAMES, *ANT_TASK_NAMES, *HUMANOID_TASK_NAMES, *PUSH_TASK_NAMES, *POKE_TASK_NAMES):
        get_task(task)  # an unknown name fails here, listing the known ones
    grid = task_grid(task, num, seed, split, image_size, backend)
    grid = cv2.resize(grid, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    out = out or f"show_{task}.png"
    if not cv2.imwrite(out, grid[..., ::-1]):
        raise OSError(f"could not write {out}")
    return out


CONFIG_NAME = "show"


def _print_saved_grid(cfg) -> None:
    from upn_trl.config_checks import validate_show_config  # imported late: see main

    validate_show_config(cfg)
    print(save_task_grid(cfg.task, cfg.out, num=cfg.num, seed=cfg.seed, split=cfg.split, image_size=cfg.image_size,
                         backend=cfg.backend, scale=cfg.scale))


def main() -> None:
    """``python -m upn_trl.envs.show task=point_fovg``: :func:`save_task_grid`, printing the PNG's
    path (Hydra, ``configs/show.yaml``; a bad value is one ``error:`` line, exit status 2)."""
    # Imported here, not at the top: upn_trl.cli and upn_trl.config_checks import the training code
    # (checkpoints, modules), which envs/ does not.
    from upn_trl.cli import entry_point

    entry_point(CONFIG_NAME)(_print_saved_grid)()


main.config_name = CONFIG_NAME


if __name__ == "__main__":
    main()
