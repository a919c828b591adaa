"""One door to every task env: :func:`make_env` builds the env of any task name, planar, ant or
push, and :func:`sample_task_layouts` draws its tasks. The ant and the pusher have their own
registries (:mod:`upn_trl.envs.ant_tasks`, :mod:`upn_trl.envs.pusher.tasks`): a planar
``TaskSpec``'s robot, C-space and expert are planar ones, and they have none of them."""
from __future__ import annotations

from tensordict import TensorDict

from upn_trl.envs.ant_env import AntPointArenaEnv
from upn_trl.envs.ant_tasks import ANT_TASK_NAMES, get_ant_task
from upn_trl.envs.layouts import sample_layouts
from upn_trl.envs.planar_env import PlanarTaskEnv
from upn_trl.envs.pusher import PUSH_TASK_NAMES, PushEnv, sample_push_layouts


def make_env(task: str, seed: int = 0, image_size: int = 84, batch_size=(1,), device="cpu", split: str = "test",
             renderer: str | None = None, max_episode_steps: int | None = None, layouts: TensorDict | None = None,
             backend: str | None = None, pixels: bool = True) -> PlanarTaskEnv | AntPointArenaEnv | PushEnv:
    """Build the env of a task: a :class:`~upn_trl.envs.planar_env.PlanarTaskEnv`, an
    :class:`~upn_trl.envs.ant_env.AntPointArenaEnv` for an ant task
    (:data:`~upn_trl.envs.ant_tasks.ANT_TASK_NAMES`) or a :class:`~upn_trl.envs.pusher.PushEnv`
    (``"push"``); ``backend`` is an alias of ``renderer``, and ``None`` takes the env's own default
    (OpenCV for the top-down tasks, MuJoCo for the pusher's perspective camera).

    Examples:
        >>> from torchrl.envs.utils import check_env_specs
        >>> check_env_specs(make_env("reacher3_vovg", image_size=48, batch_size=(2,)))
    """
    if backend is not None:
        renderer = backend
    env_class = AntPointArenaEnv if task in ANT_TASK_NAMES else PushEnv if task in PUSH_TASK_NAMES else PlanarTaskEnv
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
    spec = get_ant_task(task).layout_spec if task in ANT_TASK_NAMES else task
    return sample_layouts(spec, split, num, seed)
