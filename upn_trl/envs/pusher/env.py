"""TorchRL environment over a batch of pushing tasks: Gymnasium's 7-DoF pusher arm moves the
target object to the fixed goal, beside a distractor, seen by a perspective camera
(:mod:`upn_trl.envs.pusher.scene`, :mod:`upn_trl.envs.pusher.tasks`).

The paper's "3D 7-DoF control from a non-orthographic view": a UPN trained on pokes of this scene
rewards the arm for pushing. The env gives what every reward needs: the images for a latent reward
(``pixels``, and ``goal_pixels``: the object at the goal, the distractor where it starts, the arm's
hand against it as at the end of a poke: :func:`goal_qpos`), and the privileged positions for Gymnasium's shaped reward
(:class:`~upn_trl.rewards.ShapedPushReward`).
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import Unbounded

from upn_trl.envs.goal_env import GoalTaskEnv
from upn_trl.envs.pusher.poke import ArmController, finished_push_pose
from upn_trl.envs.pusher.poke_tasks import POKE_SUCCESS_DISTANCE, POKE_TASK_NAMES, get_poke_task, sample_poke_layouts
from upn_trl.envs.pusher.render import render_push_scenes
from upn_trl.envs.pusher.simulator import OBJECT_SLIDES, PushSimulator, start_qpos
from upn_trl.envs.pusher.tasks import (
    ARM_JOINTS,
    GOAL_POSITION,
    PUSH_TASK,
    PUSH_TASK_NAMES,
    SUCCESS_DISTANCE,
    arm_joint_state,
    sample_push_layouts,
)

#: the privileged 3D positions the env also observes (Gymnasium's ``get_body_com`` of each body)
POSITION_KEYS = {"fingertip_position": "tips_arm", "object_position": "object", "goal_body_position": "goal"}


class PushEnv(GoalTaskEnv):
    """Pushing an object to a fixed goal with a 7-DoF arm, with perspective pixel observations.

    Observations: ``pixels`` and ``goal_pixels`` (uint8 ``[*B, 3, H, W]``; left out with
    ``pixels=False``), ``joint_state`` (float32 ``[*B, 14]``: the arm's angles and velocities,
    Pusher-v5's first 14 observations), ``goal_distance`` (float32 ``[*B, 1]``: metres from the
    object to the goal, in the table's plane), ``goal_position`` (float32 ``[*B, 2]``, the goal's
    x, y), ``fingertip_position``, ``object_position``, ``goal_body_position`` (float32
    ``[*B, 3]``: privileged, for the shaped reward) and ``success`` (bool ``[*B, 1]``,
    ``goal_distance < 0.08``). Reward: ``-goal_distance``. Action: the 7 joint torques in
    ``[-1, 1]`` (Pusher-v5's ``[-2, 2]``, halved). Episodes never terminate; they are truncated
    after ``max_episode_steps`` (200, the paper's).

    Args:
        task: ``"push"``.
        seed: seeds the task stream and the arm's start velocities.
        image_size: pixels per side (>= 44).
        batch_size: ``()`` or ``(B,)``.
        device: where the output tensors live; simulation runs on CPU.
        split: ``"train"``, ``"val"`` or ``"test"``.
        renderer: ``"mujoco"``, the only one (a perspective camera; see
            :mod:`upn_trl.envs.pusher.render`).
        max_episode_steps: defaults to the paper's 200.
        layouts: fixed tasks ``[B]`` used at every reset instead of drawing new ones.
        pixels: render ``pixels`` and ``goal_pixels``; ``False`` renders nothing.

    Examples:
        >>> env = PushEnv(seed=0, image_size=48, batch_size=(2,))
        >>> td = env.rollout(3)
        >>> td["next", "pixels"].shape, td["next", "joint_state"].shape
        (torch.Size([2, 3, 3, 48, 48]), torch.Size([2, 3, 14]))
    """

    task_names = PUSH_TASK_NAMES
    success = SUCCESS_DISTANCE

    def __init__(self, task: str = "push", seed: int = 0, image_size: int = 64, batch_size=(1,), device="cpu",
                 split: str = "test", renderer: str = "mujoco", max_episode_steps: int | None = None,
                 layouts: TensorDict | None = None, pixels: bool = True):
        if task not in self.task_names:
            raise ValueError(f"unknown {type(self).__name__} task {task!r}; known: {', '.join(self.task_names)}")
        if renderer != "mujoco":
            raise ValueError(f"renderer={renderer!r}: the {task} task's perspective camera is drawn by MuJoCo's "
                             "renderer only; use renderer='mujoco'")
        super().__init__(self._task_spec(task), success_distance=self.success, seed=seed, image_size=image_size,
                         batch_size=batch_size, device=device, split=split, renderer=renderer,
                         max_episode_steps=max_episode_steps, layouts=layouts, pixels=pixels)

    @staticmethod
    def _task_spec(task: str):
        return PUSH_TASK

    def _make_specs(self) -> None:
        super()._make_specs()
        for key in POSITION_KEYS:
            self.observation_spec[key] = Unbounded(shape=(*self.batch_size, 3), dtype=torch.float32, device=self.device)

    def _observation(self) -> TensorDict:
        out = super()._observation()
        for key, body in POSITION_KEYS.items():
            out.set(key, self._flat(torch.from_numpy(self.sim.body_position(body)).float()).to(self.device))
        return out

    def _new_simulator(self, layouts: TensorDict) -> PushSimulator:
        return PushSimulator(layouts, self._rng)

    def _replace_tasks(self, indices: np.ndarray, layouts: TensorDict) -> None:
        self.sim.replace(indices, layouts, self._rng)

    def _sample_layouts(self, num_tasks: int, seed: int) -> TensorDict:
        return sample_push_layouts(self.split, num_tasks, seed=seed)

    def _render(self) -> torch.Tensor:
        return render_push_scenes(self.sim.qpos, self.image_size)

    def _render_goal(self) -> torch.Tensor:
        return render_push_scenes(goal_qpos(self.layouts), self.image_size)

    def _robot_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        joints = arm_joint_state(self.sim.qpos, self.sim.qvel)
        goal = np.tile(np.asarray(GOAL_POSITION), (len(self.sim), 1))
        return joints, self.sim.body_position("object")[:, :2], goal


class PokeEnv(PushEnv):
    """The poking tasks (:mod:`upn_trl.envs.pusher.poke_tasks`) as an env: the same scene, arm and
    observations as :class:`PushEnv`, but each task's goal is where its poke left the scene
    (``goal_pixels`` renders ``layouts["goal_qpos"]``, ``goal_position`` is the object's x, y
    there) and success is the object within 0.05 m of it. How a poke UPN is evaluated by MPC
    (``python -m upn_trl.train --config-name upn_poke``). Drawing new tasks runs their pokes."""

    task_names = POKE_TASK_NAMES
    success = POKE_SUCCESS_DISTANCE

    def __init__(self, task: str = "poke", **kwargs):
        super().__init__(task, **kwargs)

    @staticmethod
    def _task_spec(task: str):
        return get_poke_task(task)

    def _sample_layouts(self, num_tasks: int, seed: int) -> TensorDict:
        return sample_poke_layouts(self.split, num_tasks, seed=seed, task=self.spec_task)

    def _render_goal(self) -> torch.Tensor:
        return render_push_scenes(self.layouts["goal_qpos"].numpy(), self.image_size)

    def _robot_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        joints, position, _ = super()._robot_state()
        return joints, position, self.layouts["goal_position"].numpy().astype(np.float64)


def goal_qpos(layouts: TensorDict) -> np.ndarray:
    """``[B, 13]``: the goal images' states: the object at the goal, the distractor where it
    starts, and the arm as a poke that brought the object there would have left it, its hand's
    crossbar against the object's far side from the start, the prongs along the push
    (:func:`~upn_trl.envs.pusher.poke.finished_push_pose`). A poke UPN learnt what the end of a
    poke looks like: a goal image with the arm at rest would also reward pulling the arm away
    from the object it has to push."""
    goal = np.asarray(GOAL_POSITION)
    controller = ArmController()
    qpos = []
    for i in range(layouts.shape[0]):
        layout = {key: value[i].numpy() for key, value in layouts.items()}
        state = start_qpos(layout)
        state[OBJECT_SLIDES] = 0.0  # the object's slides are offsets from the goal
        state[:ARM_JOINTS] = finished_push_pose(goal, goal - np.asarray(layout["object_start"], np.float64), controller)
        qpos.append(state)
    return np.stack(qpos)
