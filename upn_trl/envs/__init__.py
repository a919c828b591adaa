"""MuJoCo tasks for UPN: the planar task distributions, renderers, TorchRL environments and
experts, the ant in the point robot's arena (:mod:`upn_trl.envs.ant_env`), and the 7-DoF pusher
seen from a perspective camera (:mod:`upn_trl.envs.pusher`).

Importing this package sets ``MUJOCO_GL=egl`` (headless OpenGL for MuJoCo's reference renderer)
unless ``MUJOCO_GL`` is already set: MuJoCo reads it once, when it is first imported.
"""
import os

os.environ.setdefault("MUJOCO_GL", "egl")

from upn_trl.envs.tasks import SPLITS, SUCCESS_DISTANCE, TASK_NAMES, TaskSpec, get_task  # noqa: E402
from upn_trl.envs.layouts import sample_layouts  # noqa: E402
from upn_trl.envs.render import render_scenes  # noqa: E402
from upn_trl.envs.ant_tasks import ANT_TASK_NAMES, get_ant_task  # noqa: E402
from upn_trl.envs.ant_env import AntPointArenaEnv  # noqa: E402
from upn_trl.envs.planar_env import PlanarTaskEnv  # noqa: E402
from upn_trl.envs.pusher import PUSH_TASK_NAMES, PushEnv  # noqa: E402
from upn_trl.envs.factory import make_env, sample_task_layouts  # noqa: E402
from upn_trl.envs.experts import expert_rollout, greedy_rollout  # noqa: E402

#: every name :func:`make_env` builds an env for: the planar tasks, then the ant's and the pusher's
ENV_NAMES = TASK_NAMES + ANT_TASK_NAMES + PUSH_TASK_NAMES

__all__ = [
    "SPLITS", "SUCCESS_DISTANCE", "TASK_NAMES", "TaskSpec", "get_task", "sample_layouts", "render_scenes",
    "PlanarTaskEnv", "make_env", "expert_rollout", "greedy_rollout",
    "ANT_TASK_NAMES", "get_ant_task", "AntPointArenaEnv", "PUSH_TASK_NAMES", "PushEnv", "ENV_NAMES", "sample_task_layouts",
]
