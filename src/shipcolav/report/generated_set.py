"""``python -m shipcolav cases generate``: a set of generated encounters written to a folder, each
situation a case file with its draws and scripted checks (``shipcolav.cases.generate``), with the
set's table (``cases.md``) and figure (``cases.png``, panels as Imazu's:
``shipcolav.report.situations``).

The folder is written whole or not at all: everything goes to a hidden folder beside ``--out``,
which is renamed onto it once every file is written (``--out`` must not exist or be empty).
"""

from __future__ import annotations

import os
import shutil
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from shipcolav.options import REQUIRED, non_negative_int, option, positive_int, switch
from shipcolav.runs import atomic

if TYPE_CHECKING:
    from shipcolav.cases import generate

TABLE_FILE, FIGURE_FILE = "cases.md", "cases.png"
FIGURE_DPI = 100
"""The figure's resolution: a set of 60 is 11 rows of panels."""


@dataclass(frozen=True, kw_only=True)
class GenerateArgs:
    """Generate N encounter situations from a seed, each target ship on a collision course with the
    own ship (docs/guide/cases.md#generated-encounters): DIR/generated-s{S}-{i}.toml, each with its
    draws and scripted checks, and the set's table (DIR/cases.md) and figure (DIR/cases.png). The
    same seed always gives the same files."""

    n: int = option(REQUIRED, "number of situations", parse=positive_int, metavar="N")
    seed: int = option(REQUIRED, "seed of the draws (a non-negative integer)",
                       parse=non_negative_int, metavar="S")
    out: Path = option(REQUIRED, "folder to write: must not exist yet, or be empty",
                       metavar="DIR")
    jobs: int = option(1, "processes that run the scripted checks (the files do not depend on it)",
                       parse=positive_int, metavar="J")
    no_figure: bool = switch("leave out the figure (cases.png)")
    no_progress: bool = switch("no progress line (there is none unless stderr is a terminal)")


class UsageError(ValueError):
    """An --out the set cannot be written to (exit status 2)."""


def file_name(situation: generate.Situation) -> str:
    return f"{situation.spec.name}.toml"


def table(situation_set: list[generate.Situation]) -> str:
    """cases.md: one row per situation, its draws and its scripted checks, and the summary."""
    from shipcolav.cases import generate
    from shipcolav.report import markdown, situations
    from shipcolav.sim import case_checks

    rows = [s.checks for s in situation_set]
    seeds = sorted({s.seed for s in situation_set})
    lines = [
        f"# Generated encounters: {len(situation_set)} situations of seed "
        f"{', '.join(map(str, seeds))}", "",
        "Written by `python -m shipcolav cases generate` (`shipcolav.cases.generate`, generator "
        f"version {generate.GENERATOR_VERSION}; distributions and tolerances: docs/guide/cases.md"
        "#generated-encounters). Per target ship, in order: the drawn type (H head-on, GW "
        "crossing give-way, SO crossing stand-on, OT overtaking), relative bearing from the own "
        "bow, relative course, speed ratio and meeting time. The checks are "
        "`shipcolav.sim.case_checks.case_row`'s, as in data/imazu.md: *judged*, the type the "
        "COLREG judge latches when the ship first comes within R; *escape*, the first scripted "
        "manoeuvre that reaches the waypoint, preferring one that follows the rules; "
        "*unavoidable*, where none does, whether the exhaustive search proves that no sequence "
        f"of actions does (undecided after {case_checks.SEARCH_CAP:,} actions). Every situation "
        "drawn is kept: none is selected by its checks.", "",
        markdown.table(
            ["situation", "attempt", "bearings (deg)", "courses (deg)", "speed ratios",
             "meeting (s)", "drawn", *situations.CHECK_HEADERS, "nearest at start (nm)"],
            [[s.spec.name, str(s.attempt),
              ", ".join(f"{d.bearing_deg % 360.0:05.1f}" for d in s.ships),
              ", ".join(f"{d.relative_course_deg:05.1f}" for d in s.ships),
              ", ".join(f"{d.speed_ratio:.2f}" for d in s.ships),
              ", ".join(f"{d.meeting_time_s:.0f}" for d in s.ships),
              situations.types(s.checks["drawn"]), *situations.check_cells(s.checks),
              f"{situations.nearest(s.spec.build()):.2f}"]
             for s in situation_set]),
        "", situations.summary(rows, intended="drawn"),
    ]
    return "\n".join(lines) + "\n"


def figure(situation_set: list[generate.Situation]) -> Any:
    """Every situation in Imazu's panels, the view widened to the chart (target ships start up to
    12 nm out)."""
    from shipcolav.report import situations
    from shipcolav.sim import config

    half = config.CHART_HALF_SIZE / config.NM
    return situations.figure(
        [(s.spec.build(), s.checks, s.escape) for s in situation_set],
        f"{len(situation_set)} generated situations (own ship north from 6 nm south; types as "
        "judged, H GW SO OT)", half_view=half, south=half)


def _check_out(out: Path) -> None:
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UsageError(f"--out {out}: exists and is not an empty folder; name a new one")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
                raise UsageError(f"--out {out}: {parent} is not a writable folder")
            return


def write(situation_set: list[generate.Situation], out: Path, with_figure: bool = True) -> None:
    """Write the set to ``out`` whole or not at all (module doc)."""
    _check_out(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = out.parent / f".{out.name}.{os.getpid()}.tmp"
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir()
    try:
        for situation in situation_set:
            atomic.atomic_write_text(staging / file_name(situation), situation.to_toml())
        atomic.atomic_write_text(staging / TABLE_FILE, table(situation_set))
        if with_figure:
            import matplotlib.pyplot as plt

            fig = figure(situation_set)
            fig.savefig(staging / FIGURE_FILE, format="png", dpi=FIGURE_DPI,
                        metadata={"Software": None})
            plt.close(fig)
        if out.exists():
            out.rmdir()  # empty (checked above)
        os.rename(staging, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)


def run(args: GenerateArgs) -> int:
    """The command: check --out, generate, write, print the folder."""
    from shipcolav.cases import generate

    _check_out(args.out)

    def progress(i: int, n: int) -> None:
        print(f"\rgenerated and checked {i}/{n}", end="" if i < n else "\n", file=sys.stderr,
              flush=True)

    quiet = args.no_progress or not sys.stderr.isatty()
    situation_set = generate.generate(args.n, args.seed, progress=None if quiet else progress,
                                      jobs=args.jobs)
    write(situation_set, args.out, with_figure=not args.no_figure)
    print(f"{args.out}: {len(situation_set)} case files, {TABLE_FILE}"
          f"{'' if args.no_figure else f', {FIGURE_FILE}'}")
    return 0
