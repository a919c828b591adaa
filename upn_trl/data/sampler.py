"""Batches of (observation, goal, expert plan) sub-sequences drawn from stored demonstrations.

The paper (supplementary, "Planning Updates / Horizon") extracts many training pairs from one
demonstration by picking ``t1 < t2`` and planning over the dynamic horizon ``h = t2 - t1`` (padded
and masked like a dynamic RNN), and ("Outer Loop Loss and Training / Batch Sampling") skews the
horizon short with a Poisson distribution for the first 3e5 updates, then samples it uniformly.

Why a plain class rather than a ``torchrl.data.replay_buffers.Sampler``: a torchrl ``Sampler``
returns *indices* into a storage of items, and its ``sample(storage, batch_size)`` knows no
training step. A batch here is not a set of stored items but a sub-sequence cut out of each demo
plus two images rendered from its states, and the horizon distribution depends on the update
index (curriculum). Forcing that through ``Sampler`` + ``ReplayBuffer`` transforms would hide the
update index in mutable state; ``DemoSampler.sample(update_index)`` keeps each batch a pure
function of ``(seed, update_index)``, which also makes resumed runs see the same batches.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict
from tqdm.auto import tqdm

from upn_trl.data.storage import DemoSplit
from upn_trl.envs import render_task_scenes, task_spec
from upn_trl.envs.simulator import robot_position
from upn_trl.envs.tasks import TASK_NAMES, get_task

__all__ = ["DemoSampler"]


def _plain(tensor: torch.Tensor) -> torch.Tensor:
    """View a memory-mapped tensor as a plain ``torch.Tensor`` (same file-backed storage)."""
    return tensor.as_subclass(torch.Tensor)


class DemoSampler:
    """Draws random demo sub-sequences with a horizon curriculum and renders their end points.

    For each of the ``batch_size`` samples: a demo ``i`` uniformly among the demos with at least
    ``min_horizon`` valid transitions, then a horizon ``h``, then a start ``t1`` uniform in
    ``[0, length_i - h]`` (so ``t2 = t1 + h <= length_i``). With
    ``h_max = min(max_horizon, length_i)``:

    * ``update_index < curriculum_updates``: ``h = clip(1 + Poisson(poisson_rate), min_horizon, h_max)``
      (the paper's skew towards short horizons);
    * afterwards: ``h`` uniform in ``[min_horizon, h_max]``.

    With ``final_goal_fraction > 0``, that fraction of the samples instead takes the demo's final,
    settled state (the task's goal) as the goal image, ``t1`` uniform over the demo and the full
    horizon ``h = max_horizon``: the plan covers the next T expert steps towards a goal that may
    lie beyond the horizon, and past the demo's end the expert holds still (action 0; the demos end
    settled at the goal). That is exactly how MPC uses the planner at test time, with a fixed plan
    length and the task's goal image (the paper's horizons cover whole episodes, so its batches
    need no such samples).

    All index arithmetic is vectorised numpy; the two images per sample come from one batched
    ``upn_trl.envs.render_task_scenes`` call on the demo's stored layout and states, or, with
    ``prerender``, from every stored state rendered once when the sampler is made (the poking
    task's: MuJoCo draws its perspective camera at a few hundred frames/s, the planar tasks' OpenCV
    renderer at tens of thousands, and a batch needs 2B images while a demo has L+1 states).

    Args:
        dataset_split: :class:`~upn_trl.data.storage.DemoSplit`, e.g. ``dataset.split("train")``.
        batch_size: samples per batch, B.
        max_horizon: T, the padded plan length (the paper: 50 for the point robot, 100 reacher).
        image_size: H = W of the rendered images.
        curriculum_updates: number of initial updates that use the Poisson horizons (paper: 3e5).
        poisson_rate: rate of the Poisson distribution (mean horizon ``1 + rate`` before clipping).
        seed: base seed; batch ``k`` is a pure function of ``(seed, k)`` and the data.
        min_horizon: shortest horizon sampled (>= 1).
        render_backend: ``backend`` argument of ``render_task_scenes``.
        final_goal_fraction: share of samples whose goal is the demo's final state (see above).
        hold_fraction: share of those final-goal samples that start after the demo's end, with
            the robot settled at the goal and the expert holding still (action 0) for the whole
            plan: what MPC meets for the rest of an episode once it has arrived.
        prerender: render every stored state of the split once, here, and index the images (uint8
            in memory: ``N (L+1) 3 H W`` bytes, 420 MB for 1,000 pokes at 48 px); ``None``: as the
            task's spec says (``prerender_images``: the poking task's).
        rank, world_size: data-parallel training (:mod:`upn_trl.training.distributed`): the
            ``batch_size`` samples are the global batch, and this sampler returns its ``rank``-th
            of ``world_size`` equal slices, so the ranks' batches together are exactly one
            process's batch (a pure function of ``(seed, update_index, rank)``).

    Returns of :meth:`sample`: TensorDict, batch [B], with

    * ``"pixels"`` uint8 [B, 3, H, W]: the state at ``t1`` rendered in the demo's layout,
    * ``"goal_pixels"`` uint8 [B, 3, H, W]: the state at ``t2 = t1 + horizon``,
    * ``"joint_state"`` float32 [B, S]: the proprioceptive state at ``t1``
      (:func:`upn_trl.envs.simulator.joint_state`), ``"goal_joint_state"`` the same at ``t2``,
    * ``"position"`` float32 [B, 2]: the point whose distance to the goal decides success at
      ``t1`` (:func:`upn_trl.envs.simulator.robot_position`: the point robot's centre, the
      reacher's end effector), ``"goal_position"`` the same at ``t2``; planar tasks only (read by
      the metric auxiliary's ``metric_reference="position"``),
    * ``"expert_action"`` float32 [B, T, A]: actions ``t1 .. t2-1``, zero after the horizon,
    * ``"next_joint_state"`` float32 [B, T, S]: the joint states ``t1+1 .. t1+T`` those actions
      led to (past the demo's end, its settled last state; read by the rollout-pose auxiliary),
    * ``"mask"`` bool [B, T]: True on the first ``horizon`` steps,
    * ``"horizon"`` int64 [B]: ``t2 - t1`` (the planned steps; for final-goal samples T, while
      ``t2`` is the demo's end),
    * ``"demo_index"``, ``"start_step"``, ``"goal_step"`` int64 [B]: which demo, ``t1`` and ``t2``.

    Examples:
        >>> from upn_trl.data import DemoDataset, DemoSampler
        >>> ds = DemoDataset.load("data/point_fovg-n1000-s0")                           # doctest: +SKIP
        >>> sampler = DemoSampler(ds.split("train"), batch_size=128, max_horizon=24, image_size=64,
        ...                       curriculum_updates=1000, poisson_rate=3.0, seed=0)     # doctest: +SKIP
        >>> batch = sampler.sample(0)                                                   # doctest: +SKIP
        >>> batch["pixels"].shape, batch["expert_action"].shape                         # doctest: +SKIP
        (torch.Size([128, 3, 64, 64]), torch.Size([128, 24, 2]))
    """

    def __init__(
        self,
        dataset_split: DemoSplit,
        batch_size: int,
        max_horizon: int,
        image_size: int,
        curriculum_updates: int,
        poisson_rate: float,
        seed: int,
        min_horizon: int = 1,
        render_backend: str = "opencv",
        final_goal_fraction: float = 0.0,
        hold_fraction: float = 0.0,
        rank: int = 0,
        world_size: int = 1,
        prerender: bool | None = None,
    ) -> None:
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        if world_size < 1 or not 0 <= rank < world_size:
            raise ValueError(f"need 0 <= rank < world_size, got rank {rank} of {world_size}")
        if batch_size % world_size:
            raise ValueError(f"batch_size {batch_size} must split evenly over {world_size} data-parallel ranks")
        if not 1 <= min_horizon <= max_horizon:
            raise ValueError(f"need 1 <= min_horizon <= max_horizon, got {min_horizon} and {max_horizon}")
        if poisson_rate < 0:
            raise ValueError(f"poisson_rate must be >= 0, got {poisson_rate}")
        if not 0.0 <= final_goal_fraction <= 1.0:
            raise ValueError(f"final_goal_fraction must be in [0, 1], got {final_goal_fraction}")
        if not 0.0 <= hold_fraction <= 1.0:
            raise ValueError(f"hold_fraction must be in [0, 1], got {hold_fraction}")
        if curriculum_updates < 0:
            raise ValueError(f"curriculum_updates must be >= 0, got {curriculum_updates}")
        demos = dataset_split.demos
        self.task = dataset_split.task
        self.global_batch_size = batch_size
        self.batch_size = batch_size // world_size  # this rank's slice
        self.rank, self.world_size = rank, world_size
        self._slice = slice(rank * self.batch_size, (rank + 1) * self.batch_size)
        self.max_horizon = max_horizon
        self.image_size = image_size
        self.curriculum_updates = curriculum_updates
        self.poisson_rate = poisson_rate
        self.seed = seed
        self.min_horizon = min_horizon
        self.render_backend = render_backend
        self.final_goal_fraction = final_goal_fraction
        self.hold_fraction = hold_fraction

        self._lengths = _plain(demos["length"]).numpy().astype(np.int64)
        self._eligible = np.flatnonzero(self._lengths >= min_horizon)
        if self._eligible.size == 0:
            raise ValueError(
                f"{dataset_split!r}: no demo has at least min_horizon={min_horizon} transitions "
                f"(longest: {int(self._lengths.max(initial=0))})"
            )
        self._qpos = _plain(demos["qpos"])
        self._joint_state = _plain(demos["joint_state"])
        self._action = _plain(demos["action"])
        self._position = (torch.from_numpy(robot_position(get_task(self.task), self._qpos.numpy())).float()
                          if self.task in TASK_NAMES else None)  # the poking task's success is its object's
        self._layouts = demos["layouts"].apply(_plain)
        self._steps = np.arange(max_horizon)
        if prerender is None:
            prerender = task_spec(self.task).prerender_images
        self._frames = self._render_all() if prerender else None

    def _render_all(self, chunk: int = 512) -> torch.Tensor:
        """uint8 ``[N, L+1, 3, H, W]``: every stored state rendered (a progress bar on stderr)."""
        num, steps = self._qpos.shape[:2]
        flat = self._qpos.reshape(num * steps, -1)
        owner = torch.arange(num).repeat_interleave(steps)
        frames = torch.empty((num * steps, 3, self.image_size, self.image_size), dtype=torch.uint8)
        for start in tqdm(range(0, num * steps, chunk), desc=f"render {self.task} frames", unit="chunk",
                          leave=False, dynamic_ncols=True, mininterval=2.0):
            stop = min(start + chunk, num * steps)
            frames[start:stop] = render_task_scenes(self.task, self._layouts[owner[start:stop]], flat[start:stop],
                                                    image_size=self.image_size, backend=self.render_backend)
        return frames.reshape(num, steps, *frames.shape[1:])

    def sample_indices(self, update_index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Draw the batch's ``(demo_index, start_step, horizon, goal_step)``, each int64 [B],
        without rendering (this rank's slice of the global batch).

        Deterministic: a pure function of ``(seed, update_index, rank)`` and the stored lengths.
        """
        if update_index < 0:
            raise ValueError(f"update_index must be >= 0, got {update_index}")
        rng = np.random.default_rng([self.seed, update_index])
        size = self.global_batch_size
        demo_index = self._eligible[rng.integers(0, self._eligible.size, size=size)]
        length = self._lengths[demo_index]
        longest = np.minimum(self.max_horizon, length)
        if update_index < self.curriculum_updates:
            horizon = np.clip(1 + rng.poisson(self.poisson_rate, size=size), self.min_horizon, longest)
        else:
            horizon = rng.integers(self.min_horizon, longest + 1)
        start_step = rng.integers(0, length - horizon + 1)
        goal_step = start_step + horizon
        if self.final_goal_fraction > 0:
            final = rng.random(size) < self.final_goal_fraction
            final_start = rng.integers(0, length - self.min_horizon + 1)
            if self.hold_fraction > 0:
                # stored states run to the episode's end (the settled last state repeated)
                hold = rng.random(size) < self.hold_fraction
                final_start = np.where(hold, rng.integers(length, self._qpos.shape[1]), final_start)
            start_step = np.where(final, final_start, start_step)
            horizon = np.where(final, self.max_horizon, horizon)
            goal_step = np.where(final, length, goal_step)
        as_int = lambda a: a[self._slice].astype(np.int64)  # noqa: E731
        return as_int(demo_index), as_int(start_step), as_int(horizon), as_int(goal_step)

    def sample(self, update_index: int) -> TensorDict:
        """Return the batch for training step ``update_index`` (TensorDict [B]; keys in the class doc)."""
        demo_index, start_step, horizon, goal_step = (torch.from_numpy(a) for a in self.sample_indices(update_index))
        steps = start_step[:, None] + torch.from_numpy(self._steps)[None]  # [B, T]
        mask = torch.arange(self.max_horizon)[None] < horizon[:, None]  # [B, T]
        # zero past the horizon (padding) and past the demo's end (the expert holds still there)
        holding = steps >= torch.from_numpy(self._lengths)[demo_index][:, None]
        next_steps = (steps + 1).clamp_max_(self._joint_state.shape[1] - 1)  # the states those actions led to
        steps = steps.clamp_max_(self._action.shape[1] - 1)
        expert_action = self._action[demo_index[:, None], steps].masked_fill_((~mask | holding)[..., None], 0.0)

        both, both_steps = torch.cat([demo_index, demo_index]), torch.cat([start_step, goal_step])
        if self._frames is not None:
            images = self._frames[both, both_steps]
        else:
            images = render_task_scenes(self.task, self._layouts[both], self._qpos[both, both_steps],
                                        image_size=self.image_size, backend=self.render_backend)
        pixels, goal_pixels = images.split(self.batch_size)
        positions = {} if self._position is None else {"position": self._position[demo_index, start_step],
                                                       "goal_position": self._position[demo_index, goal_step]}
        return TensorDict(
            {
                **positions,
                "pixels": pixels,
                "goal_pixels": goal_pixels,
                "joint_state": self._joint_state[demo_index, start_step],
                "goal_joint_state": self._joint_state[demo_index, goal_step],
                "next_joint_state": self._joint_state[demo_index[:, None], next_steps],
                "expert_action": expert_action,
                "mask": mask,
                "horizon": horizon,
                "demo_index": demo_index,
                "start_step": start_step,
                "goal_step": goal_step,
            },
            batch_size=[self.batch_size],
        )

    def __repr__(self) -> str:
        return (
            f"DemoSampler(task={self.task!r}, num_demos={self._eligible.size}, batch_size={self.batch_size}, "
            f"max_horizon={self.max_horizon}, image_size={self.image_size}, "
            f"curriculum_updates={self.curriculum_updates}, poisson_rate={self.poisson_rate}, "
            f"final_goal_fraction={self.final_goal_fraction}, hold_fraction={self.hold_fraction}, seed={self.seed}"
            + (f", rank={self.rank} of {self.world_size}" if self.world_size > 1 else "")
            + ")"
        )
