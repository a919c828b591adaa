"""One door to every task env: :func:`make_env` builds the env of any task name, planar, ant,
push or poke, and :func:`sample_task_layouts` draws its tasks. The ant and the pusher have their
own registries (:mod:`upn_trl.envs.ant_tasks`, :mod:`upn_trl.envs.pusher`): a planar
``TaskSpec``'s robot, C-space and expert are planar ones, and they have none of them.

What the imitation pipeline (collection, the demo sampler, the model's sizes, MPC evaluation)
asks of a task also comes through here, for the planar tasks and the poking task alike
(:data:`IMITATION_TASK_NAMES`): :func:`task_spec`, :func:`task_joint_state`,
:func:`render_task_scenes`, :func:`demonstrations` and :func:`reference_rollouts`."""
from __future__ import annotations

import torch
from tensordict import TensorDict

from upn_trl.envs.ant_env import AntPointArenaEnv
from upn_trl.envs.ant_tasks import ANT_TASK_NAMES, get_ant_task
from upn_trl.envs.humanoid import HUMANOID_TASK_NAMES, HumanoidPointArenaEnv, get_humanoid_task
from upn_trl.envs.experts import expert_rollout, greedy_rollout
from upn_trl.envs.layouts import sample_layouts
from upn_trl.envs.planar_env import PlanarTaskEnv
from upn_trl.envs.pusher import (
    POKE_TASK_NAMES,
    PUSH_TASK_NAMES,
    PokeEnv,
    PushEnv,
    arm_joint_state,
    draw_pokes,
    get_poke_task,
    replay_pokes,
    sample_poke_layouts,
    sample_push_layouts,
)
from upn_trl.envs.pusher.render import render_push_scenes
from upn_trl.envs.render import render_scenes
from upn_trl.envs.simulator import joint_state
from upn_trl.envs.tasks import TASK_NAMES, TaskSpec, get_task

#: the tasks with demonstrations, which ``upn_trl.train`` imitates: the planar ones and the poking task
IMITATION_TASK_NAMES = TASK_NAMES + POKE_TASK_NAMES


def make_env(task: str, seed: int = 0, image_size: int = 84, batch_size=(1,), device="cpu", split: str = "test",
             renderer: str | None = None, max_episode_steps: int | None = None, layouts: TensorDict | None = None,
             backend: str | None = None, pixels: bool = True
             ) -> PlanarTaskEnv | AntPointArenaEnv | HumanoidPointArenaEnv | PushEnv:
    """Build the env of a task: a :class:`~upn_trl.envs.planar_env.PlanarTaskEnv`, an
    :class:`~upn_trl.envs.ant_env.AntPointArenaEnv` for an ant task
    (:data:`~upn_trl.envs.ant_tasks.ANT_TASK_NAMES`), a
    :class:`~upn_trl.envs.humanoid.HumanoidPointArenaEnv` for a humanoid task, or a :class:`~upn_trl.envs.pusher.PushEnv`
    (``"push"``); ``backend`` is an alias of ``renderer``, and ``None`` takes the env's own default
    (OpenCV for the top-down tasks, MuJoCo for the pusher's perspective camera).

    Examples:
        >>> from torchrl.envs.utils import check_env_specs
        >>> check_env_specs(make_env("reacher3_vovg", image_size=48, batch_size=(2,)))
    """
    if backend is not None:
        renderer = backend
    env_class = (AntPointArenaEnv if task in ANT_TASK_NAMES else HumanoidPointArenaEnv if task in HUMANOID_TASK_NAMES
                 else PushEnv if task in PUSH_TASK_NAMES
                 else PokeEnv if task in POKE_TASK_NAMES else PlanarTaskEnv)
    own_default = {} if renderer is None else {"renderer": renderer}
    return env_class(task, seed=seed, image_size=image_size, batch_size=batch_size, device=device,
                     split=split, max_episode_steps=max_episode_steps, layouts=layouts, pixels=pixels, **own_default)


def sample_task_layouts(task: str, split: str, num: int, seed: int) -> TensorDict:
    """``num`` tasks of ``task``'s ``split`` (:func:`~upn_trl.envs.layouts.sample_layouts`; an ant
    task draws from its point task's distribution with the ant's footprint, the pusher from
    :func:`~upn_trl.envs.pusher.sample_push_layouts`), for ``make_env(...,
    layouts=)``: the same seed gives the same tasks."""
    if task in PUSH_TASK_NAMES:
        return sample_push_layouts(split, num, seed)
    if task in POKE_TASK_NAMES:
        return sample_poke_layouts(split, num, seed, task=task)
    spec = (get_ant_task(task).layout_spec if task in ANT_TASK_NAMES
            else get_humanoid_task(task).layout_spec if task in HUMANOID_TASK_NAMES else task)
    return sample_layouts(spec, split, num, seed)


def task_spec(task: str | TaskSpec):
    """The spec of an imitation task: a planar ``TaskSpec``, or the poking task's ``PokeTaskSpec``
    (both say ``nq``, ``nv``, ``action_dim``, ``joint_state_dim``, ``pose_dim``,
    ``max_episode_steps``, ``robot``, ``prerender_images``, ``planner_edge_checks``)."""
    return get_poke_task(task) if task in POKE_TASK_NAMES else get_task(task)


def task_joint_state(task: str | TaskSpec, qpos, qvel):
    """The proprioceptive observation the policies read of states ``qpos``, ``qvel`` (numpy or torch)."""
    return arm_joint_state(qpos, qvel) if task in POKE_TASK_NAMES else joint_state(get_task(task), qpos, qvel)


def render_task_scenes(task: str | TaskSpec, layouts: TensorDict, qpos: torch.Tensor, image_size: int = 84,
                       backend: str = "opencv") -> torch.Tensor:
    """uint8 ``[N, 3, H, W]``: what the task's camera sees of the states ``qpos [N, nq]`` (the
    poking task's perspective camera is MuJoCo's whatever ``backend`` says: it has no other)."""
    if task in POKE_TASK_NAMES:
        return render_push_scenes(torch.as_tensor(qpos).numpy(), image_size)
    return render_scenes(task, layouts, qpos, image_size=image_size, backend=backend)


def demonstrations(task: str, split: str, num: int, seed: int, first: int, expert_seed: int) -> TensorDict:
    """Tasks ``first, ..., first + num - 1`` of ``split`` and their demonstrations
    (:func:`~upn_trl.envs.expert_rollout`'s format): the planar expert's (``expert_seed``), or the
    poking task's pokes (drawn with the tasks)."""
    if task in POKE_TASK_NAMES:
        return draw_pokes(split, num, seed, first, task)
    return expert_rollout(task, sample_layouts(task, split=split, num=num, seed=seed, first=first), seed=expert_seed)


def reference_rollouts(task: str, layouts: TensorDict, seed: int) -> dict[str, TensorDict]:
    """The reference controllers a task has on ``layouts``: ``expert`` and ``greedy`` for a planar
    task; the poke itself (``expert``) for the poking task, which has no straight-line baseline."""
    if task in POKE_TASK_NAMES:
        return {"expert": replay_pokes(layouts, task)}
    return {"expert": expert_rollout(task, layouts, seed=seed), "greedy": greedy_rollout(task, layouts, seed=seed)}
