"""The results report: ``python -m upn_trl.report`` writes ``report/README.md`` and its PNG plots.

The report is a list of sections (``configs/report.yaml``), each built by a function named by its
``_target_`` from one experiment's ``results.json``. Each experiment module owns its section, beside
the code that produced the numbers:

* ``upn_trl.experiments.{data_efficiency,planning_steps,latent_map}.report_section``: the imitation
  experiments;
* ``upn_trl.experiments.transfer_probe.report_section``: a point encoder reading the ant;
* ``upn_trl.experiments.transfer_rl.report_section``: PPO on the ant, and on the pusher, over training seeds;
* ``upn_trl.experiments.push_probe.report_section``: the poke encoders' rewards along scripted pushes;
* ``upn_trl.experiments.rl_table_report.report_section``: the hard-reacher RL table;
* another results folder plugs in as one more entry of ``sections``, e.g. the RL experiments'
  ``+sections.rl={_target_: my_module.rl_section, results: outputs/rl/results.json}``: any callable
  ``(results: str, figures_dir: Path) -> Section``.

A section has a markdown body (tables in the layout of the paper's figures, the paper's reported
numbers beside ours where its text gives them, :data:`upn_trl.experiments.verdicts.PAPER`), its figures
(written into the report folder) and its :class:`~upn_trl.experiments.verdicts.Claim` s: the paper's claim, a verdict computed from our numbers and a
sentence with the numbers behind it; the report opens with all the claims in one table. A section
whose results file does not exist yet says how to produce it, and its claims read "not run".
The README and the plots are written atomically, with each section's summary as ``<name>.json``
beside them (``name``: the section's key in ``sections``) and every section as rendered in
``sections.json``. ``keep=[name, ...]`` takes those sections from the last build's ``sections.json``
(and their plots as they are) instead of rebuilding them: one experiment rerun on this machine
updates its section while the others, whose results live elsewhere, stay as they were; the report
names the kept sections.
"""
from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

from hydra.utils import instantiate
from omegaconf import DictConfig

from upn_trl.cli import entry_point
from upn_trl.config_checks import ConfigError, validate_report_config
from upn_trl.evaluate import write_json
from upn_trl.experiments.verdicts import Claim, Section, UnreadableResultsError, md_table

SECTIONS_FILE = "sections.json"
"""Every section of the last build as rendered (title, body, claims), for ``keep``."""


def render(sections: Mapping[str, Section], kept: Sequence[str] = ()) -> str:
    """The report's markdown: the claims table, then each section (``kept``: names of the sections
    copied from an earlier build, said in the opening line)."""
    claims = [c for s in sections.values() for c in s.claims]
    opening = ("Written by `python -m upn_trl.report` from the experiments' results "
               "(`configs/report.yaml` lists the sections). Verdicts are computed from the numbers below.")
    if kept:
        titles = ", ".join(f'"{sections[name].title}"' for name in kept)
        opening += f" Kept as an earlier build wrote them (`keep`): {titles}."
    lines = ["# Results", "", opening, "",
             md_table(["claim (paper)", "our runs", "evidence"], [[c.text, f"**{c.verdict}**", c.evidence] for c in claims])]
    for section in sections.values():
        lines += ["", f"## {section.title}", "", section.body]
    return "\n".join(lines) + "\n"


def write_report(sections: Mapping[str, Section], out_dir: str | Path, kept: Sequence[str] = ()) -> Path:
    """Writes ``README.md`` (atomically), each section's summary as ``<name>.json`` and every section
    as rendered into ``sections.json`` in ``out_dir``; a kept section's summary stays as it was."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    for name, section in sections.items():
        if section.summary is not None and name not in kept:
            write_json(section.summary, out_dir / f"{name}.json")
    write_json({name: {"title": s.title, "body": s.body, "claims": [vars(c) for c in s.claims]}
                for name, s in sections.items()}, out_dir / SECTIONS_FILE)
    path = out_dir / "README.md"
    tmp = path.with_name(".README.md.tmp")
    tmp.write_text(render(sections, kept))
    os.replace(tmp, path)
    return path


def previous_sections(out_dir: str | Path, names: Sequence[str]) -> dict[str, Section]:
    """Sections ``names`` as the last build into ``out_dir`` rendered them (``sections.json``).

    Raises:
        ConfigError: no such file, not a sections file, or a name it does not hold.
    """
    if not names:
        return {}
    path = Path(out_dir) / SECTIONS_FILE
    if not path.is_file():
        raise ConfigError(f"keep: {path} does not exist (no earlier build to keep sections from)")
    try:
        stored = json.loads(path.read_text())
        return {name: Section(title=str(stored[name]["title"]), body=str(stored[name]["body"]),
                              claims=[Claim(**claim) for claim in stored[name]["claims"]]) for name in names}
    except KeyError as error:
        raise ConfigError(f"keep: {path} holds no section {error}") from None
    except (TypeError, ValueError) as error:  # not JSON, or not the layout write_report writes
        raise ConfigError(f"keep: {path}: not a sections file ({type(error).__name__}: {error})") from None


def build_report(cfg: DictConfig) -> Path:
    """Builds every section of ``cfg.sections`` (in order) and writes the report to ``cfg.out_dir``;
    nothing is written if a section fails.

    Raises:
        ConfigError: a section's results file is unreadable or of the wrong shape (named, with the
            section's key).
    """
    out_dir = Path(cfg.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    kept = [str(name) for name in cfg.keep]
    previous = previous_sections(out_dir, kept)
    sections = {}
    for name, section_cfg in cfg.sections.items():
        if str(name) in previous:
            sections[str(name)] = previous[str(name)]
            continue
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
    return write_report(sections, out_dir, kept)


@entry_point("report")
def main(cfg: DictConfig) -> None:
    validate_report_config(cfg)
    path = build_report(cfg)
    print(path)


if __name__ == "__main__":
    main()
