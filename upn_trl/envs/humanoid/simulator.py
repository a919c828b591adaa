"""Batched physics of humanoid tasks (:mod:`upn_trl.envs.arena_simulator`, with Gymnasium's
``Humanoid-v5`` model, start noise, healthy range and motor range: :mod:`upn_trl.envs.humanoid.tasks`)."""
from __future__ import annotations

import functools

import mujoco
import numpy as np
from tensordict import TensorDict

from upn_trl.envs.arena_simulator import ArenaRobotSimulator
from upn_trl.envs.humanoid.model import build_humanoid_model, humanoid_xml
from upn_trl.envs.humanoid.tasks import (
    CONTROL_RANGE,
    FRAME_SKIP,
    HEALTHY_Z_RANGE,
    RESET_NOISE_SCALE,
    HumanoidTaskSpec,
    get_humanoid_task,
)


@functools.lru_cache(maxsize=1)
def _body_masses() -> np.ndarray:
    """``[nbody, 1]``: the humanoid's body masses (the world's is 0), as Gymnasium weighs them."""
    return mujoco.MjModel.from_xml_string(humanoid_xml()).body_mass[:, None].copy()


def centre_of_mass(data: mujoco.MjData) -> np.ndarray:
    """The humanoid's centre of mass ``[3]``: Gymnasium Humanoid-v5's ``mass_center``, the
    mass-weighted mean of the bodies' centres of mass (``xipos``; the arena adds no bodies)."""
    mass = _body_masses()
    return (mass * data.xipos[: len(mass)]).sum(0) / mass.sum()


class HumanoidSimulator(ArenaRobotSimulator):
    """Simulates a batch of humanoid tasks.

    Examples:
        >>> from upn_trl.envs.layouts import sample_layouts
        >>> spec = get_humanoid_task("humanoid_fovg")
        >>> sim = HumanoidSimulator(spec, sample_layouts(spec.layout_spec, "test", 2, seed=0), np.random.default_rng(0))
        >>> sim.step(np.zeros((2, 17))); sim.qpos.shape, sim.centre_of_mass.shape, bool(sim.healthy.all())
        ((2, 24), (2, 3), True)
    """

    z_range = HEALTHY_Z_RANGE
    frame_skip = FRAME_SKIP
    control_scale = CONTROL_RANGE

    def __init__(self, task: str | HumanoidTaskSpec, layouts: TensorDict, rng: np.random.Generator):
        super().__init__(get_humanoid_task(task), layouts, rng)

    def build_model(self, layout: dict[str, np.ndarray]) -> mujoco.MjModel:
        return build_humanoid_model(layout)

    def start_noise(self, model: mujoco.MjModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Humanoid-v5's: ``U(-0.01, 0.01)`` on every coordinate and velocity."""
        return (rng.uniform(-RESET_NOISE_SCALE, RESET_NOISE_SCALE, model.nq),
                rng.uniform(-RESET_NOISE_SCALE, RESET_NOISE_SCALE, model.nv))

    @property
    def centre_of_mass(self) -> np.ndarray:
        """``[B, 3]`` metres of the humanoid's arena (:func:`centre_of_mass`)."""
        return np.stack([centre_of_mass(d) for d in self.datas])
