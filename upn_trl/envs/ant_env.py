"""TorchRL environment over a batch of ant tasks: Gymnasium's ant walking to a goal in the point
robot's arena (:mod:`upn_trl.envs.ant_tasks`), seen top-down as the point robot's encoder sees.

``batch_size=(B,)`` simulates B tasks at once (:class:`~upn_trl.envs.ant_simulator.AntSimulator`).
Each reset draws new tasks from ``split`` (or uses the ``layouts`` given). An episode terminates
when the ant falls (Gymnasium's unhealthy state) and is truncated after ``max_episode_steps``; it
does not end on success.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict

from upn_trl.envs.ant_render import render_ant_scenes
from upn_trl.envs.ant_simulator import AntSimulator
from upn_trl.envs.ant_tasks import ARENA_SCALE, SUCCESS_DISTANCE, get_ant_task
from upn_trl.envs.goal_env import GoalTaskEnv
from upn_trl.envs.layouts import sample_layouts
from upn_trl.envs.render import render_scenes


def ant_joint_state(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """The proprioceptive observation ``s_t``, ``[..., 29]``: the whole ``qpos`` (the torso's x, y
    in metres, its height, orientation quaternion ``w, x, y, z``, 8 hinge angles), then ``qvel``
    (the torso's linear velocity in the world frame and angular velocity in its own, 8 hinge
    velocities): Gymnasium's Ant-v5 observation with ``exclude_current_positions_from_observation=
    False``, without the contact forces it appends.

    Why the x, y: the tasks' starts vary over the arena, and a policy that does not see where the
    ant is cannot tell which way its goal lies (PPO on the ant without them, README: every reward
    taught it to stand still). The reacher's joint angles fix where its arm is; the ant's hinges do
    not."""
    return np.concatenate([qpos, qvel], -1)


class AntPointArenaEnv(GoalTaskEnv):
    """Goal-conditioned ant navigation in the point robot's arena, with pixel observations.

    Observations: ``pixels`` (uint8 ``[*B, 3, H, W]``: the point arena, top-down, with the ant drawn
    at ``1 / ARENA_SCALE``) and ``goal_pixels`` (the same arena with the *point robot* at the goal,
    rendered exactly as the point tasks' goal images: the image the point robot's encoder was
    trained on, and what the paper's reward compares the ant's image with), both left out with
    ``pixels=False``; ``joint_state`` (float32 ``[*B, 29]``, :func:`ant_joint_state`);
    ``goal_distance`` (float32 ``[*B, 1]``, metres from the torso's x, y to the goal);
    ``goal_position`` (float32 ``[*B, 2]``, metres in the ant's arena: privileged, for the spatial
    reward) and ``success`` (bool ``[*B, 1]``, ``goal_distance < 0.5``, the paper's). Reward:
    ``-goal_distance``. Action: the 8 hinge motors in ``[-1, 1]`` (gear 150, Gymnasium's).
    ``terminated`` when the ant falls: its torso's height leaves ``[0.2, 1.0]`` m (Gymnasium's
    healthy range; above it is a flip or a jump), or its state is not finite (MuJoCo's own check,
    which puts a blown-up simulation back at ``qpos0``, counts too). The observations of a
    non-finite state read 0 where it is not finite, so that no NaN reaches a value network.

    Args:
        task: ant task name (:data:`~upn_trl.envs.ant_tasks.ANT_TASK_NAMES`).
        seed: seeds the task stream and the start states' noise (same seed -> same tasks and,
            with the same actions, the same trajectories).
        image_size: pixels per side (>= 44).
        batch_size: ``()`` or ``(B,)``.
        device: where the output tensors live; simulation runs on CPU.
        split: ``"train"``, ``"val"`` or ``"test"``.
        renderer: ``"opencv"`` (fast) or ``"mujoco"`` (reference).
        max_episode_steps: defaults to the paper's 1500.
        layouts: fixed ant layouts ``[B]`` used at every reset instead of drawing new tasks.
        pixels: render ``pixels`` and ``goal_pixels``; ``False`` renders nothing.

    Examples:
        >>> env = AntPointArenaEnv("ant_fovg", seed=0, image_size=64, batch_size=(2,))
        >>> td = env.rollout(3)
        >>> td["next", "pixels"].shape, td["next", "joint_state"].shape
        (torch.Size([2, 3, 3, 64, 64]), torch.Size([2, 3, 29]))
    """

    def __init__(self, task: str = "ant_fovg", seed: int = 0, image_size: int = 84, batch_size=(1,), device="cpu",
                 split: str = "test", renderer: str = "opencv", max_episode_steps: int | None = None,
                 layouts: TensorDict | None = None, pixels: bool = True):
        super().__init__(get_ant_task(task), success_distance=SUCCESS_DISTANCE, seed=seed, image_size=image_size,
                         batch_size=batch_size, device=device, split=split, renderer=renderer,
                         max_episode_steps=max_episode_steps, layouts=layouts, pixels=pixels)

    @property
    def goal_position(self) -> np.ndarray:
        """``[B, 2]`` goals in metres of the ant's arena (the layouts' are in the point robot's)."""
        return self.layouts["goal_position"].numpy().astype(np.float64) * ARENA_SCALE

    def _new_simulator(self, layouts: TensorDict) -> AntSimulator:
        return AntSimulator(self.spec_task, layouts, self._rng)

    def _replace_tasks(self, indices: np.ndarray, layouts: TensorDict) -> None:
        self.sim.replace(indices, layouts, self._rng)

    def _sample_layouts(self, num_tasks: int, seed: int) -> TensorDict:
        return sample_layouts(self.spec_task.layout_spec, self.split, num_tasks, seed=seed)

    def _render(self) -> torch.Tensor:
        qpos = np.nan_to_num(self.sim.qpos, nan=0.0, posinf=0.0, neginf=0.0)
        return render_ant_scenes(self.spec_task, self.layouts, qpos, self.image_size, self.renderer)

    def _render_goal(self) -> torch.Tensor:
        # the point robot at the goal, drawn as the point tasks draw their goals
        return render_scenes(self.spec_task.point_spec, self.layouts, self.layouts["goal_qpos"], self.image_size,
                             self.renderer)

    def _robot_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # a blown-up state reads 0 where it is not finite, so that no NaN reaches a value network
        finite = lambda values: np.nan_to_num(values, nan=0.0, posinf=0.0, neginf=0.0)  # noqa: E731
        qpos, qvel = finite(self.sim.qpos), finite(self.sim.qvel)
        return ant_joint_state(qpos, qvel), qpos[:, :2], self.goal_position

    def _terminated(self) -> np.ndarray:
        return ~self.sim.healthy
