"""Env steps/s of PPO's collection, beside the limits measured in the same run.

    python -m upn_trl.bench.rl_throughput [--task reacher3_hard_vg] [--batches 8 32 128] [--workers 1 2]

The collection ``train_rl`` runs (a TorchRL collector over ``make_rl_env``, every env reset at each
iteration, 100-step episodes), with a random policy and with the PPO actor, for
(a) ``state``: no pixels rendered, the spatial reward;
(b) ``pixels``: pixels and goal pixels rendered and kept, the env's own reward, no encoder;
(c) ``latent``: the latent-distance reward, the UPN's encoder (``ConvEncoder``, untrained: the cost
is the same) run on every frame.
With ``--workers 2``, TorchRL's ``MultiSyncCollector`` runs two processes of one thread each, each
with half the envs.

The limits, each on one thread and at every batch a process steps (``batch / workers``): one
task's control step in MuJoCo (``frame_skip`` ``mj_step`` calls), the OpenCV renderer's frames/s
(the robot drawn on its pre-drawn arena, as the env does between resets) and the encoder's forward
images/s. Each row's ``limit_steps_per_s`` is the slowest limit that applies to its mode (MuJoCo
always, the renderer unless ``state``, the encoder for ``latent``) at its per-process batch, times
its processes: the rate it would reach if that part were all it did. Prints a table; the last line
is the JSON of the results.
"""
from __future__ import annotations

import argparse
import json
import time
from functools import partial

import mujoco
import numpy as np
import torch
from omegaconf import OmegaConf

from upn_trl.envs import render_scenes, sample_layouts
from upn_trl.envs.layouts import layout_arrays
from upn_trl.envs.render import draw_arena
from upn_trl.envs.simulator import TaskSimulator
from upn_trl.envs.tasks import get_task

MODES = ("state", "pixels", "latent")
REWARDS = {
    "state": {"_target_": "upn_trl.rewards.SpatialDistanceReward", "sigma": 5.0},
    "pixels": {"_target_": "upn_trl.rewards.SpatialDistanceReward", "form": "negative_distance"},
    "latent": {"_target_": "upn_trl.rewards.LatentDistanceReward", "form": "sigma1",
               "encoder": {"_target_": "upn_trl.modules.ConvEncoder", "image_size": "${env.image_size}"}},
}


def rl_config(task: str, mode: str, image_size: int = 84):
    """The slice of a ``train_rl`` config that ``make_rl_env`` and the agent read."""
    return OmegaConf.create({
        "env": {"task": task, "image_size": image_size, "renderer": "opencv", "max_episode_steps": None},
        "reward": {"name": mode, "transform": REWARDS[mode]},
        "agent": {"_target_": "upn_trl.modules.actor_critic.build_actor_critic", "hidden": [128, 128, 128]},
    })


def _make_env(cfg, num_envs: int, seed: int, keep_pixels: bool):
    from upn_trl.rl import make_rl_env  # the function PPO collects with

    return make_rl_env(cfg, num_envs=num_envs, split="train", seed=seed, keep_pixels=keep_pixels)


def collection_steps_per_s(task: str, mode: str, policy_kind: str, batch: int, workers: int,
                           iterations: int = 3) -> float:
    """Env steps/s of ``iterations`` collector batches (one 100-step episode of every env each),
    after one batch of warm-up."""
    from hydra.utils import instantiate
    from torchrl.collectors import Collector, MultiSyncCollector

    from upn_trl.rl import policy_input_dims

    cfg = rl_config(task, mode)
    episode = get_task(task).max_episode_steps
    make = partial(_make_env, cfg, batch // workers, 0, mode == "pixels")
    policy = None
    if policy_kind == "ppo":
        probe = make()
        actor, _ = instantiate(cfg.agent, _partial_=True)(action_spec=probe.action_spec_unbatched,
                                                         input_dims=policy_input_dims(probe, True))
        probe.close()
        policy = actor
    frames = batch * episode
    if workers == 1:
        collector = Collector(make(), policy, frames_per_batch=frames, total_frames=-1, reset_at_each_iter=True,
                              auto_register_policy_transforms=False)
    else:
        collector = MultiSyncCollector([make] * workers, policy, frames_per_batch=frames, total_frames=-1,
                                       reset_at_each_iter=True, num_sub_threads=1, cat_results="stack")
    batches = iter(collector)
    next(batches)
    start = time.perf_counter()
    for _ in range(iterations):
        next(batches)
    rate = iterations * frames / (time.perf_counter() - start)
    collector.shutdown()
    return rate


def mj_step_rate(task: str, repeats: int = 2000) -> float:
    """Control steps/s of one task in MuJoCo alone (``frame_skip`` ``mj_step`` calls each)."""
    spec = get_task(task)
    sim = TaskSimulator(spec, sample_layouts(spec, "train", 1, seed=0))
    model, data = sim.models[0], sim.datas[0]
    rng = np.random.default_rng(0)
    controls = rng.uniform(-1, 1, (repeats, spec.action_dim))
    start = time.perf_counter()
    for control in controls:
        data.ctrl[:] = control
        mujoco.mj_step(model, data, nstep=spec.frame_skip)
    return repeats / (time.perf_counter() - start)


def render_rate(task: str, batch: int, image_size: int = 84, frames: int = 2048) -> float:
    """Frames/s of the OpenCV renderer over ``batch`` tasks at their start states, each drawn on its
    arena drawn once (as the env draws every step between resets), over about ``frames`` frames."""
    layouts = sample_layouts(task, "train", batch, seed=0)
    arena = draw_arena(layout_arrays(layouts), image_size)
    render_scenes(task, layouts, layouts["init_qpos"], image_size, arena=arena)
    repeats = max(3, frames // batch)
    start = time.perf_counter()
    for _ in range(repeats):
        render_scenes(task, layouts, layouts["init_qpos"], image_size, arena=arena)
    return repeats * batch / (time.perf_counter() - start)


@torch.no_grad()
def encoder_rate(batch: int, image_size: int = 84, images: int = 1024) -> float:
    """Images/s of the UPN encoder's forward pass on uint8 images laid out as the renderer gives
    them (channels-last), as the reward calls it, over about ``images`` images after a warm-up."""
    from upn_trl.modules import ConvEncoder

    encoder = ConvEncoder(image_size=image_size).eval()
    pixels = torch.randint(0, 256, (batch, 3, image_size, image_size), dtype=torch.uint8)
    pixels = pixels.contiguous(memory_format=torch.channels_last)
    repeats = max(3, images // batch)
    for _ in range(2):
        encoder(pixels)
    start = time.perf_counter()
    for _ in range(repeats):
        encoder(pixels)
    return repeats * batch / (time.perf_counter() - start)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="reacher3_hard_vg")
    parser.add_argument("--batches", type=int, nargs="+", default=[8, 32, 128])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    parser.add_argument("--policies", nargs="+", default=["random", "ppo"], choices=["random", "ppo"])
    parser.add_argument("--iterations", type=int, default=3, help="timed collector batches per row")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    per_process = sorted({batch // workers for batch in args.batches for workers in args.workers
                          if batch % workers == 0})
    limits = {"mj_control_steps_per_s": mj_step_rate(args.task),
              "render_frames_per_s": {b: render_rate(args.task, b) for b in per_process},
              "encoder_images_per_s": {b: encoder_rate(b) for b in per_process}}
    results = {"task": args.task, "threads_per_process": 1, "limits": limits, "rows": []}
    for mode in args.modes:
        for policy in args.policies:
            for workers in args.workers:
                for batch in args.batches:
                    if batch % workers:
                        continue
                    rate = collection_steps_per_s(args.task, mode, policy, batch, workers, args.iterations)
                    limit = binding_limit(limits, mode, batch // workers) * workers
                    results["rows"].append({"mode": mode, "policy": policy, "workers": workers, "batch": batch,
                                            "env_steps_per_s": rate, "limit_steps_per_s": limit})
                    print(f"  {mode:7} {policy:6} workers={workers} batch={batch:4}: {rate:9.0f} env steps/s "
                          f"({limit / rate:.2f}x below its limit)", flush=True)
    print_table(results)
    print(json.dumps(results))
    return results


def binding_limit(limits: dict, mode: str, batch: int) -> float:
    """Steps/s of one process stepping ``batch`` envs in ``mode`` if it did nothing but its slowest
    part: MuJoCo's control steps, the renderer's frames (unless no pixels are drawn) and the
    encoder's images (for the latent reward)."""
    rates = [limits["mj_control_steps_per_s"]]
    if mode != "state":
        rates.append(limits["render_frames_per_s"][batch])
    if mode == "latent":
        rates.append(limits["encoder_images_per_s"][batch])
    return min(rates)


def print_table(r) -> None:
    limits = r["limits"]
    print(f"\nPPO collection on {r['task']}, env steps/s (one thread per process); limits measured in the same run:")
    print(f"  MuJoCo, one task's control steps/s: {limits['mj_control_steps_per_s']:.0f}")
    for key, name in (("render_frames_per_s", "OpenCV renderer frames/s"), ("encoder_images_per_s", "encoder images/s")):
        print(f"  {name:26} " + "  ".join(f"B={b}: {v:.0f}" for b, v in limits[key].items()))
    batches = sorted({row["batch"] for row in r["rows"]})
    print(f"  {'mode':8} {'policy':7} {'workers':>7} " + "".join(f"{'B=' + str(b):>10}" for b in batches))
    keys = sorted({(row["mode"], row["policy"], row["workers"]) for row in r["rows"]},
                  key=lambda k: (MODES.index(k[0]), k[1] != "random", k[2]))
    table = {key: {row["batch"]: row for row in r["rows"] if (row["mode"], row["policy"], row["workers"]) == key}
             for key in keys}

    def print_rows(cell) -> None:
        for (mode, policy, workers), cells in table.items():
            print(f"  {mode:8} {policy:7} {workers:7} "
                  + "".join(cell(cells[b]) if b in cells else f"{'-':>10}" for b in batches))

    print_rows(lambda row: f"{row['env_steps_per_s']:10.0f}")
    print("  each row's binding limit (the slowest part that applies, times its processes) over its rate:")
    print_rows(lambda row: f"{row['limit_steps_per_s'] / row['env_steps_per_s']:9.2f}x")


if __name__ == "__main__":
    main()
