"""Tiny datasets shared by the data tests (collected once per session with the real experts)."""
import pytest

from upn_trl.data import DemoDataset, collect_demos


@pytest.fixture(scope="session")
def tiny_collect_kwargs():
    """Arguments of the shared tiny dataset (point robot, 12 train + 4 val demos, chunks of 5)."""
    return dict(task="point_fovg", num_demos=12, num_val_demos=4, seed=3, chunk_size=5, progress=False)


@pytest.fixture(scope="session")
def point_dataset_path(tmp_path_factory, tiny_collect_kwargs):
    return collect_demos(out_dir=tmp_path_factory.mktemp("datasets") / "point", **tiny_collect_kwargs)


@pytest.fixture(scope="session")
def point_dataset(point_dataset_path):
    return DemoDataset.load(point_dataset_path)
