"""The claims report: every finding of §5 checked against the stored runs (SPEC, "The paper's
findings, to be checked, not tuned for").

Loads the grid's runs through ``shipcolav.study.load_study``, evaluates
``shipcolav.paper_claims.CLAIMS`` and writes ``{data}/claims.csv`` (one row per check, atomically)
and the claims section of REPORT.md: a header (profile, seeds, episodes, how many of the grid's runs
are in data/, the freeze commit, the rule) and the table. Only the part of REPORT.md between the
two ``MARKERS`` is replaced.

The grid takes hours and is resumed across sessions, so by default the table is written for
whatever part of it is finished (``load_study(partial=True)``): a line of Figs. 7-8 lacking any
seed (not started, or in flight without result.json) is left out whole, and every claim that
needs it is "pending" (runs not yet in data/: the grid has not finished), its measurement saying
how many of the runs it needs exist; claims whose lines are all complete get their real verdict.
A short run or a run of another configuration is still an error (named, exit 1). ``--strict``
makes a missing run an error too (exit 1, nothing written). Rerun the script whenever new runs
are committed: ``paper_tests/test_claims.py`` checks data/claims.csv against data/runs.

    python replication/claims.py [--data DIR] [--strict]
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import statistics
import sys
from pathlib import Path

import numpy as np

from shipcolav import (
    claims,
    labels,
    paper_claims,
    paths,
    prose,
    readings,
    robustness,
    study,
    study_statistics,
)
from shipcolav.results import GREEDY_FILE, IncompleteRunError, atomic_write_text, read_greedy

MARKERS = ("<!-- claims: begin (written by replication/claims.py) -->", "<!-- claims: end -->")


def csv_text(results: list[claims.ClaimResult], version: int = 1) -> str:
    """data/claims.csv's text (``claims.CSV_COLUMNS``, one row per check) or, with version 2,
    data/claims_v2.csv's (``claims.CSV_COLUMNS_V2``)."""
    columns, rows = ((claims.CSV_COLUMNS, claims.rows) if version == 1
                     else (claims.CSV_COLUMNS_V2, claims.rows_v2))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows(results))
    return buffer.getvalue()


def grid_progress(loaded: study.Study, n_base: int) -> str:
    """How much of the grid is in data/: "163 of 410 runs (153 of 400 target-case runs: case1
    100 of 100, ...; 10 of 10 base-case runs)"."""
    n_seeds = len(loaded.grid.seeds)
    per_case = {}
    for case, method, level in loaded.lines:
        done, total = per_case.get(case, (0, 0))
        per_case[case] = (done + loaded.runs_present(case, method, level), total + n_seeds)
    cases = ", ".join(f"{case} {done} of {total}" for case, (done, total) in per_case.items())
    return (f"{loaded.n_runs + n_base} of {loaded.n_runs_expected + n_seeds} runs "
            f"({loaded.n_runs} of {loaded.n_runs_expected} target-case runs: {cases}; "
            f"{n_base} of {n_seeds} base-case runs)")


def claims_by_verdict(results: list[claims.ClaimResult]) -> dict[str, list[str]]:
    """Claim ids per verdict (pending left out), in the table's order."""
    return {verdict: [r.claim.id for r in results if r.verdict == verdict]
            for verdict in study_statistics.VERDICTS if verdict != study_statistics.PENDING}


def compute_summary(loaded: study.Study) -> str:
    """What the runs of the complete lines cost, from their result.json: total run time and,
    per case, the median wall time and decisions of one run ("case1: 100 runs, median 170 s and
    3,249 decisions")."""
    per_case: dict[str, list[tuple[float, int]]] = {}
    for (case, _method, _level), group in loaded.runs.items():
        per_case.setdefault(case, []).extend(
            (float(r.result["wall_time_s"]), int(r.result["decisions"])) for r in group)
    if not per_case:
        return "no line complete yet"
    total = sum(seconds for group in per_case.values() for seconds, _ in group)
    cases = "; ".join(
        f"{case}: {len(group)} runs, median {statistics.median(s for s, _ in group):.0f} s and "
        f"{statistics.median(d for _, d in group):,.0f} decisions"
        for case, group in sorted(per_case.items()))
    n_runs = sum(len(group) for group in per_case.values())
    return (f"the {n_runs} target-case runs of complete lines took {total / 3600:.1f} h of run "
            f"time in all (result.json's wall_time_s, summed; the grid runs several at once); "
            f"per run, {cases}")


def header(loaded: study.Study, results: list[claims.ClaimResult], data: Path,
           n_base: int | None = None) -> str:
    """What the table was computed from and how to read it (``n_base``: finished base-case
    runs, counted from ``data`` when None)."""
    grid = loaded.grid
    counts = claims.summary(results)
    if n_base is None:
        n_base = study.base_runs_present(data, grid)
    commits = sorted({str(r.provenance.get("git_commit")) for group in loaded.runs.values()
                      for r in group})
    profile = grid.profile or "not recorded"
    trained = ", ".join(f"`{c}`" for c in commits) or "none (no line complete yet)"
    try:  # the committed report names the folder as a clone has it, not as this machine does
        shown = data.resolve().relative_to(paths.REPO_ROOT)
    except ValueError:
        shown = data
    lines = [
        "## Claims of §5, checked against the stored runs",
        "",
        f"- **Data**: `{shown}`, profile **{profile}** (from "
        f"{grid.source.replace(str(data.resolve()), str(shown))}): "
        f"{len(grid.seeds)} seeds per configuration, {grid.episodes} episodes per run.",
        f"- **Grid**: {grid_progress(loaded, n_base)} are in data/"
        + ("." if loaded.complete else
           f"; {len(loaded.missing)} of {len(loaded.lines)} lines are not complete, and the "
           f"{counts[study_statistics.PENDING]} pending claims await the rest of the grid (rerun "
           "`python replication/claims.py` once its runs are in data/)."),
        f"- **Freeze**: base network config hash `{loaded.base.get('config_hash')}`, trained at "
        f"commit `{study.freeze_commit(loaded.base, data)}`; target-case runs of complete lines "
        f"trained at commit(s) {trained}.",
        f"- **Compute**: {compute_summary(loaded)}.",
        "- **Verdicts are whatever the data say**: the simulator, the scenarios and the "
        "hyperparameters were frozen on the base case before the grid ran, the tests and the "
        "equivalence margin below were fixed before any transfer run existed, and nothing was "
        "tuned after looking at transfer results.",
        f"- **Result**: {len(results)} claims: {counts['reproduced']} reproduced, "
        f"{counts['not reproduced']} not reproduced, {counts['inconclusive']} inconclusive, "
        f"{counts[study_statistics.PENDING]} pending"
        + "".join(f"; {verdict}: {', '.join(ids)}"
                  for verdict, ids in claims_by_verdict(results).items() if ids) + ".",
        "- **Statistics**: one number per seed: `auc` (mean reward over all episodes), "
        "`final_mean` / `initial_mean` (last / first 20 % of episodes), `final_std` (within-run "
        "std over the last 20 %). Differences of means over seeds with Welch's t "
        "(95 % CI); gains over a case's baseline compared across cases as Welch contrasts; "
        "trends over levels as Spearman's ρ of level against the per-seed statistic.",
        "- **Rule**: `>` / `<` reproduced when the difference has the claimed sign with p < 0.05, "
        "not reproduced when it has the opposite sign with p < 0.05; `≈` reproduced when the "
        f"90 % CI lies within ±{study_statistics.EQUIVALENCE_MARGIN:g} reward "
        "(two one-sided tests), not "
        "reproduced when it lies entirely beyond; `≤` (does not work better) reproduced when "
        f"the one-sided 95 % upper bound is below +{study_statistics.EQUIVALENCE_MARGIN:g}, "
        "not reproduced "
        "when the lower bound is above it; everything else (fewer than 2 seeds included) "
        "inconclusive. A claim of several checks is reproduced when all are, not reproduced "
        "when any is. **Pending**: runs not yet in data/: the grid has not finished. A check "
        "reading a line (case, method, level) that lacks any of the grid's seeds is not "
        "measured, never over the seeds that exist; its row says how many of the runs it needs "
        "are in data/, and a claim with a pending check is pending. Definitions: "
        "`shipcolav/study_statistics.py`, readings: `shipcolav/paper_claims.py`.",
    ]
    if profile != "paper":
        lines.append(f"- **Not the paper profile**: with {len(grid.seeds)} seed(s) and "
                     f"{grid.episodes} episodes most checks lack the power to decide; "
                     "inconclusive verdicts are expected and say nothing about the paper.")
    if loaded.ignored:
        lines.append(f"- Left out (seeds outside the grid): {', '.join(loaded.ignored)}.")
    return "\n".join(lines)


def outcome_table(loaded: study.Study) -> str:
    """Where each complete line ends: the mean reward over the last 20 % of episodes (mean and
    sd over seeds, result.json) and how many seeds' final greedy policy reaches the waypoint
    (greedy.json; over the runs that have one); a line still missing runs is "pending"."""
    cases = sorted({case for case, _, _ in loaded.lines})
    configurations = list(dict.fromkeys((m, lv) for _, m, lv in loaded.lines))
    lines = [
        "### Where each line ends",
        "",
        "Mean reward over the last 20 % of episodes (mean ± sd over seeds) and how many seeds' "
        "final network, run greedily once (greedy.json), reaches the waypoint. Descriptive "
        "only: the verdicts above come from the checks.",
        "",
        "| configuration | " + " | ".join(cases) + " |",
        "|---|" + "---|" * len(cases),
    ]
    for method, level in configurations:
        cells = []
        for case in cases:
            group = loaded.runs.get((case, method, level))
            if not group:
                cells.append("pending")
                continue
            final = np.array([float(r.result["final_mean_reward"]) for r in group])
            outcomes = []
            for run in group:  # a run without a readable greedy.json is left out, and said so
                with contextlib.suppress(IncompleteRunError):
                    outcomes.append(read_greedy(run.path / GREEDY_FILE).outcome)
            spread = f" ± {final.std(ddof=1):.0f}" if final.size > 1 else ""
            greedy = (f"goal {outcomes.count('goal')}/{len(outcomes)}" if outcomes
                      else "no greedy rollout")
            cells.append(f"{final.mean():.0f}{spread}; {greedy}")
        lines.append(f"| {labels.label(method, level)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def report_section(loaded: study.Study, results: list[claims.ClaimResult], data: Path,
                   n_base: int | None = None) -> str:
    """REPORT.md's generated section: the header, the claims table and where each line ends."""
    return (header(loaded, results, data, n_base) + "\n\n" + claims.markdown_table(results)
            + "\n\n" + outcome_table(loaded))


MARKERS_V2 = ("<!-- claims_v2: begin (written by replication/claims.py) -->",
              "<!-- claims_v2: end -->")


def report_section_v2(results: list[claims.ClaimResult]) -> str:
    """REPORT.md's version-2 section: counts, structure notes and the table."""
    counts = claims.summary(results)
    return "\n".join([
        "## Claims, version 2",
        "",
        "Version 1 (above) is kept as it was. Version 2 re-reads §5 and §6 as a reviewer would, "
        "fixed before any reading's runs existed (`shipcolav.paper_claims.CLAIMS_V2`): it adds the "
        "paper's central finding (5.2-a: the gain of transfer over the baseline falls as "
        "similarity falls, case 2 > case 3 > case 4, at the deeper levels; 5.2-b: most at the "
        "deepest) and §5.2.1's case 2 vs case 3 comparison (5.2.1-j), and re-reads 5.2.2-a "
        "(about 3 conv) and 5.1.2-g (1-3 conv, where learning has started). Same statistics "
        "and rule as version 1.",
        "",
        f"- **Result**: {len(results)} claims: {counts['reproduced']} reproduced, "
        f"{counts['not reproduced']} not reproduced, {counts['inconclusive']} inconclusive, "
        f"{counts[study_statistics.PENDING]} pending.",
        claims.structure_notes(results, paper_claims.CONTRADICTIONS,
                              paper_claims.OVERLAPS),
        "",
        claims.markdown_table(results),
    ])


MARKERS_ROBUSTNESS = ("<!-- robustness: begin (written by replication/claims.py) -->",
                      "<!-- robustness: end -->")


def robustness_section(by_reading: dict[str, study.Study],
                       results: dict[str, list[claims.ClaimResult]]) -> str:
    """REPORT.md's robustness section: which readings have runs, the claim x reading table of
    version-2 verdicts and each claim's class (``shipcolav.robustness``)."""
    rows = robustness.classify(results)
    names = list(results)
    counts = robustness.counts(rows)
    def reused(name: str) -> str:
        if name == "reference":
            return ""
        kept, omitted = readings.READINGS[name].reused_cases(), readings.READINGS[name].omitted
        return "".join([f" ({', '.join(kept)} reused from the reference)" if kept else "",
                        f" ({', '.join(omitted)} not run)" if omitted else ""])

    progress = "; ".join(f"`{name}`: {loaded.n_runs} of {loaded.n_runs_expected} target-case "
                         f"runs{reused(name)}" for name, loaded in by_reading.items())
    registered = ", ".join(f"`{n}`" for n in readings.READINGS if n not in results)
    goals = {name: robustness.base_goals(name) for name in names}
    bases = "; ".join(
        f"`{name}`: {g} of {n}" + (" (**fewer than "
                                   f"{robustness.BASE_GOALS_REQUIRED}: it does not learn the base "
                                   "case**)" if g < robustness.BASE_GOALS_REQUIRED else "")
        for name, (g, n) in ((k, v) for k, v in goals.items() if v is not None))
    hours = "; ".join(f"`{name}`: {h:.1f} h ({n} runs)"
                      for name, (h, n) in ((k, robustness.run_hours(k)) for k in names))
    return "\n".join([
        "## Robustness: which verdicts survive the paper's unknowns",
        "",
        "Each reading (`shipcolav.readings`) changes the reference one factor at a time, each "
        "change resting on the paper's words or a measurement, and was committed with claims "
        "version 2 before its runs existed. A claim is **robust** when every reading that has "
        "measured it gives the verdict of the reading it is compared with (the reference; for "
        "readings in bf16, the `bf16` reading), **reading-dependent** when one flips it, and "
        "**untested** while no other reading has measured it. A pending verdict: that "
        "reading's runs for it are not in data/ yet; not run: the claim reads a case that "
        "reading leaves out, so it will never measure it.",
        "",
        f"- **Readings with runs**: {progress}.",
        f"- **Registered, no runs yet**: {registered or 'none'}.",
        "- **Base networks** (each base seed's final network, one greedy episode of the base "
        "case: reaching the waypoint; readings that keep the reference's base network are not "
        f"listed): {bases}.",
        "- **Run time** (the summed `wall_time_s` of the runs each reading trained itself, base "
        "runs included, reused cases not; two runs at a time on 2 cores, so the wall time is "
        f"about half, beside whatever else the machine ran): {hours}.",
        f"- **Classes** (claims version 2, {len(rows)} claims): {counts['robust']} robust, "
        f"{counts['reading-dependent']} reading-dependent, {counts['untested']} untested; "
        f"{sum(bool(r.reversed_by) for r in rows)} of the reading-dependent are reversed "
        "(between reproduced and not reproduced) by at least one reading, the others only move "
        "to or from inconclusive.",
        "- **Gains per line and reading**: `figures/forest.png` (`replication/forest.py`); "
        "Figs. 7-8 per reading: `figures/readings/<name>/`.",
        "",
        robustness.markdown(rows, names),
    ])


def robustness_csv(results: dict[str, list[claims.ClaimResult]]) -> str:
    """data/robustness.csv: claim_id, one verdict column per reading, class, flipped_by,
    reversed_by (readings space-separated)."""
    rows = robustness.classify(results)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["claim_id", *results, "class", "flipped_by", "reversed_by"])
    for row in rows:
        writer.writerow([row.claim_id, *(row.verdicts[n] for n in results), row.klass,
                         " ".join(row.flipped_by), " ".join(row.reversed_by)])
    return buffer.getvalue()


def reading_results(root: Path) -> tuple[dict[str, study.Study],
                                         dict[str, list[claims.ClaimResult]]]:
    """Every reading with runs under ``root``, loaded, and its version-2 claims."""
    by_reading = robustness.load_readings(robustness.readings_with_runs(root), root)
    return by_reading, {name: claims.evaluate(loaded, paper_claims.CLAIMS_V2)
                        for name, loaded in by_reading.items()}


# --- Hand-written prose whose numbers come from the runs ----------------------------------------

TEMPLATES = Path(__file__).resolve().parent / "templates"
PROSE = {"report_intro": "REPORT.md", "readme_results": "README.md",
         "results": "docs/results.md", "base_case": "docs/base_case.md"}
"""Template (``replication/templates/{name}.md``) -> the file it is rendered into, between the
markers ``prose_markers(name)``; only for the paper profile's data (README and docs/ show the
paper's results, never a quick run's)."""


def prose_markers(name: str) -> tuple[str, str]:
    return (f"<!-- {name}: begin (rendered by replication/claims.py from "
            f"replication/templates/{name}.md; edit that file) -->", f"<!-- {name}: end -->")


def prose_targets(data: Path) -> dict[str, Path]:
    """Each template's target file for results root ``data``: REPORT.md is ``paths.REPORT``; the
    README and docs/ only for the paper's own data/."""
    targets = {"report_intro": paths.REPORT}
    if data.resolve() == paths.PAPER_DATA.resolve():
        targets.update({name: paths.REPO_ROOT / file for name, file in PROSE.items()
                        if file != "REPORT.md"})
    return targets


def render_prose(name: str, loaded: study.Study, results: list[claims.ClaimResult],
                 data: Path) -> str:
    """Template ``name`` with its numbers filled from the stored runs (``shipcolav.prose``)."""
    template = (TEMPLATES / f"{name}.md").read_text(encoding="utf-8")
    return prose.render(template, prose.Context(loaded, results, data)).strip("\n")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, default=paths.DATA,
                        help=f"results root holding runs/, base/ and grid.json (default "
                             f"{paths.DATA})")
    parser.add_argument("--strict", action="store_true",
                        help="refuse a grid with any missing or unfinished run (exit 1) instead "
                             "of marking the claims that need it pending")
    args = parser.parse_args(argv)
    try:
        loaded = study.load_study(args.data, partial=not args.strict)
    except study.StudyDataError as exc:
        sys.exit(f"claims: cannot check the claims from {args.data}:\n{exc}")
    results = claims.evaluate(loaded, paper_claims.CLAIMS)
    csv_path = args.data / paths.CLAIMS.name
    n_base = study.base_runs_present(args.data, loaded.grid)
    texts = {}
    if loaded.grid.profile == "paper" and loaded.complete:
        try:  # every template rendered before anything is written
            texts = {name: render_prose(name, loaded, results, args.data)
                     for name in prose_targets(args.data)}
        except prose.ProseError as exc:
            sys.exit(f"claims: cannot fill the report's prose: {exc}")
    results_v2 = claims.evaluate(loaded, paper_claims.CLAIMS_V2)
    atomic_write_text(csv_path, csv_text(results))
    atomic_write_text(args.data / "claims_v2.csv", csv_text(results_v2, version=2))
    prose.update_section(paths.REPORT, report_section(loaded, results, args.data, n_base),
                         MARKERS)
    prose.update_section(paths.REPORT, report_section_v2(results_v2), MARKERS_V2)
    if args.data.resolve() == paths.PAPER_DATA.resolve() and loaded.complete:
        try:
            by_reading, per_reading = reading_results(args.data)
        except (study.StudyDataError, ValueError) as exc:
            sys.exit(f"claims: cannot load the readings under {args.data}/readings:\n{exc}")
        for name, reading_claims in per_reading.items():
            if name != "reference":
                atomic_write_text(paths.reading_data(name) / "claims_v2.csv",
                                  csv_text(reading_claims, version=2))
        atomic_write_text(args.data / "robustness.csv", robustness_csv(per_reading))
        prose.update_section(paths.REPORT, robustness_section(by_reading, per_reading),
                             MARKERS_ROBUSTNESS)
    for name, text in texts.items():
        target = prose_targets(args.data)[name]
        if name != "report_intro" and prose_markers(name)[0] not in target.read_text("utf-8"):
            sys.exit(f"claims: {target} lacks the markers of {name}")
        prose.update_section(target, text, prose_markers(name))
    counts = claims.summary(results)
    print(f"wrote {csv_path} and {paths.REPORT} from {grid_progress(loaded, n_base)}: "
          + ", ".join(f"{v} {k}" for k, v in counts.items()))


if __name__ == "__main__":
    main()
