"""The checksummed-folder protocol that checkpoints and datasets share (their own tests,
tests/reliability/test_checkpoint_integrity.py and tests/data/test_demo_storage.py, damage real ones)."""
from __future__ import annotations

import json

import pytest

from upn_trl.checksums import read_manifest, verify_files, write_manifest


class Corrupt(ValueError):
    pass


class Missing(FileNotFoundError):
    pass


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "x.bin").write_bytes(b"0123456789")
    (tmp_path / "y.json").write_text("{}")
    manifest = write_manifest(tmp_path, "manifest.json", ["a/x.bin", "y.json"], fields={"task": "t"})
    return tmp_path, manifest


def _verify(root, **kwargs):
    listed = read_manifest(root / "manifest.json", Corrupt)["files"]
    verify_files(root, root / "manifest.json", listed, corrupt_error=Corrupt, **kwargs)


def test_manifest_lists_sizes_and_digests_beside_the_owners_fields(folder):
    root, manifest = folder
    on_disk = json.loads((root / "manifest.json").read_text())
    assert on_disk == manifest and on_disk["task"] == "t"
    assert set(on_disk["files"]) == {"a/x.bin", "y.json"} and on_disk["files"]["a/x.bin"]["bytes"] == 10
    _verify(root, present=["a/x.bin", "y.json"])


@pytest.mark.parametrize("damage, error, words", [
    ("truncate", Corrupt, "9 bytes, manifest.json says 10"),
    ("flip", Corrupt, "sha256 differs"),
    ("delete", Missing, "missing (listed in"),
])
def test_damage_names_the_file_and_raises_the_owners_error(folder, damage, error, words):
    root, _ = folder
    target = root / "a" / "x.bin"
    if damage == "truncate":
        target.write_bytes(b"012345678")
    elif damage == "flip":
        target.write_bytes(b"0123456780")
    else:
        target.unlink()
    with pytest.raises(error) as info:
        _verify(root, missing_error=Missing)
    assert str(info.value).startswith(f"{target}: ") and words in str(info.value)


def test_sizes_only_skips_the_digest(folder):
    root, _ = folder
    (root / "a" / "x.bin").write_bytes(b"0123456780")
    _verify(root, check_sha256=False)


def test_unlisted_file_and_unreadable_manifest(folder):
    root, _ = folder
    with pytest.raises(Corrupt, match="stray.bin: file not listed in"):
        _verify(root, present=["a/x.bin", "y.json", "a/stray.bin"])
    (root / "manifest.json").write_text('{"files": {"a/x.bin": {"bytes": "ten"}}}')
    with pytest.raises(Corrupt, match="unreadable file table"):
        _verify(root)
    (root / "manifest.json").write_text("[1, 2")
    with pytest.raises(Corrupt, match="manifest.json: unreadable manifest"):
        _verify(root)
