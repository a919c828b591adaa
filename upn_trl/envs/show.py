"""Save a PNG grid of random tasks: each row is a task's observation beside its goal image.

    python -m upn_trl.envs.show point_fovg --num 8 --out show_point_fovg.png
"""
from __future__ import annotations

import argparse

import cv2
import numpy as np

from upn_trl.envs.render import render_scenes
from upn_trl.envs.tasks import get_task, sample_layouts


def task_grid(task: str, num: int = 8, seed: int = 0, split: str = "train", image_size: int = 84,
              backend: str = "opencv", columns: int = 4) -> np.ndarray:
    """RGB uint8 image: ``num`` tasks as (observation | goal) pairs, ``columns`` pairs per row."""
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


def main(argv=None) -> str:
    parser = argparse.ArgumentParser(description="PNG grid of random tasks (observation beside goal image).")
    parser.add_argument("task")
    parser.add_argument("--num", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--split", default="train")
    parser.add_argument("--image-size", type=int, default=84)
    parser.add_argument("--backend", default="opencv")
    parser.add_argument("--scale", type=int, default=2, help="nearest-neighbour upscaling of the PNG")
    parser.add_argument("--out", default=None)
    args = parser.parse_args(argv)
    spec = get_task(args.task)
    grid = task_grid(spec.name, args.num, args.seed, args.split, args.image_size, args.backend)
    grid = cv2.resize(grid, None, fx=args.scale, fy=args.scale, interpolation=cv2.INTER_NEAREST)
    out = args.out or f"show_{spec.name}.png"
    if not cv2.imwrite(out, grid[..., ::-1]):
        raise OSError(f"could not write {out}")
    print(out)
    return out


if __name__ == "__main__":
    main()
