"""Training checkpoints on ``torchrl.checkpoint``, published atomically and verified on load.

A checkpoint holds the model's weights (the UPN's, or a baseline's: RIL, AIL, VAE), the optimiser,
the global RNG states, the trainer's progress and the resolved config that built the model, so
:func:`load_policy` (:func:`load_planner` for a UPN) can rebuild the policy without the original
config and can refuse a checkpoint from another task or model, and :func:`load_encoder` can hand
out any checkpoint's image encoder as a frozen feature map.

Publishing. ``torchrl.checkpoint.Checkpoint.save`` stages a directory and renames it into place,
but replacing an existing checkpoint takes two renames (old one aside, new one in) with a moment
between them when the name is empty, and a process killed there loses both names. So
:func:`save_checkpoint` publishes in its own steps, each safe to be killed after:

1. torchrl writes the new checkpoint to the hidden sibling ``.<name>.new``;
2. ``checksums.json`` (size and sha256 of every file, :mod:`upn_trl.checksums`) is written into it,
   everything is fsynced;
3. ``<name>`` is renamed to ``.<name>.old`` and ``.<name>.new`` to ``<name>``;
4. ``.<name>.old`` is removed.

:func:`recover_checkpoint` (run by every save and by ``upn_trl.train`` on start) finishes an
interrupted publish: if ``<name>`` is missing it promotes the verified ``.new``, else the ``.old``;
leftovers are removed. The previous good checkpoint therefore exists under one of those names
until the new one is complete and verified.

Loading. Every load first checks each file against ``checksums.json``; a missing, truncated or
corrupt file raises :class:`CheckpointCorruptError` naming it, and nothing is loaded. Then the
folder must hold only what :func:`save_components` writes (:func:`check_format`): JSON components
and state dicts of numeric tensors, nothing that tensordict would unpickle; a file or leaf that is
not part of that format is refused by name before anything is read but JSON. The stored config and
progress must have the types the trainers write.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import torch
from omegaconf import OmegaConf
from torchrl.checkpoint import Checkpoint, GlobalRNGState

from upn_trl.builders import build_model, build_policy, model_name, trained_module
from upn_trl.checkpoint_format import (
    CHECKSUMS_NAME,
    CheckpointCorruptError,
    check_format,
    checked_policy_config,
    checked_progress,
    component_file,
)
from upn_trl.checksums import read_manifest, verify_files, write_manifest
from upn_trl.finite import first_nonfinite, named_tensors, state_of
from upn_trl.io import ensure_free_space, fsync
from upn_trl.modules import FrozenImageEncoder
from upn_trl.modules.planners import Planner


class CheckpointMismatchError(ValueError):
    """A checkpoint was made for another task or model config than the one asked for."""


class NonFiniteCheckpointError(ValueError):
    """A checkpoint would hold a NaN or an infinity (diverged weights): it is not published."""


def training_command(path: str | Path) -> str | None:
    """The ``upn_trl.train`` command that writes the checkpoint ``path``, where ``path`` is a train
    config's ``out_dir`` (``outputs/<name>-s<seed>``) plus ``checkpoints/<best|latest>``: the config
    named ``<name>``, or a baseline's ``<model>_<rest>`` trained from ``upn_<rest>`` (``ril_reacher_vovg``:
    ``--config-name upn_reacher_vovg model=ril name=ril_reacher_vovg``). None for any other path.

    Examples:
        >>> training_command("outputs/upn_poke-s0/checkpoints/best")
        'python -m upn_trl.train --config-name upn_poke'
        >>> training_command("outputs/vae_reacher_vovg-s1/checkpoints/best")
        'python -m upn_trl.train --config-name upn_reacher_vovg model=vae name=vae_reacher_vovg seed=1'
    """
    from upn_trl.config_path import CONFIG_DIR  # not at the top: config_path imports the config checks, which import this

    path = Path(path)
    run, _, seed = path.parent.parent.name.rpartition("-s")
    if path.parent.name != "checkpoints" or path.name not in ("best", "latest") or not seed.isdigit():
        return None
    seed_override = f" seed={seed}" if seed != "0" else ""
    if (CONFIG_DIR / f"{run}.yaml").is_file():
        return f"python -m upn_trl.train --config-name {run}{seed_override}"
    model, _, rest = run.partition("_")
    if (CONFIG_DIR / "model" / f"{model}.yaml").is_file() and (CONFIG_DIR / f"upn_{rest}.yaml").is_file():
        return f"python -m upn_trl.train --config-name upn_{rest} model={model} name={run}{seed_override}"
    return None


def _sibling(path: Path, kind: str) -> Path:
    return path.with_name(f".{path.name}.{kind}")


def _files(root: Path) -> list[Path]:
    return sorted(p.relative_to(root) for p in root.rglob("*") if p.is_file() and p.name != CHECKSUMS_NAME)


def _fsync_tree(root: Path) -> None:
    """fsync every file and folder below ``root`` (a power cut after the rename then cannot leave
    zero-filled pages behind the recorded checksums)."""
    for path in [*root.rglob("*"), root]:
        fsync(path)


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    elif path.exists() or path.is_symlink():
        path.unlink()


def _write_checksums(root: Path) -> None:
    write_manifest(root, CHECKSUMS_NAME, _files(root))


def verify_checkpoint(path: str | Path) -> Path:
    """Checks every file of the checkpoint at ``path`` against its ``checksums.json``.

    Raises:
        FileNotFoundError: no checkpoint (no ``manifest.json``) at ``path``.
        CheckpointCorruptError: ``checksums.json`` is missing or unreadable, or a listed file is
            missing, has another size (truncated) or another sha256 (corrupt); the message names
            the file.
    """
    path = Path(path)
    if not (path / "manifest.json").is_file():
        hint = ""
        if _sibling(path, "old").exists() or _sibling(path, "new").exists():
            hint = f"; an interrupted save left {_sibling(path, 'old').name}: run upn_trl.train again with the same out_dir to restore it"
        elif (command := training_command(path)) is not None:
            hint = f"; {command} writes it"
        raise FileNotFoundError(f"checkpoint not found: {path} (expected a checkpoint directory with manifest.json){hint}")
    sums_path = path / CHECKSUMS_NAME
    if not sums_path.is_file():
        raise CheckpointCorruptError(
            f"{sums_path}: missing; {path} was not completely written by upn_trl.checkpoint.save_checkpoint, "
            f"refusing to load it unverified"
        )
    listed = read_manifest(sums_path, CheckpointCorruptError).get("files")
    verify_files(path, sums_path, listed, corrupt_error=CheckpointCorruptError, present=_files(path))
    check_format(path)
    return path


def recover_checkpoint(path: str | Path) -> Path | None:
    """Finishes a publish of ``path`` that a crash interrupted (see the module docstring) and
    removes the leftovers of interrupted saves. Returns ``path`` if a checkpoint is there now."""
    path = Path(path).absolute()
    new, old = _sibling(path, "new"), _sibling(path, "old")
    if not path.exists():
        for candidate in (new, old):
            if not candidate.exists():
                continue
            try:
                verify_checkpoint(candidate)
            except (FileNotFoundError, CheckpointCorruptError):
                continue
            os.replace(candidate, path)
            break
    # torchrl's own staging and backup folders for the ``.new`` write: ``..<name>.new.stage-<uuid>``
    for leftover in (new, old, *path.parent.glob(f".{new.name}.stage-*"), *path.parent.glob(f".{new.name}.backup-*")):
        _remove(leftover)
    return path if path.exists() else None


def save_checkpoint(
    path: str | Path,
    policy: torch.nn.Module,
    config: dict[str, Any],
    *,
    optimizer: torch.optim.Optimizer | None = None,
    progress: dict[str, Any] | None = None,
    averaged_model: torch.nn.Module | None = None,
) -> Path:
    """Writes a checkpoint directory and publishes it atomically (the previous one at ``path``
    stays until the new one is complete and checksummed; see the module docstring). ``policy`` is
    what :func:`~upn_trl.builders.build_policy` built (a planner's weights are its ``model``'s).
    ``config`` must hold ``task``, ``image_size``, ``model`` and ``planner`` (None for a model
    without a planner). With an ``optimizer`` the checkpoint also holds it and the global RNG
    states (for resuming), and ``averaged_model`` (the trainer's moving average of the trained
    module's weights) when there is one."""
    path = Path(path).absolute()
    components: dict[str, Any] = {"model": trained_module(policy), "config": config, "progress": progress or {}}
    if optimizer is not None:
        components["optimizer"] = optimizer
        components["rng"] = GlobalRNGState()
    if averaged_model is not None:
        components["averaged_model"] = averaged_model
    return save_components(path, components, metadata={"task": config["task"]})


def _load_config_verified(path: Path) -> dict[str, Any]:
    return checked_policy_config(path, Checkpoint(config={}).load(path, components=["config"]).values["config"])


def load_config(path: str | Path) -> dict[str, Any]:
    """The config a checkpoint was trained with (after verifying the checkpoint's files)."""
    return _load_config_verified(verify_checkpoint(path))


def load_metadata(path: str | Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(config, progress)`` of a checkpoint (after verifying its files), restoring nothing."""
    path = verify_checkpoint(path)
    values = Checkpoint(config={}, progress={}).load(path, components=["config", "progress"]).values
    return checked_policy_config(path, values["config"]), checked_progress(path, values["progress"])


def unfinished_training(path: str | Path) -> tuple[int, int] | None:
    """``(update, total_updates)`` of the training run that saved the checkpoint at ``path`` where it
    stopped short (``upn_trl.train`` saves ``<run>/checkpoints/best`` beside ``latest``, whose
    progress says how far the run got); None where it finished, or where ``path`` is not in such a
    run, or its ``latest`` predates the record of ``total_updates``."""
    latest = Path(path).parent / "latest"
    if Path(path).parent.name != "checkpoints" or not (latest / "manifest.json").is_file():
        return None
    progress = load_metadata(latest)[1]
    update, total = int(progress["update"]), progress.get("total_updates")
    return (update, int(total)) if total is not None and update < total else None


def load_progress(path: str | Path, policy: torch.nn.Module, optimizer: torch.optim.Optimizer,
                  averaged_model: torch.nn.Module | None = None) -> dict[str, Any]:
    """Restores weights, optimiser, RNG states (and the averaged weights, if given) in place, for
    resuming, and returns the progress.

    The RNG states are restored too, so call this last before the training loop."""
    path = verify_checkpoint(path)
    components: dict[str, Any] = {"model": trained_module(policy), "optimizer": optimizer, "rng": GlobalRNGState(),
                                  "progress": {}}
    if averaged_model is not None:
        components["averaged_model"] = averaged_model
    result = Checkpoint(**components).load(path, components=list(components))
    return checked_progress(path, result.values["progress"])


def _load_weights(path: Path, module: torch.nn.Module) -> None:
    result = Checkpoint(model=module).load(path, components=["model"], strict="error")
    if result.incompatible:
        raise CheckpointMismatchError(f"checkpoint {path} does not match its model config: {result.incompatible}")


def _verified_config(path: str | Path, task: str | None) -> tuple[Path, dict[str, Any]]:
    path = verify_checkpoint(path)
    config = _load_config_verified(path)
    if task is not None and task != config["task"]:
        raise CheckpointMismatchError(
            f"checkpoint {path} was trained on task {config['task']!r}, not {task!r}"
        )
    return path, config


def load_policy(path: str | Path, *, task: str | None = None, **planner_overrides) -> tuple[torch.nn.Module, dict]:
    """Rebuilds whichever policy a checkpoint holds and loads its weights, in eval mode: the GDP
    planner of a UPN, the RIL or AIL policy, or (no policy) the VAE.

    Args:
        path: checkpoint directory.
        task: if given, the task the caller will run the policy on; a checkpoint trained on another
            task (other action or joint-state sizes, other images) raises
            :class:`CheckpointMismatchError`.
        planner_overrides: replace planner arguments (``optim_steps=160``, ``impl="fast"`` ...);
            only for a checkpoint with a planner.

    Returns:
        ``(policy, config)``; ``model_name(config["model"])`` says which model it is.

    Raises:
        FileNotFoundError: no checkpoint at ``path``.
        CheckpointCorruptError: a file of the checkpoint is missing, truncated or corrupt.
        CheckpointMismatchError: another task, weights that do not fit the stored config, or
            planner overrides for a model without a planner.
    """
    path, config = _verified_config(path, task)
    model_cfg = OmegaConf.create(config["model"])
    planner_cfg = OmegaConf.create(config["planner"]) if config.get("planner") is not None else None
    if planner_overrides and planner_cfg is None:
        raise CheckpointMismatchError(
            f"checkpoint {path} holds a {model_name(model_cfg)} model, which has no planner: "
            f"{', '.join(sorted(planner_overrides))} does not apply"
        )
    policy = build_policy(model_cfg, planner_cfg, task=config["task"], image_size=config["image_size"],
                          **planner_overrides)
    _load_weights(path, trained_module(policy))
    policy.eval()
    return policy, config


def load_planner(path: str | Path, *, task: str | None = None, **planner_overrides) -> tuple[Planner, dict]:
    """Rebuilds the planner a UPN checkpoint was trained with and loads its weights
    (:func:`load_policy`, for a checkpoint that must hold a planner).

    Args:
        path: checkpoint directory.
        task: if given, the task the caller will run the planner on; a checkpoint trained on another
            task (other action or joint-state sizes, other images) raises
            :class:`CheckpointMismatchError`.
        planner_overrides: replace planner arguments (``optim_steps=160``, ``impl="fast"`` ...).

    Returns:
        ``(planner, config)``.

    Raises:
        FileNotFoundError: no checkpoint at ``path``.
        CheckpointCorruptError: a file of the checkpoint is missing, truncated or corrupt.
        CheckpointMismatchError: another task, weights that do not fit the stored config, or a
            checkpoint of a model without a planner (RIL, AIL, VAE).
    """
    path, config = _verified_config(path, task)
    if config.get("planner") is None:
        raise CheckpointMismatchError(
            f"checkpoint {path} holds a {model_name(config['model'])} model, which has no planner (use load_policy)"
        )
    return load_policy(path, **planner_overrides)


#: what :func:`load_encoder` can read out of a checkpoint's image encoder
READOUTS = ("latent", "pose")


def load_encoder(path: str | Path, *, readout: str = "latent") -> FrozenImageEncoder:
    """The image encoder of any checkpoint (UPN, RIL, AIL, VAE) as a frozen feature map.

    The returned module is in eval mode and stays there, no parameter requires grad, and it maps
    uint8 pixels ``[..., 3, H, W]`` (``H = W = .image_size``) to float features
    ``[..., .feature_dim]``:

    * UPN: ``f_phi(o)``, the latent the planner compares with the goal latent ``x_g = f_phi(o_g)``
      (before the embodiment projection, which also needs the joint state);
    * RIL, AIL: their copy of the same conv encoder, applied to one image;
    * VAE: the posterior mean ``μ(o)``.

    ``readout="pose"`` appends the model's linear pose read-out (``model.pose_decoder: true``, the
    reacher's recipe) and maps pixels to the robot's pose as the encoder reads it, ``[..., pose_dim]``:
    not the paper's latent, but a feature whose distance is smooth in joint space everywhere.

    Raises:
        FileNotFoundError, CheckpointCorruptError, CheckpointMismatchError: as :func:`load_policy`;
            also ``readout="pose"`` on a model without a pose read-out.
        ValueError: an unknown ``readout``.

    Examples:
        >>> encoder = load_encoder("outputs/upn_point-s0/checkpoints/best")     # doctest: +SKIP
        >>> encoder(env.reset()["goal_pixels"]).shape                          # doctest: +SKIP
        torch.Size([1, 128])
    """
    if readout not in READOUTS:
        raise ValueError(f"unknown readout {readout!r}; known: {', '.join(READOUTS)}")
    path, config = _verified_config(path, None)
    model = build_model(OmegaConf.create(config["model"]), task=config["task"], image_size=config["image_size"])
    _load_weights(path, model)
    encoder = model.image_encoder()
    if readout == "pose":
        pose_decoder = getattr(model, "pose_decoder", None)
        if pose_decoder is None:
            raise CheckpointMismatchError(
                f"checkpoint {path} holds a {model_name(config['model'])} model without a pose read-out "
                f"(model.pose_decoder: false); readout='pose' needs one")
        encoder = torch.nn.Sequential(encoder, pose_decoder)
    with torch.no_grad():
        probe = torch.zeros(1, 3, config["image_size"], config["image_size"], dtype=torch.uint8)
        feature_dim = encoder.eval()(probe).shape[-1]
    return FrozenImageEncoder(encoder, image_size=config["image_size"], feature_dim=feature_dim)


def save_components(path: str | Path, components: dict[str, Any], *, metadata: dict[str, Any] | None = None) -> Path:
    """Publishes any ``torchrl.checkpoint.Checkpoint`` components (modules, optimisers,
    ``GlobalRNGState()``, plain dicts) at ``path`` with :func:`save_checkpoint`'s steps: written to
    ``.<name>.new``, checksummed, fsynced, then renamed into place, the previous checkpoint kept as
    ``.<name>.old`` until then. :func:`save_checkpoint` (a planner's) and ``upn_trl.train_rl`` (an
    agent's) publish through this; :func:`verify_checkpoint`, :func:`recover_checkpoint` and
    :func:`load_components` read them.

    Refused before anything is written: a component with a non-finite tensor
    (:class:`NonFiniteCheckpointError`), or a file system without room for the tensors
    (``OSError`` ``ENOSPC`` naming the folder: torchrl writes them through memory maps, which on a
    full disk would die with ``SIGBUS``)."""
    path = Path(path).absolute()
    states = {name: state_of(value) for name, value in components.items() if not isinstance(value, GlobalRNGState)}
    poisoned = first_nonfinite(states)
    if poisoned is not None:
        raise NonFiniteCheckpointError(f"refusing to save {path}: {poisoned} is not finite (diverged); "
                                       f"the checkpoint there, if any, is kept")
    recover_checkpoint(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ensure_free_space(path.parent, sum(t.nbytes for _, t in named_tensors(states, floating_only=False)))
    new, old = _sibling(path, "new"), _sibling(path, "old")
    Checkpoint(**components).save(new, metadata=metadata or {})
    _write_checksums(new)
    _fsync_tree(new)
    if path.exists():
        os.replace(path, old)
    os.replace(new, path)
    fsync(path.parent)
    _remove(old)
    return path


def load_components(path: str | Path, components: dict[str, Any], *, names: list[str] | None = None) -> dict[str, Any]:
    """Verifies the checkpoint at ``path`` (:func:`verify_checkpoint`) and restores ``components``
    (all, or the ``names`` given) in place; returns the loaded values by name (plain dicts are
    returned, modules / optimisers / RNG states are restored).

    Raises:
        FileNotFoundError, CheckpointCorruptError: see :func:`verify_checkpoint`.
        CheckpointMismatchError: module weights that do not fit the modules given.
    """
    path = verify_checkpoint(path)
    result = Checkpoint(**components).load(path, components=names, strict="error")
    if result.incompatible:
        raise CheckpointMismatchError(f"checkpoint {path} does not match the modules it is loaded into: {result.incompatible}")
    if "progress" in result.values:
        checked_progress(path, result.values["progress"])
    if "config" in result.values and not isinstance(result.values["config"], dict):
        raise CheckpointCorruptError(f"{component_file(path, 'config')}: a JSON {type(result.values['config']).__name__}, "
                                     f"expected the run's config (an object)")
    return result.values
