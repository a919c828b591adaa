"""A run's learning curves as a PNG beside its CSV logs.

TensorBoard and wandb draw a run's curves themselves; the CSV logger (the default) leaves numbers
only, so at the end of a run with it, :func:`save_curves` plots the scalars a reader looks at first
(the training and validation loss; PPO's success rate and return) into ``<out_dir>/curves.png``.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from torchrl.record.loggers import CSVLogger, Logger

from upn_trl.loggers import read_csv_scalar
from upn_trl.plots import save_figure  # first: it selects matplotlib's headless backend


def save_curves(logger: Logger, panels: Sequence[tuple[str, Sequence[str]]], path: str | Path, *,
                title: str, x_label: str, mark_step: int | None = None) -> Path | None:
    """Plot the CSV logger's scalars: one panel per ``(y label, scalar names)``, e.g.
    ``("imitation loss", ["train/loss_imitation", "val/loss_imitation"])``; ``mark_step`` (the kept
    checkpoint's) as a dashed line. Returns the PNG's path, or ``None`` for another logger or
    when none of the scalars was logged."""
    if not isinstance(logger, CSVLogger):
        return None
    import matplotlib.pyplot as plt

    scalars = Path(logger.experiment.log_dir) / "scalars"
    found = [(label, [(name, scalars / f"{name}.csv") for name in names if (scalars / f"{name}.csv").is_file()])
             for label, names in panels]
    found = [(label, files) for label, files in found if files]
    if not found:
        return None
    fig, axes = plt.subplots(1, len(found), figsize=(5.0 * len(found), 3.6), squeeze=False)
    for ax, (label, files) in zip(axes[0], found):
        for name, file in files:
            rows = read_csv_scalar(file)
            ax.plot([step for step, _ in rows], [value for _, value in rows], label=name, linewidth=1.2)
        if mark_step is not None and mark_step >= 0:
            ax.axvline(mark_step, color="grey", linestyle="--", linewidth=0.8, label=f"kept ({mark_step})")
        ax.set_xlabel(x_label)
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)
