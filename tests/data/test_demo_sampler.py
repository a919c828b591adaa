"""DemoSampler: batch contract, agreement with the stored demos, determinism, curriculum."""
import numpy as np
import pytest
import torch

from upn_trl.data import DemoSampler
from upn_trl.envs import get_task, render_scenes

MAX_HORIZON = 12
IMAGE_SIZE = 48  # the envs' renderer refuses sizes below the encoder's minimum (44)


def _sampler(split, **overrides):
    kwargs = dict(batch_size=32, max_horizon=MAX_HORIZON, image_size=IMAGE_SIZE, curriculum_updates=10,
                  poisson_rate=2.0, seed=0)
    return DemoSampler(split, **{**kwargs, **overrides})


@pytest.mark.parametrize("update_index", [0, 50])  # curriculum phase, uniform phase
def test_batch_contract_and_agreement_with_stored_demos(point_dataset, update_index):
    split = point_dataset.split("train")
    spec = get_task(point_dataset.task)
    batch = _sampler(split).sample(update_index)
    B, T = 32, MAX_HORIZON
    assert batch.batch_size == torch.Size([B])
    expected = {
        "pixels": (torch.uint8, (B, 3, IMAGE_SIZE, IMAGE_SIZE)),
        "goal_pixels": (torch.uint8, (B, 3, IMAGE_SIZE, IMAGE_SIZE)),
        "joint_state": (torch.float32, (B, spec.nq + spec.nv)),
        "expert_action": (torch.float32, (B, T, spec.action_dim)),
        "mask": (torch.bool, (B, T)),
        "horizon": (torch.int64, (B,)),
    }
    for key, (dtype, shape) in expected.items():
        assert batch[key].dtype == dtype, key
        assert batch[key].shape == shape, key

    demos = split.demos
    index, start, horizon = batch["demo_index"], batch["start_step"], batch["horizon"]
    length = demos["length"][index]
    assert (horizon >= 1).all() and (horizon <= MAX_HORIZON).all()
    assert (start >= 0).all() and (start + horizon <= length).all()
    assert torch.equal(batch["mask"].sum(-1), horizon)
    assert (batch["expert_action"][~batch["mask"]] == 0).all()
    for b in range(B):
        i, t1, h = int(index[b]), int(start[b]), int(horizon[b])
        assert torch.equal(batch["expert_action"][b, :h], demos["action"][i, t1 : t1 + h])
        assert torch.equal(batch["mask"][b], torch.arange(T) < h)
        assert torch.equal(batch["joint_state"][b], demos["joint_state"][i, t1])
        # the states the expert's actions led to, the settled last one repeated past the stored end
        last = demos["joint_state"].shape[1] - 1
        following = [min(t1 + 1 + j, last) for j in range(T)]
        assert torch.equal(batch["next_joint_state"][b], demos["joint_state"][i, following])
        # the point robot's success point is its centre, at both frames
        torch.testing.assert_close(batch["position"][b], demos["qpos"][i, t1, :2].float())
        torch.testing.assert_close(batch["goal_position"][b], demos["qpos"][i, t1 + h, :2].float())
    layouts = demos["layouts"][index]
    assert torch.equal(batch["pixels"], render_scenes(split.task, layouts, demos["qpos"][index, start], image_size=IMAGE_SIZE))
    assert torch.equal(
        batch["goal_pixels"], render_scenes(split.task, layouts, demos["qpos"][index, start + horizon], image_size=IMAGE_SIZE)
    )


def test_deterministic_given_seed_and_update_index(point_dataset):
    split = point_dataset.split("train")
    first, second = _sampler(split), _sampler(split)
    assert (first.sample(7) == second.sample(7)).all()
    second.sample(3)  # history does not matter, only (seed, update_index)
    assert (first.sample(8) == second.sample(8)).all()
    assert not torch.equal(first.sample(7)["demo_index"], first.sample(8)["demo_index"])
    assert not torch.equal(first.sample(7)["start_step"], _sampler(split, seed=1).sample(7)["start_step"])


def test_curriculum_skews_horizons_short_then_uniform(point_dataset):
    split = point_dataset.split("train")
    sampler = _sampler(split, batch_size=2048, max_horizon=20, curriculum_updates=100, poisson_rate=1.0)
    early = np.concatenate([sampler.sample_indices(k)[2] for k in range(5)])
    late = np.concatenate([sampler.sample_indices(k)[2] for k in range(100, 105)])
    lengths = split.demos["length"].numpy()
    longest = np.minimum(20, lengths[lengths >= 1]).mean()
    assert early.mean() < 2.3  # 1 + Poisson(1) has mean 2 (less after clipping)
    assert late.mean() > early.mean() + 2
    assert late.mean() == pytest.approx((1 + longest) / 2, rel=0.1)  # uniform in [1, min(T, length)]
    assert late.max() == min(20, lengths.max())


def test_min_horizon_and_bad_arguments(point_dataset):
    split = point_dataset.split("train")
    horizon = _sampler(split, min_horizon=3).sample_indices(60)[2]
    assert horizon.min() >= 3
    with pytest.raises(ValueError, match="min_horizon"):
        _sampler(split, min_horizon=MAX_HORIZON + 1)
    with pytest.raises(ValueError, match="no demo has at least"):
        _sampler(split, max_horizon=10_000, min_horizon=10_000)
    with pytest.raises(ValueError, match="update_index"):
        _sampler(split).sample(-1)


def test_hold_samples_start_settled_at_the_goal(point_dataset):
    split = point_dataset.split("train")
    sampler = _sampler(split, batch_size=512, curriculum_updates=0, final_goal_fraction=1.0, hold_fraction=0.5)
    batch = sampler.sample(60)
    length = split.demos["length"][batch["demo_index"]]
    held = batch["start_step"] >= length
    assert 0.4 < held.float().mean() < 0.6
    stored_steps = split.demos["qpos"].shape[1]
    assert (batch["start_step"][held] < stored_steps).all()
    assert (batch["goal_step"] == length).all() and (batch["horizon"] == MAX_HORIZON).all()
    assert (batch["expert_action"][held] == 0).all()  # the expert holds still for the whole plan
    assert torch.equal(batch["pixels"][held], batch["goal_pixels"][held])  # settled at the goal
    assert (batch["expert_action"][~held].abs().sum((-1, -2)) > 0).any()
    with pytest.raises(ValueError, match="hold_fraction"):
        _sampler(split, hold_fraction=1.5)


@pytest.mark.parametrize("update_index", [0, 50])
def test_data_parallel_ranks_split_one_processs_batch(point_dataset, update_index):
    """Each rank's batch is its slice of the global batch, so the ranks together train on it."""
    split = point_dataset.split("train")
    settings = dict(final_goal_fraction=0.5, hold_fraction=0.3)
    whole = _sampler(split, **settings).sample(update_index)
    ranks = [_sampler(split, **settings, rank=rank, world_size=4).sample(update_index) for rank in range(4)]
    assert all(part.batch_size == torch.Size([8]) for part in ranks)
    together = torch.cat(ranks)
    for key in whole.keys():
        torch.testing.assert_close(together[key], whole[key], rtol=0, atol=0, msg=key)
    with pytest.raises(ValueError, match="split evenly over 3"):
        _sampler(split, world_size=3)
    with pytest.raises(ValueError, match="rank 2 of 2"):
        _sampler(split, rank=2, world_size=2)


def test_prerendered_frames_are_the_images_rendered_on_the_fly(tmp_path):
    """The poking task's sampler renders every stored state once (MuJoCo is slow); its batches
    are the ones rendering each sample would give."""
    from upn_trl.data import DemoDataset, DemoSampler, collect_demos

    path = collect_demos("poke", num_demos=3, num_val_demos=1, seed=0, out_dir=tmp_path / "poke", progress=False)
    split = DemoDataset.load(path).split("train")
    kwargs = dict(batch_size=4, max_horizon=6, image_size=48, curriculum_updates=1, poisson_rate=2.0, seed=0,
                  final_goal_fraction=0.5, hold_fraction=0.5)
    cached, direct = DemoSampler(split, **kwargs), DemoSampler(split, prerender=False, **kwargs)
    assert cached._frames is not None and direct._frames is None
    for update in (0, 5):
        a, b = cached.sample(update), direct.sample(update)
        assert torch.equal(a["pixels"], b["pixels"]) and torch.equal(a["goal_pixels"], b["goal_pixels"])
        assert torch.equal(a["expert_action"], b["expert_action"])


def test_a_reacher_batch_s_positions_are_its_end_effector_s(tmp_path):
    from upn_trl.data import DemoDataset, collect_demos
    from upn_trl.envs.geometry import arm_end_effector

    path = collect_demos(task="reacher3_fovg", num_demos=3, num_val_demos=1, seed=0, out_dir=tmp_path / "reacher",
                         chunk_size=3, progress=False)
    split = DemoDataset.load(path).split("train")
    batch = _sampler(split, batch_size=8).sample(0)
    qpos = split.demos["qpos"]
    for key, step in (("position", batch["start_step"]), ("goal_position", batch["goal_step"])):
        tip = arm_end_effector(qpos[batch["demo_index"], step].numpy(), get_task("reacher3_fovg").link_lengths)
        assert batch[key].dtype == torch.float32 and batch[key].shape == (8, 2)
        np.testing.assert_allclose(batch[key].numpy(), tip, atol=1e-6)
    # the tip, not the first hinge's (cos, sin): they differ wherever the arm is not straight along x
    assert not torch.allclose(batch["position"], batch["joint_state"][:, :2], atol=1e-3)
