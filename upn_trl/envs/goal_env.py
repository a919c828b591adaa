"""What every goal-reaching task env here shares: the batch of tasks, the specs, partial resets,
truncation, and the observation's goal keys.

:class:`GoalTaskEnv` is the base of :class:`~upn_trl.envs.planar_env.PlanarTaskEnv` (the point
robot and the reachers) and :class:`~upn_trl.envs.ant_env.AntPointArenaEnv` (Gymnasium's ant in the
point robot's arena). A subclass says how to build and refill its simulator, how to draw its
images, where its robot and goal are, and when it has fallen; this class turns that into
TorchRL's ``EnvBase`` API. ``batch_size=(B,)`` simulates B tasks at once; each reset draws new
tasks from ``split`` (or uses the ``layouts`` given), a partial reset (``"_reset"`` mask) only the
masked ones; episodes are truncated after ``max_episode_steps``.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Binary, Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from upn_trl.envs.render import check_backend, check_image_size
from upn_trl.envs.tasks import SPLITS


class GoalTaskEnv(EnvBase):
    """Base class of the goal-conditioned task envs (see the module docstring).

    Observations: ``pixels`` and ``goal_pixels`` (uint8 ``[*B, 3, H, W]``; unless
    ``pixels=False``), ``joint_state`` (float32 ``[*B, S]``), ``goal_distance`` (float32 ``[*B, 1]``,
    metres), ``goal_position`` (float32 ``[*B, 2]``, metres: privileged, for the spatial-reward
    baseline) and ``success`` (bool ``[*B, 1]``, ``goal_distance < success_distance``). Reward:
    ``-goal_distance``. Action: ``[-1, 1]^action_dim``.

    Args:
        spec_task: the task distribution (needs ``joint_state_dim``, ``action_dim``,
            ``max_episode_steps``).
        success_distance: metres from the goal that count as reached.
        seed, image_size, batch_size, device, split, renderer, max_episode_steps, layouts, pixels:
            see :class:`~upn_trl.envs.planar_env.PlanarTaskEnv`.

    What a subclass provides: :meth:`_new_simulator`, :meth:`_replace_tasks`,
    :meth:`_sample_layouts`, :meth:`_render`, :meth:`_render_goal`, :meth:`_robot_state` and, for
    a robot that can fall, :meth:`_terminated`.
    """

    _batch_locked = True

    def __init__(self, spec_task, *, success_distance: float, seed: int = 0, image_size: int = 84, batch_size=(1,),
                 device="cpu", split: str = "test", renderer: str = "opencv", max_episode_steps: int | None = None,
                 layouts: TensorDict | None = None, pixels: bool = True):
        self.spec_task = spec_task
        self.success_distance = float(success_distance)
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
        self.max_episode_steps = max_episode_steps or spec_task.max_episode_steps
        self._make_specs()
        self.sim = None
        self.layouts: TensorDict | None = None
        self._goal_pixels = None
        self._step_count = np.zeros(self.num_tasks, dtype=np.int64)
        self.set_seed(seed)

    # -- what a subclass provides ----------------------------------------------------------
    def _new_simulator(self, layouts: TensorDict):
        """A simulator of the tasks ``layouts`` (``[B]``), at their starts."""
        raise NotImplementedError

    def _replace_tasks(self, indices: np.ndarray, layouts: TensorDict) -> None:
        """Put the tasks ``layouts`` (one per index) into ``self.sim`` at ``indices``, at their starts."""
        raise NotImplementedError

    def _sample_layouts(self, num_tasks: int, seed: int) -> TensorDict:
        """``num_tasks`` new tasks of ``self.split``, drawn with ``seed``."""
        raise NotImplementedError

    def _render(self) -> torch.Tensor:
        """uint8 ``[B, 3, H, W]``: the scenes as they are now."""
        raise NotImplementedError

    def _render_goal(self) -> torch.Tensor:
        """uint8 ``[B, 3, H, W]``: the goal images of ``self.layouts``."""
        raise NotImplementedError

    def _robot_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(joint_state [B, S], position [B, 2], goal [B, 2])``: the proprioceptive observation,
        and where the robot's reaching point and the goal are, in metres."""
        raise NotImplementedError

    def _terminated(self) -> np.ndarray:
        """bool ``[B]``: episodes that end before truncation (none, unless a robot can fall)."""
        return np.zeros(self.num_tasks, dtype=bool)

    # -- specs and observations ------------------------------------------------------------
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

    def _flat(self, tensor: torch.Tensor) -> torch.Tensor:
        return tensor.reshape(*self.batch_size, *tensor.shape[1:]) if len(self.batch_size) else tensor[0]

    def _observation(self) -> TensorDict:
        joints, position, goal = self._robot_state()
        distance = np.linalg.norm(position - goal, axis=-1, keepdims=True)
        obs = {"pixels": self._render(), "goal_pixels": self._goal_pixels} if self.pixels else {}
        obs.update({
            "joint_state": torch.from_numpy(joints).float(),
            "goal_distance": torch.from_numpy(distance).float(),
            "goal_position": torch.from_numpy(goal).float(),
            "success": torch.from_numpy(distance < self.success_distance),
        })
        return TensorDict({k: self._flat(v) for k, v in obs.items()}, batch_size=self.batch_size).to(self.device)

    def _draw_layouts(self) -> TensorDict:
        if self.fixed_layouts is not None:
            return self.fixed_layouts
        return self._sample_layouts(self.num_tasks, int(self._rng.integers(2**62)))

    # -- EnvBase API -----------------------------------------------------------------------
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        mask = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(-1).cpu().numpy()
        if self.sim is None or mask is None or mask.all():
            self.layouts = self._draw_layouts()
            if self.sim is None:
                self.sim = self._new_simulator(self.layouts)
            else:  # the MjData of a task whose obstacles stay are reset, not reallocated
                self._replace_tasks(np.arange(self.num_tasks), self.layouts)
            self._step_count[:] = 0
        else:
            new = self._draw_layouts()
            indices = np.flatnonzero(mask)
            picked = torch.from_numpy(indices)
            self._replace_tasks(indices, new[picked])
            self.layouts[picked] = new[picked]
            self._step_count[indices] = 0
        if self.pixels:
            self._goal_pixels = self._render_goal()
        out = self._observation()
        false = torch.zeros((*self.batch_size, 1), dtype=torch.bool, device=self.device)
        out.update({"done": false, "terminated": false.clone(), "truncated": false.clone()})
        return out

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        action = tensordict.get("action").reshape(self.num_tasks, -1).detach().cpu().numpy()
        self.sim.step(action)
        self._step_count += 1
        terminated = self._terminated()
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
