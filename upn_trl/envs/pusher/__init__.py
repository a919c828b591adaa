"""The pushing and poking scene of the paper's "3D 7-DoF control from a non-orthographic view":
Gymnasium's Pusher arm, a target object and a distractor, a perspective camera
(:mod:`~upn_trl.envs.pusher.scene`); the pushing task (:mod:`~upn_trl.envs.pusher.tasks`), its
physics (:mod:`~upn_trl.envs.pusher.simulator`), MuJoCo rendering
(:mod:`~upn_trl.envs.pusher.render`), the TorchRL env (:mod:`~upn_trl.envs.pusher.env`) and the
scripted poker (:mod:`~upn_trl.envs.pusher.poke`) and the poking tasks it makes, the UPN's
imitation data (:mod:`~upn_trl.envs.pusher.poke_tasks`)."""
from upn_trl.envs.pusher.env import PokeEnv, PushEnv, goal_qpos
from upn_trl.envs.pusher.poke_tasks import (
    POKE_TASK_NAMES,
    get_poke_task,
    draw_pokes,
    replay_pokes,
    sample_poke_layouts,
)
from upn_trl.envs.pusher.tasks import PUSH_TASK_NAMES, arm_joint_state, sample_push_layouts

__all__ = ["PokeEnv", "PushEnv", "goal_qpos", "POKE_TASK_NAMES", "get_poke_task", "draw_pokes", "replay_pokes", "sample_poke_layouts", "PUSH_TASK_NAMES", "arm_joint_state", "sample_push_layouts"]
