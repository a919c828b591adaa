"""The pushing task distribution: Gymnasium Pusher-v5's, with a distractor.

A task is where the target object and the distractor start (world x, y in metres); the goal is
Pusher-v5's, fixed at :data:`GOAL_POSITION`. The object's start is Pusher-v5's: its slides
``(y, x)`` uniform in ``[-0.3, 0] x [-0.2, 0.2]`` around the goal, redrawn until it is more than
0.17 m from the goal. The distractor is drawn from the same region, at least
:data:`MIN_DISTRACTOR_GAP` from the object and :data:`MIN_DISTRACTOR_GOAL_GAP` from the goal, so
that neither the start nor the goal is blocked. Success: the object within 0.08 m of the goal (the
paper's, Appendix "Learning to Push from Poking Trajectories"); horizon 200 control steps of
0.05 s (the paper's; Pusher-v5 stops at 100).
"""
from __future__ import annotations

import dataclasses

import numpy as np
import torch
from tensordict import TensorDict

from upn_trl.envs.tasks import SPLITS

GOAL_POSITION = (0.45, -0.05)  #: metres: Pusher-v5's goal body (its slides stay at 0)
GOAL_HEIGHT = -0.323  #: metres: the goal body's height in Pusher-v5 (the object's centre: -0.275)
OBJECT_SLIDE_LOW = (-0.3, -0.2)  #: Pusher-v5's start range of the object's (y, x) slides
OBJECT_SLIDE_HIGH = (0.0, 0.2)
MIN_GOAL_GAP = 0.17  #: Pusher-v5's: the object starts farther than this from the goal
MIN_DISTRACTOR_GAP = 0.15  #: centre to centre: 5 cm between the two cylinders' sides
MIN_DISTRACTOR_GOAL_GAP = 0.12  #: the distractor leaves the goal free for the object
SUCCESS_DISTANCE = 0.08  #: metres (the paper's)
MAX_EPISODE_STEPS = 200  #: the paper's horizon for pushing
FRAME_SKIP = 5  #: Pusher-v5's physics steps per control step (0.05 s)
ARM_JOINTS = 7
JOINT_STATE_DIM = 2 * ARM_JOINTS  #: the arm's angles and velocities: Pusher-v5's first 14 observations
ACTION_DIM = ARM_JOINTS  #: torques, scaled: the env's action in [-1, 1] is Pusher-v5's in [-2, 2]


@dataclasses.dataclass(frozen=True)
class PushTaskSpec:
    """What :class:`~upn_trl.envs.goal_env.GoalTaskEnv` needs to know of the pushing task."""

    name: str = "push"
    joint_state_dim: int = JOINT_STATE_DIM
    action_dim: int = ACTION_DIM
    max_episode_steps: int = MAX_EPISODE_STEPS


PUSH_TASK = PushTaskSpec()
PUSH_TASK_NAMES = (PUSH_TASK.name,)


def _slide_position(rng: np.random.Generator) -> np.ndarray:
    """World x, y of a cylinder drawn as Pusher-v5 draws its object's slides."""
    slide_y, slide_x = rng.uniform(OBJECT_SLIDE_LOW, OBJECT_SLIDE_HIGH)
    return np.asarray(GOAL_POSITION) + (slide_x, slide_y)


def arm_joint_state(qpos, qvel):
    """The pusher's proprioceptive observation ``[..., 14]``: the arm's angles, then its velocities
    (Pusher-v5's first 14 observations; numpy arrays or torch tensors)."""
    cat = torch.cat if isinstance(qpos, torch.Tensor) else np.concatenate
    return cat([qpos[..., :ARM_JOINTS], qvel[..., :ARM_JOINTS]], -1)


def sample_push_layouts(split: str, num: int, seed: int, first: int = 0) -> TensorDict:
    """Pushing tasks ``first, ..., first + num - 1`` of ``split``: TensorDict ``[num]`` with
    ``object_start`` and ``distractor_start`` (float32 ``[2]``, world x, y in metres). Task ``i`` of
    a split is a pure function of ``(seed, split, i)``; the splits draw from disjoint streams."""
    if split not in SPLITS:
        raise ValueError(f"unknown split {split!r}; expected one of {SPLITS}")
    if num < 1 or first < 0:
        raise ValueError(f"need num >= 1 and first >= 0, got num={num}, first={first}")
    goal = np.asarray(GOAL_POSITION)
    objects, distractors = np.empty((num, 2)), np.empty((num, 2))
    for i in range(num):
        rng = np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(SPLITS.index(split), first + i)))
        while True:
            obj = _slide_position(rng)
            if np.linalg.norm(obj - goal) > MIN_GOAL_GAP:
                break
        while True:
            distractor = _slide_position(rng)
            if (np.linalg.norm(distractor - obj) > MIN_DISTRACTOR_GAP
                    and np.linalg.norm(distractor - goal) > MIN_DISTRACTOR_GOAL_GAP):
                break
        objects[i], distractors[i] = obj, distractor
    return TensorDict({"object_start": torch.from_numpy(objects).float(),
                       "distractor_start": torch.from_numpy(distractors).float()}, batch_size=[num])
