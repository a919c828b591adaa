"""The batched simulator: shared compiled models give the physics of one model per task, partial
resets start the new tasks afresh, and an env without pixels is the same env minus its images."""
import mujoco
import numpy as np
import pytest
import torch
from tensordict import TensorDict
from torchrl.envs.utils import check_env_specs

from upn_trl.envs import make_env, sample_layouts
from upn_trl.envs.mjcf import build_model
from upn_trl.envs.simulator import TaskSimulator, physics_model
from upn_trl.envs.layouts import layout_arrays
from upn_trl.envs.tasks import get_task


def _one_model_per_task(task, layouts, actions):
    """The reference: each task compiled on its own, stepped with ``mj_step``."""
    spec = get_task(task)
    qpos = []
    for i in range(layouts.shape[0]):
        model = build_model(spec, layout_arrays(layouts, i))
        data = mujoco.MjData(model)
        data.qpos[:] = layouts["init_qpos"][i].numpy()
        mujoco.mj_forward(model, data)
        trajectory = []
        for action in actions[:, i]:
            data.ctrl[:] = action
            mujoco.mj_step(model, data, nstep=spec.frame_skip)
            trajectory.append(data.qpos.copy())
        qpos.append(np.stack(trajectory))
    return np.stack(qpos, 1)


@pytest.mark.parametrize("task", ["reacher3_hard_vg", "reacher3_vovg", "point_vovg"])
def test_shared_models_simulate_each_task_as_its_own_model(task):
    layouts = sample_layouts(task, "train", 6, seed=3)
    spec = get_task(task)
    # full-force random actions for 60 steps: the arms and the point run into walls and boxes
    actions = np.sign(np.random.default_rng(0).uniform(-1, 1, (60, 6, spec.action_dim)))
    sim = TaskSimulator(task, layouts)
    qpos = []
    for action in actions:
        sim.step(action)
        qpos.append(sim.qpos)
    np.testing.assert_array_equal(np.stack(qpos), _one_model_per_task(task, layouts, actions))


def test_tasks_with_the_same_obstacles_share_one_model():
    fixed = TaskSimulator("reacher3_hard_vg", sample_layouts("reacher3_hard_vg", "train", 4, seed=0))
    assert len({id(m) for m in fixed.models}) == 1
    assert len({id(d) for d in fixed.datas}) == 4
    varying = TaskSimulator("reacher3_vovg", sample_layouts("reacher3_vovg", "train", 4, seed=0))
    assert len({id(m) for m in varying.models}) == 4
    layout = layout_arrays(sample_layouts("reacher3_vovg", "train", 1, seed=0), 0)
    assert physics_model(get_task("reacher3_vovg"), layout) is varying.models[0]


def test_replace_starts_new_tasks_from_rest():
    task = "reacher3_hard_vg"
    old, new = sample_layouts(task, "train", 3, seed=0), sample_layouts(task, "train", 3, seed=1)
    sim = TaskSimulator(task, old)
    for _ in range(10):
        sim.step(np.ones((3, 3)))
    sim.replace([0, 2], new[torch.tensor([0, 2])])
    fresh = TaskSimulator(task, new)
    np.testing.assert_array_equal(sim.qvel[[0, 2]], 0.0)
    for _ in range(15):
        sim.step(-np.ones((3, 3)))
        fresh.step(-np.ones((3, 3)))
    np.testing.assert_array_equal(sim.qpos[[0, 2]], fresh.qpos[[0, 2]])


def test_partial_reset_gives_the_reset_tasks_fresh_trajectories():
    layouts = sample_layouts("reacher3_hard_vg", "test", 2, seed=0)
    env = make_env("reacher3_hard_vg", batch_size=(2,), layouts=layouts, image_size=48)
    td = env.reset()
    td["action"] = torch.ones(2, 3)
    for _ in range(5):
        td = env.step(td)["next"].update({"action": torch.ones(2, 3)})
    td = env.reset(TensorDict({"_reset": torch.tensor([[True], [False]])}, batch_size=[2]))
    fresh = make_env("reacher3_hard_vg", batch_size=(2,), layouts=layouts, image_size=48).reset()
    assert torch.equal(td["joint_state"][0], fresh["joint_state"][0])
    assert torch.equal(td["pixels"][0], fresh["pixels"][0])
    assert not torch.equal(td["joint_state"][1], fresh["joint_state"][1])


def test_env_without_pixels_is_the_same_env_without_images():
    kwargs = dict(batch_size=(3,), seed=5, image_size=48, split="train")
    with_pixels, without = make_env("reacher3_hard_vg", **kwargs), make_env("reacher3_hard_vg", pixels=False, **kwargs)
    assert "pixels" not in without.observation_spec.keys() and "goal_pixels" not in without.observation_spec.keys()
    torch.manual_seed(0)
    actions = torch.rand(20, 3, 3) * 2 - 1
    a, b = with_pixels.reset(), without.reset()
    for action in actions:
        a = with_pixels.step(a.set("action", action))["next"]
        b = without.step(b.set("action", action))["next"]
    assert set(a.keys()) - set(b.keys()) == {"pixels", "goal_pixels"}
    for key in b.keys():
        assert torch.equal(a[key], b[key]), key
    check_env_specs(without)
