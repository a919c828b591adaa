"""Nothing read from disk runs code: a dataset or checkpoint with an added pickled leaf, its
checksums regenerated (what a hostile file would do), is refused by name and its pickle never loaded."""
from __future__ import annotations

import json
import pickle
import shutil
from pathlib import Path

import pytest
from tensordict import TensorDict

from reliability_support import TINY, call_main
from upn_trl.checkpoint import CHECKSUMS_NAME, CheckpointCorruptError, load_policy
from upn_trl.checksums import write_manifest
from upn_trl.data import DatasetCorruptError, DemoDataset
from upn_trl.data.storage import MANIFEST_NAME, _data_files
from upn_trl.evaluate import main as evaluate_main
from upn_trl.train import main as train_main


class _Payload:
    """Unpickling this writes ``marker``: the proof that code ran."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return exec, (f"open({self.marker!r}, 'w').write('ran')",)


def add_pickled_leaf(folder: Path, marker: Path, key: str = "evil") -> None:
    """Adds the non-tensor leaf ``key`` to the memory-mapped TensorDict ``folder`` exactly as
    tensordict writes one (``meta.json`` entry, ``<key>/meta.json``, ``<key>/other.pickle``)."""
    meta = json.loads((folder / "meta.json").read_text())
    meta[key] = {"type": "NonTensorData"}
    (folder / "meta.json").write_text(json.dumps(meta))
    (folder / key).mkdir()
    (folder / key / "meta.json").write_text(json.dumps(
        {"_type": "<class 'tensordict.tensorclass.NonTensorData'>", "_is_non_tensor": True, "_metadata": None}))
    (folder / key / "other.pickle").write_bytes(pickle.dumps({"data": _Payload(marker)}))


@pytest.fixture(scope="module")
def hostile(tiny_data, trained_checkpoint, tmp_path_factory):
    """A copy of the tiny dataset and of a trained checkpoint, each with a pickled leaf and
    regenerated checksums; ``marker`` is the file the pickles would write."""
    root = tmp_path_factory.mktemp("hostile")
    marker = root / "code-ran"
    data = root / "data"
    shutil.copytree(tiny_data, data)
    add_pickled_leaf(data / "train", marker)
    manifest = json.loads((data / MANIFEST_NAME).read_text())
    manifest.pop("files")
    write_manifest(data, MANIFEST_NAME, _data_files(data), fields=manifest)
    ckpt = root / "best"
    shutil.copytree(trained_checkpoint, ckpt)
    (state,) = [p for p in ckpt.glob("components/*-model/state")]
    add_pickled_leaf(state, marker)
    write_manifest(ckpt, CHECKSUMS_NAME, [p.relative_to(ckpt) for p in ckpt.rglob("*")
                                          if p.is_file() and p.name != CHECKSUMS_NAME])
    return {"root": root, "marker": marker, "data": data, "ckpt": ckpt, "state": state}


@pytest.fixture(scope="module")
def trained_checkpoint(tiny_run):
    return tiny_run / "checkpoints" / "best"


def test_the_pickled_leaf_would_run_code(hostile, tmp_path):
    """The fixture's leaf is a real attack: tensordict, left to itself, runs it."""
    marker = tmp_path / "ran"
    folder = tmp_path / "td"
    shutil.copytree(hostile["data"] / "val", folder)
    add_pickled_leaf(folder, marker)
    with pytest.warns(Warning):
        TensorDict.load_memmap(folder)
    assert marker.read_text() == "ran"


def test_a_pickled_leaf_is_refused_by_name_in_process(hostile):
    with pytest.raises(DatasetCorruptError, match=r"train/meta.json: 'evil' is a 'NonTensorData' leaf, not a tensor"):
        DemoDataset.load(hostile["data"])
    with pytest.raises(CheckpointCorruptError, match=r"state/meta.json: 'evil' is a 'NonTensorData' leaf"):
        load_policy(hostile["ckpt"])
    assert not hostile["marker"].exists()


@pytest.mark.parametrize("cli", ["train", "evaluate"])
def test_a_pickled_leaf_is_refused_by_the_clis(cli, hostile, monkeypatch, capsys):
    """``train data.dir=...`` and ``evaluate checkpoint=...`` (run in this process, as ``python -m``
    runs them: a pickle that ran would leave the marker here too)."""
    root = hostile["root"]
    monkeypatch.chdir(root)
    if cli == "train":
        argv, where = (train_main, *TINY, f"data.dir={hostile['data']}", f"out_dir={root / 'out'}"), hostile["data"] / "train"
    else:
        argv, where = (evaluate_main, f"checkpoint={hostile['ckpt']}", "episodes=1", "baselines=false",
                       f"out_dir={root / 'eval'}"), hostile["state"]
    code, _, err = call_main(*argv, monkeypatch=monkeypatch, capsys=capsys)
    assert code == 2, err[-3000:]
    assert err.startswith(f"error: {where / 'meta.json'}: 'evil' is a 'NonTensorData' leaf") and err.count("\n") == 1, err
    assert not hostile["marker"].exists()
    assert not (root / "eval").exists() and not (root / "out" / "checkpoints").exists()


@pytest.mark.parametrize("change, message", [
    ("payload", r"components/\d{4}-model/state.pt: not part of the checkpoint format"),
    ("adapter", r"manifest.json: component 'model' is stored by 'torchrl.dump_load', which upn_trl never writes"),
    ("extra file", r"best/notes.txt: not part of the checkpoint format"),
    ("dtype", r"state/meta.json: 'tensor_00000000' has dtype 'torch.complex64', not a number's"),
])
def test_anything_but_the_checkpoint_format_is_refused(change, message, trained_checkpoint, tmp_path):
    """torchrl's other payloads (a pickled ``state.pt`` is read with ``weights_only``, but it is not
    this format either), other adapters, stray files and non-numeric tensors."""
    ckpt = tmp_path / "best"
    shutil.copytree(trained_checkpoint, ckpt)
    model = next(ckpt.glob("components/*-model"))
    if change == "payload":
        (model / "state.pt").write_bytes(b"not loaded")
    elif change == "adapter":
        manifest = json.loads((ckpt / "manifest.json").read_text())
        manifest["components"]["model"]["adapter"] = "torchrl.dump_load"
        (ckpt / "manifest.json").write_text(json.dumps(manifest))
    elif change == "extra file":
        (ckpt / "notes.txt").write_text("hello")
    else:
        meta = json.loads((model / "state" / "meta.json").read_text())
        meta["tensor_00000000"]["dtype"] = "torch.complex64"
        (model / "state" / "meta.json").write_text(json.dumps(meta))
    write_manifest(ckpt, CHECKSUMS_NAME, [p.relative_to(ckpt) for p in ckpt.rglob("*")
                                          if p.is_file() and p.name != CHECKSUMS_NAME])
    with pytest.raises(CheckpointCorruptError, match=message):
        load_policy(ckpt)
