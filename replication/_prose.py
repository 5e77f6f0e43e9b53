"""The hand-written prose of REPORT.md and docs/ around the tables made from the stored runs:
``render`` fills the placeholders of ``replication/templates/*.md``, which only
``replication/claims.py`` renders (a helper of the scripts, not of the library; a file whose name
starts with ``_`` is not a script).

The prose states no result of its own: what the runs give is in a table
(``replication/_tables.py``), and a sentence says what the table shows. A placeholder is
``{{name}}``, without arguments, and is one of two kinds:

- a **fact**, inline: one of the few numbers of the grid a sentence needs (``FACTS``);
- a **table**, alone on its line: one of ``TABLES``, which also say which claims, checks and
  lines each table shows.

An unknown placeholder, one with arguments, a table inside a sentence, or one naming what the
data do not hold is an error naming it, never an empty string (``paper_tests/data/test_claims.py``
also fails when a rendered file is stale).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import _tables as tables  # replication/_tables.py, beside this helper
from shipcolav.analysis import claims, load
from shipcolav.sim.cases import TARGET_CASES

# --- Which table each placeholder shows ---------------------------------------------------------

INTRO_CHECKS = {
    "checks_transfer": ("5.1.1-a.case1", "5.1.1-a.case2"),
    "checks_finetune_levels": ("5.1.1-d.case1", "5.1.1-e.case1", "5.1.1-e.case2", "5.1.1-c",
                               "5.1.1-f", "5.1.1-b.case2"),
    "checks_feature_extraction": ("5.1.2-c", "5.1.2-d", "5.1.2-i", "5.1.2-e", "5.1.2-f",
                                  "5.1.2-h"),
    "checks_case3": ("5.2.1-a", "5.2.1-b:4", "5.2.1-c:2", "5.2.1-d:3,4", "5.2.1-e"),
    "checks_case4": ("5.2.2-c", "5.2.1-f", "5.2.2-a.case4", "5.2.1-i", "5.2.1-h:3,4",
                     "5.2.2-e"),
}
"""The checks each paragraph of REPORT.md's "What the data say" discusses (``ID``: all of the
claim's checks; ``ID:1,2``: those)."""

INTRO_LINES = (("case1", "baseline", "0"), ("case1", "feature_extraction", "4"),
               ("case4", "baseline", "0"), ("case4", "feature_extraction", "1"),
               ("case4", "feature_extraction", "2"), ("case4", "feature_extraction", "3"),
               ("case4", "feature_extraction", "4"))
"""The lines whose ends the feature-extraction and case-4 paragraphs discuss."""

FAILING = (("baseline", "0"), ("finetune", "4+2fc"), ("feature_extraction", "4"))
"""The two lines that keep the most of the base network, beside their case's baseline."""

# --- The placeholders ---------------------------------------------------------------------------

PLACEHOLDER = re.compile(r"\{\{\s*([a-z_0-9]+)([^{}]*)\}\}")


class ProseError(ValueError):
    """A placeholder that cannot be filled (unknown, with arguments, misplaced, or naming what
    the data do not hold)."""


@dataclass
class Context:
    """What the placeholders read: the loaded study, its claims and the data folder."""

    loaded: load.Study
    results: list[claims.ClaimResult]
    data: Path


def _bf16_verdict(ctx: Context) -> str:
    path = ctx.data / "bf16_grid.md"  # written by replication/bf16_grid.py
    found = re.search(r"\*\*Verdict: ([^:*]+)", path.read_text(encoding="utf-8"))
    if not found:
        raise ProseError(f"{path} states no verdict")
    return found.group(1).strip()


FACTS: dict[str, Callable[[Context], str]] = {
    "runs": lambda ctx: str(ctx.loaded.n_runs
                            + tables.base_runs_present(ctx.data, ctx.loaded.grid)),
    "seeds": lambda ctx: str(len(ctx.loaded.grid.seeds)),
    "episodes": lambda ctx: str(ctx.loaded.grid.episodes),
    "freeze_commit": lambda ctx: tables.freeze_commit(ctx.loaded.base,
                                                      ctx.data).split()[0][:7],
    "run_hours": lambda ctx: f"{tables.run_hours(ctx.loaded):.1f}",
    "bf16_verdict": _bf16_verdict,
}
"""The numbers of the grid a sentence may state inline, and the bf16 reading's verdict."""

TABLES: dict[str, Callable[[Context], str]] = {
    "provenance": lambda ctx: tables.provenance_table(ctx.loaded, ctx.data),
    "verdicts": lambda ctx: tables.verdict_table(ctx.results),
    **{name: (lambda ctx, specs=specs: tables.checks_table(ctx.results, specs))
       for name, specs in INTRO_CHECKS.items()},
    "line_ends": lambda ctx: tables.line_ends_table(ctx.loaded, INTRO_LINES),
    "collisions": lambda ctx: tables.collision_table(
        ctx.loaded, [(case, m, lv) for case in TARGET_CASES for m, lv in FAILING]),
    "zero_shot": lambda ctx: tables.zero_shot_table(ctx.data, TARGET_CASES),
}
"""The tables a template places, each alone on its line."""


def render(template: str, ctx: Context) -> str:
    """``template`` with every ``{{name}}`` replaced by the fact or table the stored data give.

    Raises:
        ProseError: an unknown placeholder, one with arguments, a table not alone on its line,
            or one naming what the data do not hold (the message names the placeholder).
    """

    def fill(match: re.Match[str]) -> str:
        name, args = match.group(1), match.group(2).strip()
        if args:
            raise ProseError(f"{match.group(0)!r}: a placeholder takes no arguments")
        if name in TABLES:
            start = template.rfind("\n", 0, match.start()) + 1
            end = template.find("\n", match.end())
            if template[start:len(template) if end < 0 else end].strip() != match.group(0):
                raise ProseError(f"{match.group(0)!r}: a table stands alone on its line")
        filler = FACTS.get(name) or TABLES.get(name)
        if filler is None:
            raise ProseError(f"unknown placeholder {match.group(0)!r}; known: "
                             f"{sorted(FACTS)} (facts), {sorted(TABLES)} (tables)")
        try:
            return filler(ctx)
        except (tables.TableError, ProseError) as exc:
            raise ProseError(f"{match.group(0)}: {exc}") from None
        except (OSError, KeyError, ValueError, load.StudyDataError) as exc:
            raise ProseError(f"{match.group(0)}: {type(exc).__name__}: {exc}") from None

    rendered = PLACEHOLDER.sub(fill, template)
    if "{{" in rendered:
        raise ProseError(f"malformed placeholder near {rendered[rendered.index('{{'):][:40]!r}")
    return rendered
