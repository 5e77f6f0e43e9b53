"""The claims report: every finding of §5 checked against the stored runs (SPEC, "The paper's
findings, to be checked, not tuned for").

Loads every run of the grid through ``shipcolav.study.load_study`` (a missing seed, a short run or
a run of another configuration stops it, naming the runs, exit 1), evaluates
``shipcolav.claims.CLAIMS`` and writes ``{data}/claims.csv`` (one row per check, atomically) and
the claims section of REPORT.md: a header (profile, seeds, episodes, the freeze commit, the rule)
and the table. Only the part of REPORT.md between the two ``MARKERS`` is replaced.

    python replication/claims.py [--data DIR]
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
from pathlib import Path

from shipcolav import claims, paths, study
from shipcolav.results import atomic_write_text

MARKERS = ("<!-- claims: begin (written by replication/claims.py) -->", "<!-- claims: end -->")


def csv_text(results: list[claims.ClaimResult]) -> str:
    """data/claims.csv's text: ``claims.CSV_COLUMNS``, one row per check."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=claims.CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(claims.rows(results))
    return buffer.getvalue()


def header(loaded: study.Study, results: list[claims.ClaimResult], data: Path) -> str:
    """What the table was computed from and how to read it."""
    grid = loaded.grid
    counts = claims.summary(results)
    commits = sorted({str(r.provenance.get("git_commit")) for group in loaded.runs.values()
                      for r in group})
    n_runs = sum(len(group) for group in loaded.runs.values())
    profile = grid.profile or "not recorded"
    lines = [
        "## Claims of §5, checked against the stored runs",
        "",
        f"- **Data**: `{data}`, profile **{profile}** (from {grid.source}): {n_runs} runs, "
        f"{len(grid.seeds)} seeds per configuration, {grid.episodes} episodes per run.",
        f"- **Freeze**: base network config hash `{loaded.base.get('config_hash')}`, trained at "
        f"commit `{study.freeze_commit(loaded.base)}`; target-case runs trained at commit(s) "
        f"{', '.join(f'`{c}`' for c in commits)}.",
        "- **Verdicts are whatever the data say**: the simulator, the scenarios and the "
        "hyperparameters were frozen on the base case before the grid ran, the tests and the "
        "equivalence margin below were fixed before any transfer run existed, and nothing was "
        "tuned after looking at transfer results.",
        f"- **Result**: {len(results)} claims: {counts['reproduced']} reproduced, "
        f"{counts['not reproduced']} not reproduced, {counts['inconclusive']} inconclusive.",
        "- **Statistics**: one number per seed: `auc` (mean reward over all episodes), "
        "`final_mean` / `initial_mean` (last / first 20 % of episodes), `final_std` (within-run "
        "std over the last 20 %). Differences of means over seeds with Welch's t "
        "(95 % CI); gains over a case's baseline compared across cases as Welch contrasts; "
        "trends over levels as Spearman's ρ of level against the per-seed statistic.",
        "- **Rule**: `>` / `<` reproduced when the difference has the claimed sign with p < 0.05, "
        "not reproduced when it has the opposite sign with p < 0.05; `≈` reproduced when the "
        f"90 % CI lies within ±{study.EQUIVALENCE_MARGIN:g} reward (two one-sided tests), not "
        "reproduced when it lies entirely beyond; `≤` (does not work better) reproduced when "
        f"the one-sided 95 % upper bound is below +{study.EQUIVALENCE_MARGIN:g}, not reproduced "
        "when the lower bound is above it; everything else (fewer than 2 seeds included) "
        "inconclusive. A claim of several checks is reproduced when all are, not reproduced "
        "when any is. Definitions: `shipcolav/study.py`, readings: `shipcolav/claims.py`.",
    ]
    if profile != "paper":
        lines.append(f"- **Not the paper profile**: with {len(grid.seeds)} seed(s) and "
                     f"{grid.episodes} episodes most checks lack the power to decide; "
                     "inconclusive verdicts are expected and say nothing about the paper.")
    if loaded.ignored:
        lines.append(f"- Left out (seeds outside the grid): {', '.join(loaded.ignored)}.")
    return "\n".join(lines)


def update_report(path: Path, section: str) -> None:
    """Put ``section`` between the markers of ``path`` (appended if absent), atomically."""
    begin, end = MARKERS
    block = f"{begin}\n{section}\n{end}"
    text = path.read_text(encoding="utf-8") if path.exists() else "# Report\n"
    if begin in text and end in text:
        before, rest = text.split(begin, 1)
        after = rest.split(end, 1)[1]
        text = before + block + after
    else:
        text = text.rstrip("\n") + "\n\n" + block + "\n"
    atomic_write_text(path, text)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, default=paths.DATA,
                        help=f"results root holding runs/, base/ and grid.json (default "
                             f"{paths.DATA})")
    args = parser.parse_args(argv)
    try:
        loaded = study.load_study(args.data)
    except study.StudyDataError as exc:
        sys.exit(f"claims: cannot check the claims from {args.data}:\n{exc}")
    results = claims.evaluate(loaded)
    csv_path = args.data / paths.CLAIMS.name
    atomic_write_text(csv_path, csv_text(results))
    update_report(paths.REPORT, header(loaded, results, args.data) + "\n\n"
                  + claims.markdown_table(results))
    counts = claims.summary(results)
    print(f"wrote {csv_path} and {paths.REPORT}: " + ", ".join(f"{v} {k}"
                                                               for k, v in counts.items()))


if __name__ == "__main__":
    main()
