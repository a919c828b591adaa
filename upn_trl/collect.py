"""``python -m upn_trl.collect``: collect a demonstration dataset (Hydra entry point).

Examples::

    python -m upn_trl.collect --config-name collect_point_fovg num_demos=1000 num_val_demos=100
    python -m upn_trl.collect --config-name collect_reacher3_vovg out_dir=/scratch/reacher_demos

Config fields (``configs/collect_*.yaml``): ``task``, ``num_demos``, ``num_val_demos``, ``seed``,
``out_dir`` (default ``data/${task}-n${num_demos}-s${seed}``, relative to the working directory),
``chunk_size``, ``workers``. Refuses to overwrite an existing ``out_dir``.
"""
from __future__ import annotations

import hydra
from omegaconf import DictConfig

from upn_trl.cli import entry_point
from upn_trl.config_checks import validate_collect_config
from upn_trl.data import DemoDataset, collect_demos


@entry_point("collect_point_fovg")
def main(cfg: DictConfig) -> None:
    validate_collect_config(cfg)
    path = collect_demos(
        task=cfg.task,
        num_demos=cfg.num_demos,
        num_val_demos=cfg.num_val_demos,
        seed=cfg.seed,
        out_dir=hydra.utils.to_absolute_path(cfg.out_dir),
        chunk_size=cfg.chunk_size,
        workers=cfg.workers,
    )
    manifest = DemoDataset.load(path).manifest
    counts = manifest["counts"]
    print(
        f"wrote {path}: task={manifest['task']} train={counts['train']} val={counts['val']} "
        f"expert_success_rate={manifest['expert_success_rate']['all']:.3f}"
    )


if __name__ == "__main__":
    main()
