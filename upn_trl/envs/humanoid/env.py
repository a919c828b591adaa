"""TorchRL environment over a batch of humanoid tasks: Gymnasium's humanoid walking to a goal in
the point robot's arena (:mod:`upn_trl.envs.humanoid.tasks`), its images the point robot's: the
point robot drawn where the humanoid's centre of mass is (the paper's re-rendering).

``batch_size=(B,)`` simulates B tasks at once. An episode terminates when the humanoid falls
(Gymnasium's unhealthy state) and is truncated after ``max_episode_steps`` (4000, the paper's).
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from upn_trl.envs.ant_tasks import ARENA_SCALE
from upn_trl.envs.goal_env import GoalTaskEnv
from upn_trl.envs.humanoid.simulator import HumanoidSimulator
from upn_trl.envs.humanoid.tasks import SUCCESS_DISTANCE, get_humanoid_task
from upn_trl.envs.layouts import sample_layouts
from upn_trl.envs.render import render_scenes


def finite(values: np.ndarray) -> np.ndarray:
    """``values`` with 0 where they are not finite, so that no NaN of a blown-up state reaches a network."""
    return np.nan_to_num(values, nan=0.0, posinf=0.0, neginf=0.0)


class HumanoidPointArenaEnv(GoalTaskEnv):
    """Goal-conditioned humanoid navigation in the point robot's arena, with the point robot's images.

    Observations: ``pixels`` (uint8 ``[*B, 3, H, W]``: the point arena, top-down, with the *point
    robot* at the humanoid's centre of mass, scaled by ``1 / ARENA_SCALE``: what a point UPN's
    encoder reads) and ``goal_pixels`` (the point robot at the goal, as the point tasks draw their
    goals), both left out with ``pixels=False``; ``joint_state`` (float32 ``[*B, 47]``: ``qpos`` and
    ``qvel``, the torso's x, y kept); ``goal_distance`` (float32 ``[*B, 1]``, metres from the centre
    of mass's x, y to the goal); ``goal_position`` (float32 ``[*B, 2]``, metres: privileged, for
    the spatial reward) and ``success`` (bool ``[*B, 1]``, ``goal_distance < 0.5``). Reward:
    ``-goal_distance``. Action: the 17 motors in ``[-1, 1]`` (times humanoid.xml's control range
    0.4, gear 100). ``terminated`` when the humanoid falls: its torso's height leaves ``[1.0, 2.0]``
    m (Gymnasium's healthy range), or its state is not finite.

    Args:
        task: humanoid task name (:data:`~upn_trl.envs.humanoid.tasks.HUMANOID_TASK_NAMES`).
        seed, image_size, batch_size, device, split, renderer, max_episode_steps, layouts, pixels:
            as :class:`~upn_trl.envs.ant_env.AntPointArenaEnv`'s.

    Examples:
        >>> env = HumanoidPointArenaEnv("humanoid_fovg", seed=0, image_size=64, batch_size=(2,))
        >>> td = env.rollout(3)
        >>> td["next", "pixels"].shape, td["next", "joint_state"].shape
        (torch.Size([2, 3, 3, 64, 64]), torch.Size([2, 3, 47]))
    """

    def __init__(self, task: str = "humanoid_fovg", seed: int = 0, image_size: int = 84, batch_size=(1,),
                 device="cpu", split: str = "test", renderer: str = "opencv", max_episode_steps: int | None = None,
                 layouts: TensorDict | None = None, pixels: bool = True):
        super().__init__(get_humanoid_task(task), success_distance=SUCCESS_DISTANCE, seed=seed, image_size=image_size,
                         batch_size=batch_size, device=device, split=split, renderer=renderer,
                         max_episode_steps=max_episode_steps, layouts=layouts, pixels=pixels)

    @property
    def goal_position(self) -> np.ndarray:
        """``[B, 2]`` goals in metres of the humanoid's arena (the layouts' are in the point robot's)."""
        return self.layouts["goal_position"].numpy().astype(np.float64) * ARENA_SCALE

    def _new_simulator(self, layouts: TensorDict) -> HumanoidSimulator:
        return HumanoidSimulator(self.spec_task, layouts, self._rng)

    def _replace_tasks(self, indices: np.ndarray, layouts: TensorDict) -> None:
        self.sim.replace(indices, layouts, self._rng)

    def _sample_layouts(self, num_tasks: int, seed: int) -> TensorDict:
        return sample_layouts(self.spec_task.layout_spec, self.split, num_tasks, seed=seed)

    def _render(self) -> torch.Tensor:
        # the point robot where the centre of mass is, in the point robot's units
        position = finite(self.sim.centre_of_mass[:, :2]) / ARENA_SCALE
        return render_scenes(self.spec_task.point_spec, self.layouts, torch.from_numpy(position).float(),
                             self.image_size, self.renderer)

    def _render_goal(self) -> torch.Tensor:
        return render_scenes(self.spec_task.point_spec, self.layouts, self.layouts["goal_qpos"], self.image_size,
                             self.renderer)

    def _robot_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        qpos, qvel = finite(self.sim.qpos), finite(self.sim.qvel)
        return np.concatenate([qpos, qvel], -1), finite(self.sim.centre_of_mass[:, :2]), self.goal_position

    def _terminated(self) -> np.ndarray:
        return ~self.sim.healthy
