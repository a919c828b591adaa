"""A limbed task's dataset (``point_fovg_limbs``) stores each demo's appearance with its layout, loads
it back, and the sampler renders the demos with it: the same images as the freshly drawn tasks."""
import numpy as np
import torch

from upn_trl.data import DemoDataset, DemoSampler, collect_demos
from upn_trl.envs import render_scenes, sample_layouts
from upn_trl.envs.limbs import limb_bank


def test_limbed_dataset_stores_and_renders_the_appearances(tmp_path):
    path = collect_demos("point_fovg_limbs", num_demos=6, num_val_demos=2, seed=4, out_dir=tmp_path / "limbs",
                         chunk_size=4, progress=False)
    train = DemoDataset.load(path).split("train")
    stored = train.demos["layouts"]
    drawn = sample_layouts("point_fovg_limbs", "train", 6, seed=4)
    assert stored["robot_appearance"].dtype == torch.int64
    assert torch.equal(stored["robot_appearance"].contiguous(), drawn["robot_appearance"])
    assert (limb_bank().count[drawn["robot_appearance"].numpy()] > 0).any()

    batch = DemoSampler(train, batch_size=8, max_horizon=5, image_size=48, curriculum_updates=0, poisson_rate=2.0,
                        seed=0).sample(0)
    index, start = batch["demo_index"], batch["start_step"]
    qpos = train.demos["qpos"][index, start]
    layouts = stored[index].apply(lambda t: t.contiguous())  # goals relabelled where the expert failed
    expected = render_scenes("point_fovg_limbs", layouts, qpos, image_size=48)
    np.testing.assert_array_equal(batch["pixels"].numpy(), expected.numpy())
    # and the appearance is what they were drawn with: another one draws other images
    layouts["robot_appearance"] = (layouts["robot_appearance"] + 1) % len(limb_bank())
    assert not torch.equal(render_scenes("point_fovg_limbs", layouts, qpos, image_size=48), expected)
