"""The pushing and poking scene of the paper's "3D 7-DoF control from a non-orthographic view":
Gymnasium's Pusher arm, a target object and a distractor, a perspective camera
(:mod:`~upn_trl.envs.pusher.scene`); the pushing task (:mod:`~upn_trl.envs.pusher.tasks`), its
physics (:mod:`~upn_trl.envs.pusher.simulator`), MuJoCo rendering
(:mod:`~upn_trl.envs.pusher.render`), the TorchRL env (:mod:`~upn_trl.envs.pusher.env`) and the
scripted poker that collects the UPN's data (:mod:`~upn_trl.envs.pusher.poke`)."""
from upn_trl.envs.pusher.env import PushEnv, goal_qpos
from upn_trl.envs.pusher.tasks import PUSH_TASK_NAMES, sample_push_layouts

__all__ = ["PushEnv", "goal_qpos", "PUSH_TASK_NAMES", "sample_push_layouts"]
