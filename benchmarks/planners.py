"""Test-time planners side by side on one latent model: UPN's GDP vs TorchRL's ``CEMPlanner`` and
``MPPIPlanner`` (:mod:`upn_trl.modules.sampling_planners`, the policies ``python -m upn_trl.evaluate
method=cem|mppi`` runs).

``python -m benchmarks.planners latency [--checkpoint PATH]``: ms per action of each policy's
``forward`` on a real observation of ``upn_trl.envs.make_env`` (image encoding included, as in an
MPC rollout), for 1 and 64 envs, GDP at its configured steps, CEM / MPPI at ``configs/evaluate.yaml``'s
sampling settings. Without a checkpoint the upn_point config's networks with random weights are
timed (latency does not depend on training).

``python -m benchmarks.planners success --checkpoint PATH``: MPC success rate on held-out test tasks
(:func:`upn_trl.evaluate.evaluate`) for GDP at several planning-step counts and CEM / MPPI at several
(iterations x candidates), each with its ms per action (1 env, and per batched call during the
evaluation), and the issue's target check: the least GDP time per action reaching CEM's best
success, as a fraction of that CEM setting's time (target <= 1/5). Writes a PNG plot with ``--plot``.

Each prints one JSON line (``benchmarks.run`` runs them in their own processes).
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import time
from pathlib import Path

import torch
from omegaconf import OmegaConf
from tensordict import TensorDictBase
from tensordict.nn import TensorDictModuleBase

from upn_trl.builders import build_planner
from upn_trl.checkpoint import load_planner
from upn_trl.config_path import CONFIG_DIR as CONFIGS
from upn_trl.envs import make_env
from upn_trl.evaluate import SAMPLING_PLANNERS, evaluate
from upn_trl.io import atomic_path



def _random_config() -> dict:
    """The config ``load_planner`` would return for a checkpoint of ``configs/upn_point.yaml``."""
    env = OmegaConf.load(CONFIGS / "env" / "point_fovg.yaml")
    return dict(task=env.task, image_size=env.image_size, max_episode_steps=env.max_episode_steps,
                model=OmegaConf.to_container(OmegaConf.load(CONFIGS / "model" / "upn.yaml")),
                planner=OmegaConf.to_container(OmegaConf.load(CONFIGS / "planner" / "gdp.yaml")))


def gdp_planner(checkpoint: str | None, seed: int = 0, **overrides):
    """``(planner, config)``: the checkpoint's GDP planner, or (no checkpoint) the upn_point config's
    with random weights drawn from ``seed``; ``overrides`` replace planner arguments (``optim_steps``)."""
    if checkpoint:
        return load_planner(checkpoint, **overrides)
    config = _random_config()
    torch.manual_seed(seed)
    planner = build_planner(config["model"], config["planner"], task=config["task"], image_size=config["image_size"],
                            **overrides)
    return planner.eval(), config


def sampling_policy(method: str, planner, iterations: int, candidates: int, top_k: int | None = None):
    """TorchRL's CEM / MPPI policy on ``planner``'s latent model and horizon, as ``upn_trl.evaluate``
    builds it; ``top_k`` defaults to the evaluate config's ratio (32 of 256), at least 2 (CEM takes
    the top candidates' standard deviation)."""
    top_k = top_k if top_k is not None else min(candidates, max(2, candidates // 8))
    return SAMPLING_PLANNERS[method](planner.upn, planning_horizon=planner.planning_horizon, optim_steps=iterations,
                                     num_candidates=candidates, top_k=top_k, huber_delta=planner.huber_delta)


def observation(config: dict, num_envs: int, seed: int = 0) -> TensorDictBase:
    """A real first observation (pixels, goal_pixels, joint_state) of ``num_envs`` held-out tasks."""
    env = make_env(config["task"], seed=seed, image_size=config["image_size"], batch_size=(num_envs,),
                   split="test", max_episode_steps=config["max_episode_steps"])
    return env.reset()


@torch.no_grad()
def policy_latency(policy, td: TensorDictBase, repeats: int = 3, warmup: int = 1, seed: int = 0,
                   long_call_s: float = 2.0) -> dict:
    """Median wall and CPU ms of ``policy(td)`` (one MPC action for every env of ``td``); a first
    call longer than ``long_call_s`` is the only one."""
    torch.manual_seed(seed)
    times, cpu_times = [], []
    for i in range(warmup + repeats):
        inp = td.clone()
        t, c = time.perf_counter(), time.process_time()
        policy(inp)
        times.append(time.perf_counter() - t)
        cpu_times.append(time.process_time() - c)
        if i == 0 and times[0] > long_call_s:
            break  # a call of seconds (64 envs x 256 candidates): warm-up effects are noise; one is enough
    if len(times) > 1:
        times, cpu_times = times[warmup:], cpu_times[warmup:]
    return dict(ms_per_action=1000 * statistics.median(times), cpu_ms_per_action=1000 * statistics.median(cpu_times),
                seconds=times)


def _evaluate_defaults() -> dict:
    return OmegaConf.to_container(OmegaConf.load(CONFIGS / "evaluate.yaml").sampling)


def latency(checkpoint: str | None, num_envs=(1, 64), repeats: int = 3, sampling: tuple | None = None) -> dict:
    """ms per action of GDP (configured steps), CEM and MPPI on the same latent model; ``sampling``
    ``(iterations, candidates, top_k)`` defaults to what ``upn_trl.evaluate method=cem|mppi`` runs
    (evaluate.yaml's candidates, as many iterations as GDP has steps)."""
    planner, config = gdp_planner(checkpoint)
    if sampling is None:
        defaults = _evaluate_defaults()
        sampling = (planner.optim_steps, defaults["num_candidates"], defaults["top_k"])
    iterations, candidates, top_k = sampling
    sampling = dict(num_candidates=candidates, top_k=top_k)
    policies = {
        "gdp": (planner, f"T={planner.planning_horizon}, {planner.optim_steps} steps, impl={planner.impl}"),
        **{m: (sampling_policy(m, planner, iterations, sampling["num_candidates"], sampling["top_k"]),
               f"T={planner.planning_horizon}, {iterations} iterations x {sampling['num_candidates']} candidates, "
               f"top {sampling['top_k']}") for m in SAMPLING_PLANNERS},
    }
    out = dict(weights=checkpoint or "random (upn_point config)", task=config["task"], image_size=config["image_size"])
    for n in num_envs:
        td = observation(config, n)
        # fewer repeats where one call is seconds (64 envs x 256 candidates)
        out[str(n)] = {name: dict(config=desc, **policy_latency(policy, td, repeats=repeats))
                       for name, (policy, desc) in policies.items()}
    return out


class TimedPolicy(TensorDictModuleBase):
    """Runs ``policy`` and accumulates the wall time of its calls (the planning time per action
    inside an MPC rollout)."""

    def __init__(self, policy):
        super().__init__()
        self.policy = policy
        self.in_keys, self.out_keys = list(policy.in_keys), list(policy.out_keys)
        self.seconds, self.cpu_seconds, self.calls = 0.0, 0.0, 0

    def forward(self, tensordict: TensorDictBase) -> TensorDictBase:
        t, c = time.perf_counter(), time.process_time()
        out = self.policy(tensordict)
        self.seconds += time.perf_counter() - t
        self.cpu_seconds += time.process_time() - c
        self.calls += 1
        return out


def _parse_settings(text: str) -> list[tuple[int, int]]:
    """``"2x32,4x64"`` -> ``[(2, 32), (4, 64)]`` (iterations x candidates)."""
    return [tuple(int(v) for v in item.split("x")) for item in text.split(",") if item]


def success(checkpoint: str | None, *, gdp_steps=(1, 2, 4, 8), sampling_settings=((1, 8), (2, 16), (4, 32)),
            episodes: int = 64, seed: int = 0, latency_repeats: int = 3, max_episode_steps: int | None = None) -> dict:
    """MPC success on ``episodes`` held-out tasks vs ms per action for each planner setting, and the
    target check: GDP's least time per action reaching CEM's best success / that CEM time.
    (``checkpoint=None``: random weights, only to exercise the code; the CLI requires one.)"""
    base, config = gdp_planner(checkpoint)
    steps = max_episode_steps or config["max_episode_steps"]
    obs1 = observation(config, 1, seed)
    runs = []

    def run(planner_name, setting, policy):
        torch.manual_seed(seed)
        timed = TimedPolicy(policy)
        result = evaluate(timed, config["task"], episodes=episodes, seed=seed, image_size=config["image_size"],
                          max_episode_steps=steps, baselines=False, split="test")
        one_env = policy_latency(policy, obs1, repeats=latency_repeats, seed=seed)
        calls = max(timed.calls, 1)
        row = dict(planner=planner_name, setting=setting, success_rate=result["upn"]["success_rate"],
                   final_distance=result["upn"]["final_distance"],
                   ms_per_action_1env=one_env["ms_per_action"], cpu_ms_per_action_1env=one_env["cpu_ms_per_action"],
                   ms_per_batched_action=1000 * timed.seconds / calls,
                   cpu_ms_per_batched_action=1000 * timed.cpu_seconds / calls, batch=episodes,
                   eval_wall_s=result["eval_wall_s"])
        print(json.dumps(row), flush=True)
        runs.append(row)

    for n in gdp_steps:
        run("gdp", dict(steps=n), gdp_planner(checkpoint, optim_steps=n)[0])
    for method in SAMPLING_PLANNERS:
        for iterations, candidates in sampling_settings:
            run(method, dict(iterations=iterations, candidates=candidates),
                sampling_policy(method, base, iterations, candidates))
    return dict(weights=checkpoint, task=config["task"], episodes=episodes, max_episode_steps=steps,
                planning_horizon=base.planning_horizon, runs=runs, target=equal_time_target(runs),
                target_cpu=equal_time_target(runs, "cpu_ms_per_action_1env"))


def equal_time_target(runs: list[dict], key: str = "ms_per_action_1env") -> dict:
    """CEM's best success rate and its (least) time per action; the least GDP time reaching that
    success and its fraction of CEM's (the issue's target: <= 1/5). ``None`` fields when no GDP
    setting reaches it."""
    cem = [r for r in runs if r["planner"] == "cem"]
    gdp = [r for r in runs if r["planner"] == "gdp"]
    if not cem or not gdp:
        return dict(reached=None, note="needs both gdp and cem runs")
    best = max(r["success_rate"] for r in cem)
    cem_ms = min(r[key] for r in cem if r["success_rate"] == best)
    reaching = [r for r in gdp if r["success_rate"] >= best]
    gdp_ms = min((r[key] for r in reaching), default=None)
    fraction = gdp_ms / cem_ms if gdp_ms is not None else None
    return dict(time_key=key, cem_best_success=best, cem_ms=cem_ms, gdp_ms=gdp_ms, gdp_fraction_of_cem_time=fraction,
                target_fraction=0.2, reached=fraction is not None and fraction <= 0.2)


def plot_success(result: dict, path: str | Path, key: str = "ms_per_action_1env") -> Path:
    """Success rate vs ms per action, one line per planner (log time axis), written atomically."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5), dpi=100)
    for name in ("gdp", "cem", "mppi"):
        rows = sorted((r for r in result["runs"] if r["planner"] == name), key=lambda r: r[key])
        if rows:
            ax.plot([r[key] for r in rows], [r["success_rate"] for r in rows], marker="o", label=name)
            for r in rows:
                label = "x".join(str(v) for v in r["setting"].values())
                ax.annotate(label, (r[key], r["success_rate"]), fontsize=6, textcoords="offset points", xytext=(3, 3))
    ax.set_xscale("log")
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # minor labels overlap on a short range
    ax.set_xlabel(f"planning ms per action ({'1 env' if key.endswith('1env') else 'batched'})")
    ax.set_ylabel(f"success rate ({result['episodes']} test tasks)")
    ax.set_title(f"{result['task']}: success vs planning time", fontsize=9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp)
    plt.close(fig)
    return Path(path)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("section", choices=["latency", "success"])
    parser.add_argument("--checkpoint", default=None, help="a checkpoint folder (load_planner); latency: optional")
    parser.add_argument("--num-envs", default="1,64")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--sampling", default=None,
                        help="latency: CEM / MPPI iterations x candidates (default: what upn_trl.evaluate runs)")
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--gdp-steps", default="1,2,4,8")
    parser.add_argument("--sampling-settings", default="1x8,2x16,4x32", help="iterations x candidates, for CEM and MPPI")
    parser.add_argument("--max-episode-steps", type=int, default=None)
    parser.add_argument("--plot", default=None, help="success: also write this PNG")
    args = parser.parse_args()
    if args.section == "latency":
        sampling = None
        if args.sampling:
            (iterations, candidates), = _parse_settings(args.sampling)
            sampling = (iterations, candidates, min(candidates, max(2, candidates // 8)))
        out = latency(args.checkpoint, num_envs=[int(v) for v in args.num_envs.split(",")], repeats=args.repeats,
                      sampling=sampling)
    else:
        if not args.checkpoint:
            parser.error("success needs --checkpoint (a trained model)")
        out = success(args.checkpoint, gdp_steps=[int(v) for v in args.gdp_steps.split(",")],
                      sampling_settings=_parse_settings(args.sampling_settings), episodes=args.episodes,
                      latency_repeats=args.repeats, max_episode_steps=args.max_episode_steps)
        if args.plot:
            out["plot"] = str(plot_success(out, args.plot))
    out["torch_threads"] = torch.get_num_threads()
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(out))


if __name__ == "__main__":
    main()
