"""MuJoCo tasks for UPN: the planar task distributions, renderers, TorchRL environments and
experts, the ant in the point robot's arena (:mod:`upn_trl.envs.ant_env`), the humanoid there seen
as the point robot (:mod:`upn_trl.envs.humanoid`), and the 7-DoF pusher seen from a perspective
camera (:mod:`upn_trl.envs.pusher`).

Importing :mod:`upn_trl` sets ``MUJOCO_GL=egl`` (headless OpenGL for MuJoCo's renderer) unless
``MUJOCO_GL`` is already set: MuJoCo reads it once, when it is first imported (torchrl's collectors
import it), so the package root sets it before anything else is imported.
"""
from upn_trl.envs.tasks import SPLITS, SUCCESS_DISTANCE, TASK_NAMES, TaskSpec, get_task
from upn_trl.envs.layouts import sample_layouts
from upn_trl.envs.render import render_scenes
from upn_trl.envs.ant_tasks import ANT_TASK_NAMES, get_ant_task
from upn_trl.envs.ant_env import AntPointArenaEnv
from upn_trl.envs.humanoid import HUMANOID_TASK_NAMES, HumanoidPointArenaEnv, get_humanoid_task
from upn_trl.envs.planar_env import PlanarTaskEnv
from upn_trl.envs.pusher import POKE_TASK_NAMES, PUSH_TASK_NAMES, PokeEnv, PushEnv
from upn_trl.envs.factory import (
    IMITATION_TASK_NAMES,
    demonstrations,
    make_env,
    reference_rollouts,
    render_task_scenes,
    sample_task_layouts,
    task_joint_state,
    task_spec,
)
from upn_trl.envs.experts import expert_rollout, greedy_rollout

#: every name :func:`make_env` builds an env for: the planar tasks, then the ant's, the humanoid's, the pusher's and the poking one
ENV_NAMES = TASK_NAMES + ANT_TASK_NAMES + HUMANOID_TASK_NAMES + PUSH_TASK_NAMES + POKE_TASK_NAMES

__all__ = [
    "SPLITS", "SUCCESS_DISTANCE", "TASK_NAMES", "TaskSpec", "get_task", "sample_layouts", "render_scenes",
    "PlanarTaskEnv", "make_env", "expert_rollout", "greedy_rollout",
    "ANT_TASK_NAMES", "get_ant_task", "AntPointArenaEnv", "HUMANOID_TASK_NAMES", "get_humanoid_task",
    "HumanoidPointArenaEnv", "PUSH_TASK_NAMES", "PushEnv", "ENV_NAMES",
    "sample_task_layouts", "POKE_TASK_NAMES", "PokeEnv", "IMITATION_TASK_NAMES", "demonstrations",
    "reference_rollouts", "render_task_scenes", "task_joint_state", "task_spec",
]
