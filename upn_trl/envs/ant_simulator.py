"""Batched physics of ant tasks (:mod:`upn_trl.envs.arena_simulator`, with the ant's model, start
noise and healthy range). Starts, steps and falls follow Gymnasium's ``Ant-v5``
(:mod:`upn_trl.envs.ant_tasks` says what is kept).
"""
from __future__ import annotations

import functools

import mujoco
import numpy as np
from tensordict import TensorDict

from upn_trl.envs.ant_mjcf import build_ant_model
from upn_trl.envs.ant_tasks import FRAME_SKIP, HEALTHY_Z_RANGE, RESET_NOISE_SCALE, AntTaskSpec, get_ant_task
from upn_trl.envs.arena_simulator import ArenaRobotSimulator
from upn_trl.envs.arena_simulator import healthy as _healthy

#: Gymnasium Ant-v5's ``is_healthy``, batched (:func:`~upn_trl.envs.arena_simulator.healthy` with the
#: ant's height range): bool ``[...]`` from ``qpos [..., 15]``, ``qvel [..., 14]``
healthy = functools.partial(_healthy, z_range=HEALTHY_Z_RANGE)


class AntSimulator(ArenaRobotSimulator):
    """Simulates a batch of ant tasks (:class:`~upn_trl.envs.arena_simulator.ArenaRobotSimulator`).

    Args:
        task: ant task name or spec.
        layouts: TensorDict ``[B]`` of ant layouts (point robot's units,
            ``sample_layouts(spec.layout_spec, ...)``).
        rng: draws the start states' noise.

    Examples:
        >>> from upn_trl.envs.layouts import sample_layouts
        >>> spec = get_ant_task("ant_fovg")
        >>> sim = AntSimulator(spec, sample_layouts(spec.layout_spec, "test", 2, seed=0), np.random.default_rng(0))
        >>> sim.step(np.zeros((2, 8))); sim.qpos.shape, bool(sim.healthy.all())
        ((2, 15), True)
    """

    z_range = HEALTHY_Z_RANGE
    frame_skip = FRAME_SKIP

    def __init__(self, task: str | AntTaskSpec, layouts: TensorDict, rng: np.random.Generator):
        super().__init__(get_ant_task(task), layouts, rng)

    def build_model(self, layout: dict[str, np.ndarray]) -> mujoco.MjModel:
        return build_ant_model(layout)

    def start_noise(self, model: mujoco.MjModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Ant-v5's: ``U(-0.1, 0.1)`` on every coordinate, velocities ``0.1 N(0, 1)``."""
        return (rng.uniform(-RESET_NOISE_SCALE, RESET_NOISE_SCALE, model.nq),
                RESET_NOISE_SCALE * rng.standard_normal(model.nv))
