"""Frames/s of the OpenCV renderer vs MuJoCo's, on the same states.

    python -m upn_trl.bench.render [--tasks point_vovg reacher3_vovg] [--image-size 84] [--out render_benchmark.json]
"""
from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import torch  # noqa: E402

from upn_trl.envs import render_scenes, sample_layouts  # noqa: E402


def frames_per_second(task, layouts, qpos, image_size, backend, repeats) -> float:
    render_scenes(task, layouts[:2], qpos[:2], image_size, backend)  # warm up (contexts, caches)
    start = time.perf_counter()
    for _ in range(repeats):
        render_scenes(task, layouts, qpos, image_size, backend)
    return repeats * layouts.shape[0] / (time.perf_counter() - start)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=["point_vovg", "reacher3_vovg"])
    parser.add_argument("--image-size", type=int, default=84)
    parser.add_argument("--batch", type=int, default=256)
    parser.add_argument("--out", default="render_benchmark.json")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = []
    for task in args.tasks:
        layouts = sample_layouts(task, "test", args.batch, seed=0)
        qpos = layouts["init_qpos"]
        fast = frames_per_second(task, layouts, qpos, args.image_size, "opencv", repeats=10)
        mujoco_fps = frames_per_second(task, layouts[:64], qpos[:64], args.image_size, "mujoco", repeats=1)
        results.append({"task": task, "image_size": args.image_size, "opencv_fps": round(fast, 1),
                        "mujoco_fps": round(mujoco_fps, 1), "speedup": round(fast / mujoco_fps, 1)})
        print(f"{task:16s} {args.image_size}px  opencv {fast:9.0f} frames/s   mujoco {mujoco_fps:7.0f} frames/s")
    with open(args.out, "w") as f:
        json.dump(results, f, indent=2)
    return {"results": results}


if __name__ == "__main__":
    main()
