"""Saving matplotlib figures as PNG atomically (headless: the Agg backend)."""
from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display here; set before pyplot is imported


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Writes ``fig`` to ``path`` (PNG) through a temporary file and a rename, then closes it."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    fig.tight_layout()
    fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    os.replace(tmp, path)
    return path
