"""Non-finite latents, losses or gradients: the update is skipped and counted; a streak stops the run."""
from __future__ import annotations

import math

import pytest
import torch
from tensordict import TensorDict

import upn_trl.train as train_module
from reliability_support import TINY, compose_train
from upn_trl.checkpoint import load_metadata, load_planner, load_progress, unfinished_training
from upn_trl.cli import EXIT_RUN_STOPPED, RunStoppedError, _reported
from upn_trl.data import DemoSampler
from upn_trl.train import train
from upn_trl.training import TrainingDivergedError, update_is_finite

NAN = float("nan")


@pytest.mark.parametrize(
    "losses, grad_norm, finite",
    [
        ({"loss_imitation": 0.3, "plan_loss_first": 2.0, "plan_loss_last": 1.0}, 0.7, True),
        ({"loss_imitation": NAN, "plan_loss_first": 2.0, "plan_loss_last": 1.0}, 0.7, False),
        ({"loss_imitation": 0.3, "plan_loss_first": math.inf, "plan_loss_last": 1.0}, 0.7, False),  # latent blew up
        ({"loss_imitation": 0.3, "plan_loss_first": 2.0, "plan_loss_last": 1.0}, NAN, False),  # one NaN gradient
        ({"loss_imitation": 0.3, "plan_loss_first": 2.0, "plan_loss_last": 1.0}, -math.inf, False),
    ],
)
def test_update_is_finite(losses, grad_norm, finite):
    out = TensorDict({k: torch.tensor(v) for k, v in losses.items()}, batch_size=[])
    assert update_is_finite(out, torch.tensor(grad_norm)) is finite


def test_clip_grad_norm_reports_one_nonfinite_gradient():
    """What the guard relies on: the total norm is non-finite if any single gradient is."""
    a, b = torch.nn.Parameter(torch.ones(3)), torch.nn.Parameter(torch.ones(2))
    a.grad, b.grad = torch.ones(3), torch.tensor([1.0, NAN])
    assert not torch.isfinite(torch.nn.utils.clip_grad_norm_([a, b], 1.0))


class _PoisonedSampler(DemoSampler):
    """Training batches whose joint_state is NaN at the chosen update indices (validation batches
    use indices 0 .. val_batches-1 and stay clean)."""

    poisoned: set[int] | range = set()

    def sample(self, update_index):
        batch = super().sample(update_index)
        if update_index in self.poisoned:
            batch["joint_state"] = torch.full_like(batch["joint_state"], NAN)
        return batch


def _run(tmp_path, data, monkeypatch, poisoned, *extra):
    monkeypatch.setattr(_PoisonedSampler, "poisoned", poisoned)
    # the training loop's sampler only (validation builds its own, from upn_trl.training.validation)
    monkeypatch.setattr(train_module, "demo_sampler", lambda split, **kwargs: _PoisonedSampler(split, **kwargs))
    cfg = compose_train(*TINY, f"out_dir={tmp_path / 'run'}", f"data.dir={data}", *extra)
    return cfg, tmp_path / "run" / "checkpoints"


def _csv(tmp_path, name):
    (path,) = (tmp_path / "run" / "logs").rglob(f"train/{name}.csv")
    return [tuple(float(x) for x in line.split(",")) for line in path.read_text().splitlines()]


def test_nan_batches_are_skipped_and_counted(tiny_data, tmp_path, monkeypatch):
    # log_every=2: the skips at odd updates are logged when they happen, the count at even ones
    cfg, ckpts = _run(tmp_path, tiny_data, monkeypatch, {1, 3}, "trainer.total_updates=4", "trainer.log_every=2")
    summary = train(cfg)
    assert summary["skipped_updates"] == 2
    assert _csv(tmp_path, "skipped_updates") == [(0, 0), (1, 1), (2, 1), (3, 2)]
    _, progress = load_metadata(ckpts / "latest")
    assert progress["update"] == 4 and progress["skipped_updates"] == 2
    # Skipped updates took no optimiser step: Adam counted 2 steps in 4 updates.
    planner, _ = load_planner(ckpts / "latest")
    optimizer = torch.optim.Adam(planner.model.parameters())
    load_progress(ckpts / "latest", planner, optimizer)
    assert {int(state["step"]) for state in optimizer.state.values()} == {2}
    assert all(torch.isfinite(p).all() for p in planner.model.parameters())


def test_persistent_nans_stop_the_run_and_keep_the_last_good_checkpoint(tiny_data, tmp_path, monkeypatch):
    # No weight average here: 'best' and 'latest' then both hold the trained weights, to compare.
    cfg, ckpts = _run(tmp_path, tiny_data, monkeypatch, range(2, 10**6), "trainer.max_skipped_updates=3",
                      "trainer.ema_decay=null")
    with pytest.raises(TrainingDivergedError) as info:
        train(cfg)
    message = str(info.value)
    assert "\n" not in message and "3 consecutive updates" in message and "max_skipped_updates=3" in message
    assert "training stopped at update 4" in message and f"{ckpts / 'latest'} (update 4)" in message
    # The validation after update 3 fell inside the streak (updates 2, 3, 4): the 'latest' it saved
    # holds the last good weights, those of update 2, as no step was taken since; 'best' is still
    # the update-2 one (the same weights score the same).
    _, progress = load_metadata(ckpts / "latest")
    assert progress["update"] == 4 and progress["skip_streak"] == 2 and progress["skipped_updates"] == 2
    assert progress["best_update"] == 2
    assert unfinished_training(ckpts / "best") == (4, cfg.trainer.total_updates)  # runners refuse it as half-trained
    latest, _ = load_planner(ckpts / "latest")
    best, _ = load_planner(ckpts / "best")
    for a, b in zip(latest.model.parameters(), best.model.parameters()):
        assert torch.equal(a, b) and torch.isfinite(a).all()
    assert [v for _, v in _csv(tmp_path, "skipped_updates")][-1] == 3


def test_stopped_run_exits_with_status_3_and_one_line(capsys):
    with pytest.raises(SystemExit) as info, _reported():
        raise TrainingDivergedError("training stopped at update 7: 3 consecutive updates had a non-finite loss")
    assert info.value.code == EXIT_RUN_STOPPED == 3
    assert issubclass(TrainingDivergedError, RunStoppedError)
    err = capsys.readouterr().err
    assert err == "error: training stopped at update 7: 3 consecutive updates had a non-finite loss\n"


def _files(root):
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_a_step_to_nonfinite_weights_stops_the_run_before_anything_is_saved(tiny_data, tmp_path):
    """The issue's ``trainer.lr=inf`` (the CLI now refuses it; a fork's own schedule need not): the
    step from a finite loss and gradient poisons every weight, the run stops there, and the
    checkpoints stay the finite ones of update 2."""
    base = [*TINY, f"out_dir={tmp_path / 'run'}", f"data.dir={tiny_data}", "trainer.ema_decay=null"]
    train(compose_train(*base, "trainer.total_updates=2"))
    ckpts = tmp_path / "run" / "checkpoints"
    before = _files(ckpts)
    with pytest.raises(TrainingDivergedError) as info:
        train(compose_train(*base, "trainer.total_updates=4", "trainer.lr=inf"))
    message = str(info.value)
    assert message.startswith("training stopped at update 2: the optimiser step (lr inf) made model.") and "\n" not in message
    assert f"non-finite from a finite loss and gradient; nothing was saved after it; the last good checkpoint is " \
           f"{ckpts / 'latest'} (update 2)" in message
    assert _files(ckpts) == before
    planner, _ = load_planner(ckpts / "latest")
    assert all(torch.isfinite(p).all() for p in planner.model.parameters())


def test_a_checkpoint_with_a_nonfinite_tensor_is_never_published(tmp_path):
    from upn_trl.checkpoint import NonFiniteCheckpointError, save_components
    layer = torch.nn.Linear(2, 2)
    save_components(tmp_path / "latest", {"model": layer})
    before = _files(tmp_path)
    with torch.no_grad():
        layer.bias[1] = math.inf
    with pytest.raises(NonFiniteCheckpointError, match=r"refusing to save .*latest: model\.bias is not finite"):
        save_components(tmp_path / "latest", {"model": layer})
    optimizer = torch.optim.Adam(torch.nn.Linear(2, 2).parameters())
    optimizer.state[0] = {"step": torch.tensor(1.0), "exp_avg": torch.zeros(2, 2), "exp_avg_sq": torch.full((2, 2), NAN)}
    with pytest.raises(NonFiniteCheckpointError, match=r"optimizer\.state\.0\.exp_avg_sq is not finite"):
        save_components(tmp_path / "latest", {"model": torch.nn.Linear(2, 2), "optimizer": optimizer})
    assert _files(tmp_path) == before


def test_train_rl_never_saves_diverged_weights(tmp_path):
    from rl_support import TINY_RL, compose_rl
    from upn_trl.train_rl import train_rl
    with pytest.raises(TrainingDivergedError, match=r"^PPO stopped at iteration 0: its updates made model\.actor.* "
                                                    r"non-finite \(ppo.lr=inf\); nothing was saved after it; no "
                                                    r"checkpoint was written before$"):
        train_rl(compose_rl(*TINY_RL, "ppo.lr=inf", f"out_dir={tmp_path / 'rl'}"))
    assert not (tmp_path / "rl" / "checkpoints" / "latest").exists()
    assert not list((tmp_path / "rl" / "logs").rglob("policy_std.csv"))


def test_a_diverged_ppo_run_leaves_no_collector_worker_running(tmp_path):
    """ppo.workers=2: the error ends the MultiSyncCollector's worker processes with the run, not
    when the collector is garbage-collected (the traceback held here keeps it alive, as a caller's
    error handler or a debugger would)."""
    import multiprocessing

    from rl_support import TINY_RL, compose_rl
    from upn_trl.train_rl import train_rl
    before = set(multiprocessing.active_children())
    with pytest.raises(TrainingDivergedError, match=r"^PPO stopped at iteration 0") as error:
        train_rl(compose_rl(*TINY_RL, "ppo.workers=2", "ppo.lr=inf", f"out_dir={tmp_path / 'rl'}"))
    assert error.tb is not None and set(multiprocessing.active_children()) - before == set()
