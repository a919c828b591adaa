"""TorchRL environment over a batch of planar UPN tasks.

``batch_size=(B,)`` simulates B tasks at once, each in its own MuJoCo data
(:class:`~upn_trl.envs.simulator.TaskSimulator`). Each reset draws new tasks from ``split``
(or uses the ``layouts`` given); episodes are truncated after ``max_episode_steps`` and never
terminate on success (MPC keeps running; evaluation reads ``success`` at the end).
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from upn_trl.envs.goal_env import GoalTaskEnv
from upn_trl.envs.layouts import layout_arrays, sample_layouts
from upn_trl.envs.render import draw_arena, render_scenes
from upn_trl.envs.simulator import TaskSimulator, joint_state
from upn_trl.envs.tasks import SUCCESS_DISTANCE, get_task


class PlanarTaskEnv(GoalTaskEnv):
    """Goal-conditioned planar MuJoCo tasks with pixel observations.

    Observations: ``pixels`` and ``goal_pixels`` (uint8 ``[*B, 3, H, W]``, top-down; unless
    ``pixels=False``), ``joint_state``
    (float32 ``[*B, S]``: the point's position and velocity, or the reacher's ``(cos q, sin q, dq)``;
    :func:`~upn_trl.envs.simulator.joint_state`), ``goal_distance`` (float32 ``[*B, 1]``,
    metres), ``goal_position`` (float32 ``[*B, 2]``, metres: privileged, for the spatial-reward
    baseline) and ``success`` (bool ``[*B, 1]``, ``goal_distance < 0.05``). Reward: ``-goal_distance``.
    Action: forces / torques in ``[-1, 1]^action_dim`` (scaled by the actuator gear).

    Args:
        task: task name (see :data:`~upn_trl.envs.tasks.TASK_NAMES`).
        seed: seeds the task stream (same seed -> same tasks and, with the same actions, the
            same trajectories).
        image_size: pixels per side (>= 44).
        batch_size: ``()`` or ``(B,)``.
        device: where the output tensors live; simulation runs on CPU.
        split: ``"train"``, ``"val"`` or ``"test"``.
        renderer: ``"opencv"`` (fast) or ``"mujoco"``.
        max_episode_steps: defaults to the task's (point 50, reacher 100).
        layouts: fixed task layouts ``[B]`` used at every reset instead of drawing new tasks.
        pixels: render ``pixels`` and ``goal_pixels``; ``False`` leaves both out of the observation
            (and renders nothing) for consumers that read the state alone, e.g. the spatial reward.

    Examples:
        >>> env = PlanarTaskEnv("point_fovg", seed=0, image_size=64, batch_size=(2,))
        >>> env.rollout(3)["next", "pixels"].shape
        torch.Size([2, 3, 3, 64, 64])
    """

    def __init__(self, task: str, seed: int = 0, image_size: int = 84, batch_size=(1,), device="cpu",
                 split: str = "test", renderer: str = "opencv", max_episode_steps: int | None = None,
                 layouts: TensorDict | None = None, pixels: bool = True):
        self._arena = None  # the OpenCV renderer's images of the tasks without their robot
        super().__init__(get_task(task), success_distance=SUCCESS_DISTANCE, seed=seed, image_size=image_size,
                         batch_size=batch_size, device=device, split=split, renderer=renderer,
                         max_episode_steps=max_episode_steps, layouts=layouts, pixels=pixels)

    def _new_simulator(self, layouts: TensorDict) -> TaskSimulator:
        return TaskSimulator(self.spec_task, layouts)

    def _replace_tasks(self, indices: np.ndarray, layouts: TensorDict) -> None:
        self.sim.replace(indices, layouts)

    def _sample_layouts(self, num_tasks: int, seed: int) -> TensorDict:
        return sample_layouts(self.spec_task, self.split, num_tasks, seed=seed)

    def _render(self) -> torch.Tensor:
        return render_scenes(self.spec_task, self.layouts, self.sim.qpos, self.image_size, self.renderer, self._arena)

    def _render_goal(self) -> torch.Tensor:
        # every reset renders the goals after it changes the layouts: the arena (floor, walls, goal
        # marker, obstacles) is drawn here once, for the goal and for every step's image until the next
        if self.renderer == "opencv":
            self._arena = draw_arena(layout_arrays(self.layouts), self.image_size)
        return render_scenes(self.spec_task, self.layouts, self.layouts["goal_qpos"], self.image_size, self.renderer,
                             self._arena)

    def _robot_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        goal = self.layouts["goal_position"].numpy().astype(np.float64)
        return joint_state(self.spec_task, self.sim.qpos, self.sim.qvel), self.sim.position, goal

