"""The results report: ``python -m upn_trl.report`` writes ``report/README.md`` and its PNG plots.

The report is a list of sections (``configs/report.yaml``), each built by a function named by its
``_target_`` from one experiment's ``results.json``. Each experiment module owns its section, beside
the code that produced the numbers:

* ``upn_trl.experiments.{data_efficiency,planning_steps,latent_map}.report_section``: the imitation
  experiments;
* ``upn_trl.experiments.rl_table.report_section``: the hard-reacher RL table;
* another results folder plugs in as one more entry of ``sections``, e.g. the RL experiments'
  ``+sections.rl={_target_: my_module.rl_section, results: outputs/rl/results.json}``: any callable
  ``(results: str, figures_dir: Path) -> Section``.

A section has a markdown body (tables in the layout of the paper's figures, the paper's reported
numbers beside ours where its text gives them, :data:`upn_trl.experiments.verdicts.PAPER`), its figures
(written into the report folder) and its :class:`~upn_trl.experiments.verdicts.Claim` s: the paper's claim, a verdict computed from our numbers and a
sentence with the numbers behind it; the report opens with all the claims in one table. A section
whose results file does not exist yet says how to produce it, and its claims read "not run".
The README and the plots are written atomically, with each section's summary as ``<name>.json``
beside them (``name``: the section's key in ``sections``).
"""
from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from hydra.utils import instantiate
from omegaconf import DictConfig

from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_report_config
from upn_trl.evaluate import write_json
from upn_trl.experiments.verdicts import Section, UnreadableResultsError, md_table


def render(sections: Mapping[str, Section]) -> str:
    """The report's markdown: the claims table, then each section."""
    claims = [c for s in sections.values() for c in s.claims]
    lines = ["# Results", "", "Written by `python -m upn_trl.report` from the experiments' results "
             "(`configs/report.yaml` lists the sections). Verdicts are computed from the numbers below.", "",
             md_table(["claim (paper)", "our runs", "evidence"], [[c.text, f"**{c.verdict}**", c.evidence] for c in claims])]
    for section in sections.values():
        lines += ["", f"## {section.title}", "", section.body]
    return "\n".join(lines) + "\n"


def write_report(sections: Mapping[str, Section], out_dir: str | Path) -> Path:
    """Writes ``README.md`` (atomically) and each section's summary as ``<name>.json`` into ``out_dir``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, section in sections.items():
        if section.summary is not None:
            write_json(section.summary, out_dir / f"{name}.json")
    path = out_dir / "README.md"
    tmp = path.with_name(".README.md.tmp")
    tmp.write_text(render(sections))
    os.replace(tmp, path)
    return path


def build_report(cfg: DictConfig) -> Path:
    """Builds every section of ``cfg.sections`` (in order) and writes the report to ``cfg.out_dir``;
    nothing is written if a section fails.

    Raises:
        ConfigError: a section's results file is unreadable or of the wrong shape (named, with the
            section's key).
    """
    out_dir = Path(cfg.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sections = {}
    for name, section_cfg in cfg.sections.items():
        build = instantiate(section_cfg, _partial_=True)  # called here, so its errors are not wrapped by Hydra
        try:
            sections[str(name)] = build(figures_dir=out_dir)
        except UnreadableResultsError as error:
            raise ConfigError(f"sections.{name}.results: {error}") from None
        except (KeyError, TypeError, ValueError, IndexError, AttributeError) as error:
            # JSON that parses but is not what the experiment writes (hand-edited, another
            # experiment's): named, not a traceback. A section without a results file cannot get here.
            if not Path(str(section_cfg.results)).is_file():
                raise
            raise ConfigError(f"sections.{name}.results: {section_cfg.results}: not the results this section reads "
                              f"({type(error).__name__}: {error}); rerun the experiment to rewrite it") from None
    return write_report(sections, out_dir)


@entry_point("report")
def main(cfg: DictConfig) -> None:
    validate_report_config(cfg)
    path = build_report(cfg)
    print(path)


if __name__ == "__main__":
    main()
