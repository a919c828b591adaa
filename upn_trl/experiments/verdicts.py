"""How the report judges a claim, shared by every experiment's report section: the paper's reported
numbers, a :class:`Claim` with a computed verdict, a :class:`Section`, the two-proportion
comparison and the markdown formatting. Each experiment module builds its own section
(``report_section``) from these; :mod:`upn_trl.report` assembles them."""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


#: Numbers the paper's text reports (figures without numbers are not transcribed). Success rates.
PAPER: dict[str, Any] = {
    "reacher3_vovg": {
        "expert": 0.7312,  # "expert performance is only 73.12%" (Experiments, "UPNs Learn Effective Imitation Policies")
        # "Planning more helps": 20000 demos, 38.1% with 40 planning steps, 64.44% with 160;
        # 40000 demos: 64.78% with 40 steps.
        "upn_plan_steps": {20000: {40: 0.381, 160: 0.6444}, 40000: {40: 0.6478}},
    },
}


@dataclass
class Claim:
    """A claim of the paper and what our runs say about it.

    Attributes:
        text: the claim, in the paper's words or close to them.
        verdict: ``supported``, ``partly supported``, ``not supported``, ``inconclusive`` or ``not run``.
        evidence: one sentence with the numbers the verdict was computed from.
    """

    text: str
    verdict: str
    evidence: str


@dataclass
class Section:
    """One part of the report: ``title``, markdown ``body``, its ``claims`` and ``summary`` (JSON)."""

    title: str
    body: str
    claims: list[Claim] = field(default_factory=list)
    summary: dict[str, Any] | None = None


def pct(value: float | None) -> str:
    return "—" if value is None else f"{100 * value:.1f}%"


def format_spread(entry: dict[str, Any]) -> str:
    """``mean`` or ``mean ± std (min–max, n seeds)`` of a success-rate spread."""
    if entry["n"] == 1:
        return pct(entry["mean"])
    return f"{pct(entry['mean'])} ± {100 * entry['std']:.1f} ({pct(entry['min'])}–{pct(entry['max'])}, {entry['n']} seeds)"


def md_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def verdict_of(hits: int, total: int) -> str:
    if total == 0:
        return "inconclusive"
    return "supported" if hits == total else "not supported" if hits == 0 else "partly supported"


def compare(a: float, b: float, trials_a: int | None, trials_b: int | None) -> int:
    """+1 if success rate ``a`` is above ``b`` by more than two standard errors of their difference
    (two proportions from ``trials_a`` and ``trials_b`` test episodes, pooled), -1 if below, 0 if
    the difference is within that noise. Without trial counts, a plain comparison.

    Examples:
        >>> compare(0.01, 0.0, 100, 100), compare(0.40, 0.20, 100, 100), compare(0.2, 0.4, None, None)
        (0, 1, -1)
    """
    if not trials_a or not trials_b:
        return (a > b) - (a < b)
    pooled = (a * trials_a + b * trials_b) / (trials_a + trials_b)
    noise = 2 * math.sqrt(max(pooled * (1 - pooled), 0.0) * (1 / trials_a + 1 / trials_b))
    return 0 if abs(a - b) <= noise else (1 if a > b else -1)


def tally(outcomes: list[int]) -> tuple[str, str]:
    """Verdict and counts for comparisons that should all come out +1 (the paper's claim)."""
    wins, losses, ties = outcomes.count(1), outcomes.count(-1), outcomes.count(0)
    if not outcomes or ties == len(outcomes):
        verdict = "inconclusive"
    elif wins == len(outcomes):
        verdict = "supported"
    elif wins:
        verdict = "partly supported"
    else:
        verdict = "not supported"
    return verdict, f"{wins} of {len(outcomes)} comparisons in favour, {losses} against, {ties} within the sampling noise"


class UnreadableResultsError(ValueError):
    """A section's results file exists but is not the JSON its experiment writes."""


def load_results(results: str | Path) -> dict[str, Any] | None:
    path = Path(results)
    if not path.exists():
        return None
    try:
        loaded = json.loads(path.read_text())
        if not isinstance(loaded, dict) or "summary" not in loaded:
            raise ValueError("no 'summary' entry")
        return loaded
    except (ValueError, UnicodeDecodeError, OSError) as error:  # OSError: a folder, no permission
        raise UnreadableResultsError(f"{path}: unreadable results ({error}); rerun the experiment to rewrite it") from None


def not_run(title: str, command: str, results: str | Path, claims: list[str]) -> Section:
    body = f"_Not run yet: no `{results}`. Produce it with `{command}`._"
    return Section(title, body, [Claim(text, "not run", f"no results at {results}") for text in claims])
