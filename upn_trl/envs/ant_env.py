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
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from upn_trl.envs.ant_render import render_ant_scenes
from upn_trl.envs.ant_simulator import AntSimulator
from upn_trl.envs.ant_tasks import ARENA_SCALE, SUCCESS_DISTANCE, get_ant_task
from upn_trl.envs.layouts import sample_layouts
from upn_trl.envs.render import check_backend, check_image_size, render_scenes
from upn_trl.envs.tasks import SPLITS


def ant_joint_state(qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
    """The proprioceptive observation ``s_t``, ``[..., 27]``: ``qpos`` without the torso's x, y
    (height, orientation quaternion ``w, x, y, z``, 8 hinge angles), then ``qvel`` (the torso's
    linear velocity in the world frame and angular velocity in its own, 8 hinge velocities), as
    Gymnasium's Ant-v5 observes them (it appends contact forces, left out here)."""
    return np.concatenate([qpos[..., 2:], qvel], -1)


class AntPointArenaEnv(EnvBase):
    """Goal-conditioned ant navigation in the point robot's arena, with pixel observations.

    Observations: ``pixels`` (uint8 ``[*B, 3, H, W]``: the point arena, top-down, with the ant drawn
    at ``1 / ARENA_SCALE``) and ``goal_pixels`` (the same arena with the *point robot* at the goal,
    rendered exactly as the point tasks' goal images: the image the point robot's encoder was
    trained on, and what the paper's reward compares the ant's image with), both left out with
    ``pixels=False``; ``joint_state`` (float32 ``[*B, 27]``, :func:`ant_joint_state`);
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
        (torch.Size([2, 3, 3, 64, 64]), torch.Size([2, 3, 27]))
    """

    _batch_locked = True

    def __init__(self, task: str = "ant_fovg", seed: int = 0, image_size: int = 84, batch_size=(1,), device="cpu",
                 split: str = "test", renderer: str = "opencv", max_episode_steps: int | None = None,
                 layouts: TensorDict | None = None, pixels: bool = True):
        self.spec_task = get_ant_task(task)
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
        self.sim: AntSimulator | None = None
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

    @property
    def goal_position(self) -> np.ndarray:
        """``[B, 2]`` goals in metres of the ant's arena (the layouts' are in the point robot's)."""
        return self.layouts["goal_position"].numpy().astype(np.float64) * ARENA_SCALE

    def _observation(self) -> TensorDict:
        finite = lambda values: np.nan_to_num(values, nan=0.0, posinf=0.0, neginf=0.0)  # noqa: E731
        qpos, qvel = finite(self.sim.qpos), finite(self.sim.qvel)
        goal = self.goal_position
        distance = np.linalg.norm(qpos[:, :2] - goal, axis=-1, keepdims=True)
        obs = {}
        if self.pixels:
            obs["pixels"] = render_ant_scenes(self.spec_task, self.layouts, qpos, self.image_size, self.renderer)
            obs["goal_pixels"] = self._goal_pixels
        obs.update({
            "joint_state": torch.from_numpy(ant_joint_state(qpos, qvel)).float(),
            "goal_distance": torch.from_numpy(distance).float(),
            "goal_position": torch.from_numpy(goal).float(),
            "success": torch.from_numpy(distance < SUCCESS_DISTANCE),
        })
        return TensorDict({k: self._flat(v) for k, v in obs.items()}, batch_size=self.batch_size).to(self.device)

    def _draw_layouts(self) -> TensorDict:
        if self.fixed_layouts is not None:
            return self.fixed_layouts
        return sample_layouts(self.spec_task.layout_spec, self.split, self.num_tasks,
                              seed=int(self._rng.integers(2**62)))

    # -- EnvBase API ---------------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(-1).cpu().numpy()
        if self.sim is None or mask is None or mask.all():
            self.layouts = self._draw_layouts()
            if self.sim is None:
                self.sim = AntSimulator(self.spec_task, self.layouts, self._rng)
            else:  # the MjData of a task whose obstacles stay are reset, not reallocated
                self.sim.replace(np.arange(self.num_tasks), self.layouts, self._rng)
            self._step_count[:] = 0
        else:
            new = self._draw_layouts()
            indices = np.flatnonzero(mask)
            picked = torch.from_numpy(indices)
            self.sim.replace(indices, new[picked], self._rng)
            self.layouts[picked] = new[picked]
            self._step_count[indices] = 0
        if self.pixels:  # the point robot at the goal, drawn as the point tasks draw their goals
            self._goal_pixels = render_scenes(self.spec_task.point_spec, self.layouts, self.layouts["goal_qpos"],
                                              self.image_size, self.renderer)
        out = self._observation()
        false = torch.zeros((*self.batch_size, 1), dtype=torch.bool, device=self.device)
        out.update({"done": false, "terminated": false.clone(), "truncated": false.clone()})
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").reshape(self.num_tasks, -1).detach().cpu().numpy()
        self.sim.step(action)
        self._step_count += 1
        terminated = ~self.sim.healthy
        out = self._observation()
        truncated = self._step_count >= self.max_episode_steps

        def flag(values: np.ndarray) -> torch.Tensor:
            return self._flat(torch.from_numpy(values)[:, None]).to(self.device)

        out.update({
            "reward": -out["goal_distance"],
            "done": flag(terminated | truncated),
            "terminated": flag(terminated),
            "truncated": flag(truncated),
        })
        return out

    def _set_seed(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)
        self.sim = None
