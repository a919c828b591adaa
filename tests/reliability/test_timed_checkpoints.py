"""'latest' is also written on a clock between validations, and a run killed just after such a
save resumes from it and ends as an uninterrupted run does."""
from __future__ import annotations

import pytest
import torch

import upn_trl.train as train_module
from reliability_support import TINY, compose_train
from upn_trl.checkpoint import load_metadata, load_planner
from upn_trl.train import train

# Validation (and so the validation-driven save) only at the last update.
BASE = [*TINY, "trainer.total_updates=4", "trainer.val_every=100"]


class _Killed(BaseException):
    pass


def _record_latest_saves(monkeypatch, kill_after: int | None = None) -> list[int]:
    saved_at: list[int] = []
    real_save = train_module.save_checkpoint

    def recording_save(path, *args, progress, **kwargs):
        result = real_save(path, *args, progress=progress, **kwargs)
        if path.name == "latest":
            saved_at.append(progress["update"])
            if progress["update"] == kill_after:
                raise _Killed  # as a SIGKILL right after the save would
        return result

    monkeypatch.setattr(train_module, "save_checkpoint", recording_save)
    return saved_at


@pytest.mark.parametrize("ema", ["null", "0.9"])
def test_latest_is_saved_on_the_clock_and_resumes_exactly(ema, tiny_data, tmp_path, monkeypatch):
    base = [*BASE, f"data.dir={tiny_data}", f"trainer.ema_decay={ema}"]
    saved_at = _record_latest_saves(monkeypatch)
    train(compose_train(*base, f"out_dir={tmp_path / 'reference'}"))
    assert saved_at == [4]  # the default interval (minutes) never fires in a run of seconds

    saved_at = _record_latest_saves(monkeypatch, kill_after=2)
    victim = tmp_path / "victim"
    with pytest.raises(_Killed):
        train(compose_train(*base, f"out_dir={victim}", "trainer.checkpoint_every_s=1e-9"))
    assert saved_at == [1, 2]  # after every update: the interval is tiny
    assert load_metadata(victim / "checkpoints" / "latest")[1]["update"] == 2

    monkeypatch.undo()
    train(compose_train(*base, f"out_dir={victim}"))
    assert load_metadata(victim / "checkpoints" / "latest")[1] == \
        load_metadata(tmp_path / "reference" / "checkpoints" / "latest")[1]
    for name in ("latest", "best"):  # best holds the averaged weights when ema_decay is set
        a, _ = load_planner(tmp_path / "reference" / "checkpoints" / name)
        b, _ = load_planner(victim / "checkpoints" / name)
        for (key, x), y in zip(a.model.state_dict().items(), b.model.state_dict().values()):
            assert torch.equal(x, y), f"{name}: {key}"
    if ema != "null":  # and the average is not the trained weights
        trained, _ = load_planner(victim / "checkpoints" / "latest")
        kept, _ = load_planner(victim / "checkpoints" / "best")
        assert not torch.equal(trained.model.encoder.convs[0].weight, kept.model.encoder.convs[0].weight)
