"""TorchRL environment over a batch of planar UPN tasks.

``batch_size=(B,)`` simulates B tasks at once, each in its own MuJoCo data
(:class:`~upn_trl.envs.simulator.TaskSimulator`). Each reset draws new tasks from ``split``
(or uses the ``layouts`` given); episodes are truncated after ``max_episode_steps`` and never
terminate on success (MPC keeps running; evaluation reads ``success`` at the end).
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from upn_trl.envs.ant_env import AntPointArenaEnv
from upn_trl.envs.ant_tasks import ANT_TASK_NAMES
from upn_trl.envs.render import check_backend, check_image_size, render_scenes
from upn_trl.envs.simulator import TaskSimulator, joint_state
from upn_trl.envs.layouts import sample_layouts
from upn_trl.envs.tasks import SPLITS, SUCCESS_DISTANCE, get_task


class PlanarTaskEnv(EnvBase):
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

    _batch_locked = True

    def __init__(self, task: str, seed: int = 0, image_size: int = 84, batch_size=(1,), device="cpu",
                 split: str = "test", renderer: str = "opencv", max_episode_steps: int | None = None,
                 layouts: TensorDict | None = None, pixels: bool = True):
        self.spec_task = get_task(task)
        self.pixels = bool(pixels)
        self.image_size = check_image_size(image_size)
        self.renderer = check_backend(renderer)
        if split not in SPLITS:
            raise ValueError(f"unknown split {split!r}; expected one of {SPLITS}")
        self.split = split
        batch_size = torch.Size(batch_size)
        if len(batch_size) > 1:
            raise ValueError(f"batch_size must be () or (B,), got {tuple(batch_size)}")
        super().__init__(device=torch.device(device), batch_size=batch_size)
        self.num_tasks = batch_size.numel() if len(batch_size) else 1
        if layouts is not None and layouts.shape[0] != self.num_tasks:
            raise ValueError(f"layouts has {layouts.shape[0]} tasks, the batch needs {self.num_tasks}")
        self.fixed_layouts = layouts
        self.max_episode_steps = max_episode_steps or self.spec_task.max_episode_steps
        self._make_specs()
        self.sim: TaskSimulator | None = None
        self.layouts: TensorDict | None = None
        self._goal_pixels = None
        self._step_count = np.zeros(self.num_tasks, dtype=np.int64)
        self.set_seed(seed)

    def _make_specs(self) -> None:
        b, s, hw = self.batch_size, self.spec_task, (3, self.image_size, self.image_size)
        image = Bounded(0, 255, shape=(*b, *hw), dtype=torch.uint8, device=self.device)
        images = {"pixels": image, "goal_pixels": image.clone()} if self.pixels else {}
        self.observation_spec = Composite(
            **images,
            joint_state=Unbounded(shape=(*b, s.joint_state_dim), dtype=torch.float32, device=self.device),
            goal_distance=Unbounded(shape=(*b, 1), dtype=torch.float32, device=self.device),
            goal_position=Unbounded(shape=(*b, 2), dtype=torch.float32, device=self.device),
            success=Binary(n=1, shape=(*b, 1), dtype=torch.bool, device=self.device),
            shape=b, device=self.device,
        )
        self.action_spec = Bounded(-1.0, 1.0, shape=(*b, s.action_dim), dtype=torch.float32, device=self.device)
        self.reward_spec = Unbounded(shape=(*b, 1), dtype=torch.float32, device=self.device)
        flag = Binary(n=1, shape=(*b, 1), dtype=torch.bool, device=self.device)
        self.done_spec = Composite(done=flag, terminated=flag.clone(), truncated=flag.clone(), shape=b, device=self.device)

    # -- helpers -------------------------------------------------------------------------
    def _flat(self, tensor: torch.Tensor) -> torch.Tensor:
        return tensor.reshape(*self.batch_size, *tensor.shape[1:]) if len(self.batch_size) else tensor[0]

    def _observation(self) -> TensorDict:
        qpos, qvel = self.sim.qpos, self.sim.qvel
        goal = self.layouts["goal_position"].numpy().astype(np.float64)
        distance = np.linalg.norm(self.sim.position - goal, axis=-1, keepdims=True)
        obs = {}
        if self.pixels:
            obs["pixels"] = render_scenes(self.spec_task, self.layouts, qpos, self.image_size, self.renderer)
            obs["goal_pixels"] = self._goal_pixels
        obs.update({
            "joint_state": torch.from_numpy(joint_state(self.spec_task, qpos, qvel)).float(),
            "goal_distance": torch.from_numpy(distance).float(),
            "goal_position": self.layouts["goal_position"].float(),
            "success": torch.from_numpy(distance < SUCCESS_DISTANCE),
        })
        return TensorDict({k: self._flat(v) for k, v in obs.items()}, batch_size=self.batch_size).to(self.device)

    def _draw_layouts(self) -> TensorDict:
        if self.fixed_layouts is not None:
            return self.fixed_layouts
        return sample_layouts(self.spec_task, self.split, self.num_tasks, seed=int(self._rng.integers(2**62)))

    # -- EnvBase API ---------------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(-1).cpu().numpy()
        if self.sim is None or mask is None or mask.all():
            self.layouts = self._draw_layouts()
            if self.sim is None:
                self.sim = TaskSimulator(self.spec_task, self.layouts)
            else:  # the MjData of a task whose obstacles stay are reset, not reallocated
                self.sim.replace(np.arange(self.num_tasks), self.layouts)
            self._step_count[:] = 0
        else:
            new = self._draw_layouts()
            indices = np.flatnonzero(mask)
            picked = torch.from_numpy(indices)
            self.sim.replace(indices, new[picked])
            self.layouts[picked] = new[picked]
            self._step_count[indices] = 0
        if self.pixels:
            self._goal_pixels = render_scenes(self.spec_task, self.layouts, self.layouts["goal_qpos"],
                                              self.image_size, self.renderer)
        out = self._observation()
        false = torch.zeros((*self.batch_size, 1), dtype=torch.bool, device=self.device)
        out.update({"done": false, "terminated": false.clone(), "truncated": false.clone()})
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").reshape(self.num_tasks, -1).detach().cpu().numpy()
        self.sim.step(action)
        self._step_count += 1
        out = self._observation()
        truncated = torch.from_numpy(self._step_count >= self.max_episode_steps)[:, None]
        truncated = self._flat(truncated).to(self.device)
        out.update({
            "reward": -out["goal_distance"],
            "done": truncated,
            "terminated": torch.zeros_like(truncated),
            "truncated": truncated.clone(),
        })
        return out

    def _set_seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)
        self.sim = None


def make_env(task: str, seed: int = 0, image_size: int = 84, batch_size=(1,), device="cpu", split: str = "test",
             renderer: str = "opencv", max_episode_steps: int | None = None, layouts: TensorDict | None = None,
             backend: str | None = None, pixels: bool = True) -> PlanarTaskEnv | AntPointArenaEnv:
    """Build the env of a task: a :class:`PlanarTaskEnv`, or an
    :class:`~upn_trl.envs.ant_env.AntPointArenaEnv` for an ant task
    (:data:`~upn_trl.envs.ant_tasks.ANT_TASK_NAMES`); ``backend`` is an alias of ``renderer``.

    Examples:
        >>> from torchrl.envs.utils import check_env_specs
        >>> check_env_specs(make_env("reacher3_vovg", image_size=48, batch_size=(2,)))
    """
    if backend is not None:
        renderer = backend
    # the ant's tasks have their own registry: a planar TaskSpec's robot, C-space and expert are
    # the planar ones, and the ant has none of them
    env_class = AntPointArenaEnv if task in ANT_TASK_NAMES else PlanarTaskEnv
    return env_class(task, seed=seed, image_size=image_size, batch_size=batch_size, device=device,
                         split=split, renderer=renderer, max_episode_steps=max_episode_steps, layouts=layouts,
                         pixels=pixels)
