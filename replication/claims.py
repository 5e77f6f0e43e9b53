"""The claims report: every finding of §5 checked against the stored runs, never tuned for
(docs/guide/decisions.md#findings-and-the-freeze).

Loads the grid's runs through ``shipcolav.analysis.load.load_study``, evaluates
``shipcolav.analysis.paper_claims.CLAIMS`` and writes ``{data}/claims.csv`` (one row per check,
atomically) and REPORT.md's appendix of version 1 (``docs/report/claims_v1.md``): a header
(profile, seeds, episodes, how many of the grid's runs are in data/, the freeze commit, the rule)
and the table; version 2's every check goes to ``docs/report/claims_v2_checks.md``. Only the part
of a page between its markers is replaced.

The grid takes hours and is resumed across sessions, so by default the table is written for
whatever part of it is finished (``load_study(partial=True)``): a line of Figs. 7-8 lacking any
seed (not started, or in flight without result.json) is left out whole, and every claim that
needs it is "pending" (runs not yet in data/: the grid has not finished), its measurement saying
how many of the runs it needs exist; claims whose lines are all complete get their real verdict.
A short run or a run of another configuration is still an error (named, exit 1). ``--strict``
makes a missing run an error too (exit 1, nothing written). Rerun the script whenever new runs
are committed: ``paper_tests/data/test_claims.py`` checks data/claims.csv against data/runs.

With the paper's own data complete it also writes, over every reading with runs, REPORT.md's
answer (version 2's verdict per claim and reading, its class beyond seed noise and, not
registered, whether an inconclusive verdict lies within the margin: ``claims.margin_status``),
the robustness appendix (``docs/report/robustness.md``), data/robustness.csv
(``shipcolav.analysis.robustness``; the classes beyond seed noise of ``shipcolav.analysis.noise``,
docs/record/robustness_rule.md), data/robustness_null.json (each reading's null of flips: minutes,
recomputed only when its inputs change) and the README's Result table. REPORT.md's list of
appendices is written from ``sections.APPENDICES``.

    python replication/claims.py [--data DIR] [--strict]
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import _prose as prose  # replication/_prose.py, beside this script
import _tables as tables  # replication/_tables.py, the tables the prose stands around
from shipcolav import architecture, paths, readings
from shipcolav.analysis import claims, load, noise, paper_claims, robustness, study_statistics
from shipcolav.report import claim_tables, markdown, sections
from shipcolav.runs.atomic import atomic_write_text

MARKERS = ("<!-- claims: begin (written by replication/claims.py) -->", "<!-- claims: end -->")


def csv_text(results: list[claims.ClaimResult], version: int = 1) -> str:
    """data/claims.csv's text (``claim_tables.CSV_COLUMNS``, one row per check) or, with version 2,
    data/claims_v2.csv's (``claim_tables.CSV_COLUMNS_V2``)."""
    columns, rows = ((claim_tables.CSV_COLUMNS, claim_tables.rows) if version == 1
                     else (claim_tables.CSV_COLUMNS_V2, claim_tables.rows_v2))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows(results))
    return buffer.getvalue()


def grid_progress(loaded: load.Study, n_base: int) -> str:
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


def compute_summary(loaded: load.Study) -> str:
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


def header(loaded: load.Study, results: list[claims.ClaimResult], data: Path,
           n_base: int | None = None) -> str:
    """What the table was computed from and how to read it (``n_base``: finished base-case
    runs, counted from ``data`` when None)."""
    grid = loaded.grid
    counts = claim_tables.summary(results)
    if n_base is None:
        n_base = tables.base_runs_present(data, grid)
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
        f"commit `{tables.freeze_commit(loaded.base, data)}`; target-case runs of complete lines "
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
        "`shipcolav/analysis/study_statistics.py`, readings: `shipcolav/analysis/paper_claims.py`.",
    ]
    if profile != "paper":
        lines.append(f"- **Not the paper profile**: with {len(grid.seeds)} seed(s) and "
                     f"{grid.episodes} episodes most checks lack the power to decide; "
                     "inconclusive verdicts are expected and say nothing about the paper.")
    if loaded.ignored:
        lines.append(f"- Left out (seeds outside the grid): {', '.join(loaded.ignored)}.")
    return "\n".join(lines)


def outcome_table(loaded: load.Study) -> str:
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
    ]
    rows = []
    for method, level in configurations:
        cells = []
        for case in cases:
            group = loaded.runs.get((case, method, level))
            if not group:
                cells.append("pending")
                continue
            final = tables.final_rewards(group)
            outcomes = tables.greedy_outcomes(group)  # a run without greedy.json: left out
            spread = f" ± {final.std(ddof=1):.0f}" if final.size > 1 else ""
            greedy = (f"goal {outcomes.count('goal')}/{len(outcomes)}" if outcomes
                      else "no greedy rollout")
            cells.append(f"{final.mean():.0f}{spread}; {greedy}")
        rows.append([architecture.label(method, level), *cells])
    return "\n".join([*lines, markdown.table(["configuration", *cases], rows)])


def report_section(loaded: load.Study, results: list[claims.ClaimResult], data: Path,
                   n_base: int | None = None) -> str:
    """The version-1 appendix's generated section (``docs/report/claims_v1.md``): the header,
    the claims table and where each line ends."""
    return (header(loaded, results, data, n_base) + "\n\n" + claim_tables.markdown_table(results)
            + "\n\n" + outcome_table(loaded))


MARKERS_V2 = ("<!-- claims_v2: begin (written by replication/claims.py) -->",
              "<!-- claims_v2: end -->")


def report_section_v2(results: list[claims.ClaimResult]) -> str:
    """The version-2 appendix (``docs/report/claims_v2_checks.md``): counts, structure notes
    and the table of every check."""
    counts = claim_tables.summary(results)
    return "\n".join([
        "## Claims, version 2",
        "",
        "Version 1 ([claims_v1.md](docs/report/claims_v1.md)) is kept as it was. Version 2 "
        "re-reads §5 and §6 as a reviewer would, fixed before any reading's runs existed "
        "(`shipcolav.analysis.paper_claims.CLAIMS_V2`): it adds the "
        "paper's central finding (5.2-a: the gain of transfer over the baseline falls as "
        "similarity falls, case 2 > case 3 > case 4, at the deeper levels; 5.2-b: most at the "
        "deepest) and §5.2.1's case 2 vs case 3 comparison (5.2.1-j), and re-reads 5.2.2-a "
        "(about 3 conv) and 5.1.2-g (1-3 conv, where learning has started). Same statistics "
        "and rule as version 1.",
        "",
        f"- **Result**: {len(results)} claims: {counts['reproduced']} reproduced, "
        f"{counts['not reproduced']} not reproduced, {counts['inconclusive']} inconclusive, "
        f"{counts[study_statistics.PENDING]} pending.",
        claim_tables.structure_notes(results, paper_claims.CONTRADICTIONS,
                              paper_claims.OVERLAPS),
        "",
        claim_tables.markdown_table(results),
    ])


MARKERS_ROBUSTNESS = ("<!-- robustness: begin (written by replication/claims.py) -->",
                      "<!-- robustness: end -->")
NULL_FILE = "robustness_null.json"
"""Each reading's null of flips (``noise.null_flips``: a histogram of its replicates' flips) with
the digest of its inputs, so that ``reading_nulls`` recomputes it only when they change."""


def reading_nulls(pairs: dict[str, noise.Pair], path: Path, recompute: bool = True
                  ) -> dict[str, noise.Null]:
    """Each reading's null of flips, read from ``path`` where its inputs' digest
    (``noise.inputs_sha256``) is unchanged, else recomputed (minutes) and ``path`` rewritten.

    Raises:
        ValueError: a stale or missing null with ``recompute`` False (the stored-data tests).
    """
    stored = json.loads(path.read_text(encoding="utf-8")) if path.exists() else {}
    kept, out = {}, {}
    for name, pair in pairs.items():
        if not pair.claims:
            continue
        digest, entry = noise.inputs_sha256(pair), stored.get(name)
        if entry is None or entry["inputs_sha256"] != digest:
            if not recompute:
                raise ValueError(f"{path}: the null of {name} is stale or missing: rerun python "
                                 "replication/claims.py")
            start = time.perf_counter()
            values, counts = np.unique(noise.null_flips(pair), return_counts=True)
            entry = {"inputs_sha256": digest, "replicates": noise.NULL_REPLICATES,
                     "flips_histogram": {str(v): int(c) for v, c in zip(values, counts,
                                                                         strict=True)},
                     "seconds": round(time.perf_counter() - start, 1)}
        kept[name] = entry
        histogram = entry["flips_histogram"]
        flips = np.repeat([int(v) for v in histogram], list(histogram.values()))
        out[name] = noise.null_summary(pair, flips)
    if kept != stored:
        atomic_write_text(path, json.dumps(kept, indent=1, sort_keys=True) + "\n")
    return out


def noise_analysis(by_reading: dict[str, load.Study],
                   results: dict[str, list[claims.ClaimResult]], null_path: Path | None = None,
                   recompute: bool = True) -> noise.Analysis:
    """The rule over every reading with runs (``noise.analyse``); the nulls only with
    ``null_path`` (``reading_nulls``)."""
    analysis = noise.analyse(by_reading, results)
    if null_path is None:
        return analysis
    return dataclasses.replace(analysis, nulls=reading_nulls(analysis.pairs, null_path,
                                                             recompute))


def null_table(analysis: noise.Analysis) -> str:
    """Per reading: claims measured, flips observed beside the null's, and the claims changed
    beyond noise and moved within it."""
    rows = []
    for name, pair in analysis.pairs.items():
        null = (analysis.nulls or {}).get(name)
        changes = analysis.changes[name]
        changed = [c.claim_id for c in changes if c.status == noise.CHANGED]
        moved = [c.claim_id for c in changes if c.status == noise.WITHIN_NOISE]
        cells = ["n/a"] * 3 if null is None else [
            f"{null.mean:.1f}", f"{null.low:.0f}-{null.high:.0f}", f"{null.p:.4f}"]
        rows.append([f"`{name}`", f"`{pair.against}`", len(pair.claims), pair.observed_flips,
                     *cells, f"{len(changed)}: {', '.join(changed) or 'none'}", len(moved)])
    return markdown.table(["reading", "compared with", "claims measured", "flips", "null mean",
                           "null 95 %", "P(null ≥ flips)", "changed beyond noise",
                           "moved within noise"], rows)


def robustness_section(by_reading: dict[str, load.Study],
                       results: dict[str, list[claims.ClaimResult]],
                       analysis: noise.Analysis) -> str:
    """The robustness appendix (``docs/report/robustness.md``): which readings have runs, the
    claim x reading table of version-2 verdicts, each claim's flip class
    (``shipcolav.analysis.robustness``) and its class beyond seed noise
    (``shipcolav.analysis.noise``, docs/record/robustness_rule.md), and each reading's null of
    flips."""
    rows = robustness.classify(results)
    names = list(results)
    counts = robustness.counts(rows)
    klasses = list(analysis.classes.values())
    n_changed = sum(k.klass == noise.CHANGED for k in klasses)
    n_robust = sum(k.klass == noise.ROBUST for k in klasses)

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
        "Each reading (`shipcolav.readings`) changes the reference one factor at a time, "
        "each "
        "change resting on the paper's words or a measurement, and was committed with claims "
        "version 2 before its runs existed. Each reading is compared with the reading it names "
        "(the reference; for readings in bf16, the `bf16` reading) on the claims it measures "
        "(those reading a case it trains). A pending verdict: that reading's runs for it are not "
        "in data/ yet; not run: the claim reads a case that reading leaves out.",
        "",
        "Ten seeds per line put many claims near a threshold of the verdict rule, so a verdict "
        "can differ between two readings by seed noise alone. The rule of "
        "[docs/record/robustness_rule.md](docs/record/robustness_rule.md), registered before any "
        "of its numbers (`shipcolav.analysis.noise`), tells the two apart. A claim is **changed** "
        "by a "
        "reading "
        "when its verdict differs from the compared reading's and the reading reverses it "
        "(reproduced ↔ not reproduced) or one of its checks' statistics differs significantly "
        "(Welch on the difference of the two contrasts, or a bootstrap of the difference of "
        "Spearman's ρ for a trend; runs identical in both readings cancel; Benjamini-Hochberg at "
        f"q = {noise.Q:g} within each reading); a verdict that differs otherwise has **moved "
        "within noise**. The **noise class** is **robust** (measured by a reading, changed by "
        "none), **changed by** the readings named, or **untested**; the **flip class** counts "
        "every differing verdict, noise included: **flipped** (by the readings named; reversals "
        "named), **not flipped** or **untested**. The null of flips: two replicates of one "
        "reading, each line's seeds drawn from the pool of both readings' runs (identical runs "
        f"drawn once for both), {noise.NULL_REPLICATES:,} replicates, every verdict recomputed.",
        "",
        f"- **Readings with runs**: {progress}.",
        f"- **Registered, no runs yet**: {registered or 'none'}.",
        "- **Base networks** (each base seed's final network, one greedy episode of the base "
        "case: reaching the waypoint; readings that keep the reference's base network are not "
        f"listed): {bases}.",
        "- **Run time** (the summed `wall_time_s` of the runs each reading trained itself, base "
        "runs included, reused cases not; two runs at a time on 2 cores, so the wall time is "
        f"about half, beside whatever else the machine ran): {hours}.",
        f"- **Classes beyond noise** (claims version 2, {len(rows)} claims): {n_robust} robust, "
        f"{n_changed} changed, {sum(k.klass == noise.UNTESTED for k in klasses)} untested.",
        f"- **Flip classes**: {counts[robustness.NOT_FLIPPED]} not flipped, "
        f"{counts[robustness.FLIPPED]} flipped, {counts[robustness.UNTESTED]} untested; "
        f"{sum(bool(r.reversed_by) for r in rows)} of the flipped are reversed "
        "(between reproduced and not reproduced) by at least one reading, the others only move "
        "to or from inconclusive.",
        "- **Gains per line and reading**: `figures/forest.png` (`replication/forest.py`; a "
        "filled marker: the gain differs significantly from the compared reading's); Figs. 7-8 "
        "per reading: `figures/readings/<name>/`.",
        "",
        "### Flips against seed noise, per reading",
        "",
        null_table(analysis),
        "",
        "### Verdicts and classes, per claim",
        "",
        claim_tables.robustness_table(rows, names,
                                      {c: k.label for c, k in analysis.classes.items()}),
    ])


def robustness_csv(results: dict[str, list[claims.ClaimResult]], analysis: noise.Analysis) -> str:
    """data/robustness.csv: claim_id, one verdict column per reading, flip_class, flipped_by,
    reversed_by, noise_class (robust, changed, untested), changed_by, moved_within_noise_by
    (readings space-separated)."""
    rows = robustness.classify(results)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["claim_id", *results, "flip_class", "flipped_by", "reversed_by",
                     "noise_class", "changed_by", "moved_within_noise_by"])
    for row in rows:
        k = analysis.classes[row.claim_id]
        writer.writerow([row.claim_id, *(row.verdicts[n] for n in results), row.klass,
                         " ".join(row.flipped_by), " ".join(row.reversed_by), k.klass,
                         " ".join(k.changed_by), " ".join(k.moved_by)])
    return buffer.getvalue()


MARKERS_README = ("<!-- readme_results: begin (written by replication/claims.py) -->",
                  "<!-- readme_results: end -->")
CENTRAL = "5.2-a.finetune"
"""The paper's central finding (§5.2): transfer gains less as the cases grow less alike."""


def _ids(ids: list[str]) -> str:
    return ", ".join(ids) if ids else "none"


def readme_result(results: dict[str, list[claims.ClaimResult]], analysis: noise.Analysis) -> str:
    """The README's Result section: one row per reading (claims version 2 per verdict, those
    within the margin, and the claims it changes beyond seed noise: ``counts_table``), then what
    holds and what fails whatever the reading, and the central finding under each reading;
    every word that is not framing from the data."""
    reference = {cr.claim.id: cr.verdict for cr in results[readings.REFERENCE]}
    robust = [c for c, k in analysis.classes.items() if k.klass == noise.ROBUST]
    holds = [c for c in robust if reference[c] == "reproduced"]
    fails = [c for c in robust if reference[c] == "not reproduced"]
    central: dict[str, list[str]] = {}
    for name, rs in results.items():
        verdict = next(cr.verdict for cr in rs if cr.claim.id == CENTRAL)
        central.setdefault(verdict, []).append(f"`{name}`")
    where = "; ".join(f"{v} in {', '.join(names)}" for v, names in central.items())
    n = len(results[readings.REFERENCE])
    return "\n".join([
        f"The {n} claims of §5 ([`REPORT.md`](REPORT.md), version 2), under each reading of the "
        "paper's gaps:",
        "",
        counts_table(results, analysis),
        "",
        f"Within the margin (not registered): an inconclusive claim whose every inconclusive "
        f"check is a difference shown to lie within ±{study_statistics.EQUIVALENCE_MARGIN:g} "
        "(REPORT.md, the answer). "
        f"Reproduced in `reference` and changed by no reading beyond seed noise "
        f"([docs/record/robustness_rule.md](docs/record/robustness_rule.md)): {_ids(holds)}. "
        f"Not reproduced and changed by none: {_ids(fails)}. The central finding, {CENTRAL} "
        "(transfer gains "
        f"less as the cases grow less alike), is {where}.",
    ])


MARKERS_ANSWER = ("<!-- answer: begin (written by replication/claims.py) -->",
                  "<!-- answer: end -->")


def counts_table(results: dict[str, list[claims.ClaimResult]], analysis: noise.Analysis) -> str:
    """Per reading: claims version 2 per verdict, beside "inconclusive" how many of those lie
    within the margin (not registered), and the claims changed beyond seed noise."""
    verdicts = [v for v in study_statistics.VERDICTS
                if any(claim_tables.summary(rs)[v] for rs in results.values())]
    header = [*verdicts, claims.MARGIN_LABEL] if "inconclusive" not in verdicts else [
        *verdicts[:verdicts.index("inconclusive") + 1], claims.MARGIN_LABEL,
        *verdicts[verdicts.index("inconclusive") + 1:]]
    rows = []
    for name, rs in results.items():
        counts = claim_tables.summary(rs)
        counts[claims.MARGIN_LABEL] = sum(claims.margin_status(cr) == claims.WITHIN_MARGIN
                                          for cr in rs)
        pair = analysis.pairs.get(name)
        changed = ("compared with nothing" if pair is None else
                   f"{sum(c.status == noise.CHANGED for c in analysis.changes[name])} of "
                   f"{len(pair.claims)} (against `{pair.against}`)")
        rows.append([f"`{name}`", *(counts[v] for v in header), changed])
    return markdown.table(["reading", *header, "changed beyond noise"], rows)


def margin_cell(by_reading: dict[str, claims.ClaimResult]) -> str:
    """One claim's readings where it is inconclusive, split by ``claims.margin_status``: "within:
    reference, bf16; undecided: schedule" ("all": every reading that measures it); empty where it
    is inconclusive in none."""
    status = {name: claims.margin_status(cr) for name, cr in by_reading.items()}
    measured = [n for n, cr in by_reading.items() if cr.verdict != study_statistics.NOT_RUN]
    parts = []
    for label in (claims.WITHIN_MARGIN, claims.UNDECIDED):
        names = [n for n in measured if status[n] == label]
        if names:
            parts.append(f"{label.split()[0]}: {'all' if names == measured else ', '.join(names)}")
    return "; ".join(parts)


def answer_section(results: dict[str, list[claims.ClaimResult]],
                   analysis: noise.Analysis) -> str:
    """REPORT.md's answer: per reading the counts (``counts_table``), then per claim of version 2
    its verdict under each reading, its class beyond seed noise and, not registered, which of
    its inconclusive verdicts lie within the margin (``margin_cell``)."""
    names = list(results)
    by_claim: dict[str, dict[str, claims.ClaimResult]] = {}
    for name, rs in results.items():
        for cr in rs:
            by_claim.setdefault(cr.claim.id, {})[name] = cr
    margin = f"±{study_statistics.EQUIVALENCE_MARGIN:g}"
    rows = [[claim_id, *(by[n].verdict if n in by else "not run" for n in names),
             analysis.classes[claim_id].label, margin_cell(by)]
            for claim_id, by in by_claim.items()]
    n = len(results[readings.REFERENCE])
    return "\n".join([
        "## The answer: the claims of §5 under each reading",
        "",
        f"The {n} claims of version 2 "
        "([every check](docs/report/claims_v2_checks.md)), each under every reading of the "
        "paper's gaps ([how the readings differ](docs/report/robustness.md)), with the "
        "registered verdict rule; the **robustness class** is the class beyond seed noise of "
        "[docs/record/robustness_rule.md](docs/record/robustness_rule.md). The last column is "
        "**not registered**: it splits \"inconclusive\" into a difference shown to lie within the "
        f"{margin} margin (**within**: every inconclusive check of the claim is a difference "
        f"whose 90 % CI lies inside {margin}, by two one-sided tests) and one still "
        "**undecided** (any other inconclusive check; a trend has no margin), naming the "
        "readings where the claim is inconclusive (\"all\": every reading). The verdicts "
        "themselves stay as registered.",
        "",
        counts_table(results, analysis),
        "",
        markdown.table(["claim", *names, "robustness class", claims.MARGIN_LABEL], rows),
    ])


MARKERS_APPENDICES = ("<!-- appendices: begin (written by replication/claims.py) -->",
                      "<!-- appendices: end -->")


def appendices_section(report: Path) -> str:
    """REPORT.md's list of its appendices (``sections.APPENDICES``), each linked."""
    return "\n".join([
        "## Appendices",
        "",
        "Every detail section, each a page written by the script that owns it:",
        "",
        *(f"- [{title}]({paths.report_page(name, report).relative_to(report.parent).as_posix()})"
          f" (`{script}`)" for name, (title, script) in sections.APPENDICES.items()),
    ])


def reading_results(root: Path) -> tuple[dict[str, load.Study],
                                         dict[str, list[claims.ClaimResult]]]:
    """Every reading with runs under ``root``, loaded, and its version-2 claims."""
    by_reading = robustness.load_readings(robustness.readings_with_runs(root), root)
    return by_reading, {name: claims.evaluate(loaded, paper_claims.CLAIMS_V2)
                        for name, loaded in by_reading.items()}


# --- Hand-written prose around tables made from the runs ----------------------------------------

TEMPLATES = Path(__file__).resolve().parent / "templates"
PROSE = {"report_intro": "docs/report/claims_v1.md", "report_caveats": "REPORT.md",
         "results": "docs/record/results.md"}
"""Template (``replication/templates/{name}.md``) -> the file it is rendered into, between the
markers ``prose_markers(name)``; the report's two for any results root (beside its REPORT.md),
the others only for the paper profile's data (README and docs/ show the paper's results, never a
quick run's)."""
REPORT_PROSE = {"report_intro": "claims_v1", "report_caveats": None}
"""The report's templates: the appendix page each is rendered into (None: REPORT.md itself)."""


def prose_markers(name: str) -> tuple[str, str]:
    return (f"<!-- {name}: begin (rendered by replication/claims.py from "
            f"replication/templates/{name}.md; edit that file) -->", f"<!-- {name}: end -->")


def prose_targets(data: Path) -> dict[str, Path]:
    """Each template's target file for results root ``data``: the report's beside
    ``paths.REPORT`` (``REPORT_PROSE``); the README and docs/ only for the paper's own data/."""
    targets = {name: paths.REPORT if page is None else paths.report_page(page)
               for name, page in REPORT_PROSE.items()}
    if data.resolve() == paths.PAPER_DATA.resolve():
        targets.update({name: paths.REPO_ROOT / file for name, file in PROSE.items()
                        if name not in REPORT_PROSE})
    return targets


def render_prose(name: str, loaded: load.Study, results: list[claims.ClaimResult],
                 data: Path) -> str:
    """Template ``name`` with its facts and tables filled from the stored runs
    (replication/_prose.py)."""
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
        loaded = load.load_study(args.data, partial=not args.strict)
    except load.StudyDataError as exc:
        sys.exit(f"claims: cannot check the claims from {args.data}:\n{exc}")
    results = claims.evaluate(loaded, paper_claims.CLAIMS)
    csv_path = args.data / paths.CLAIMS.name
    n_base = tables.base_runs_present(args.data, loaded.grid)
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
    for name, text in texts.items():
        target = prose_targets(args.data)[name]
        if name in REPORT_PROSE:
            page = REPORT_PROSE[name]
            if page is None:
                sections.update_section(target, text, prose_markers(name))
            else:
                sections.update_page(page, text, prose_markers(name))
            continue
        if prose_markers(name)[0] not in target.read_text("utf-8"):
            sys.exit(f"claims: {target} lacks the markers of {name}")
        sections.update_section(target, text, prose_markers(name))
    sections.update_page("claims_v1", report_section(loaded, results, args.data, n_base),
                         MARKERS)
    sections.update_page("claims_v2_checks", report_section_v2(results_v2), MARKERS_V2)
    if args.data.resolve() == paths.PAPER_DATA.resolve() and loaded.complete:
        try:
            by_reading, per_reading = reading_results(args.data)
        except (load.StudyDataError, ValueError) as exc:
            sys.exit(f"claims: cannot load the readings under {args.data}/readings:\n{exc}")
        for name, reading_claims in per_reading.items():
            if name != "reference":
                atomic_write_text(paths.reading_data(name) / "claims_v2.csv",
                                  csv_text(reading_claims, version=2))
        analysis = noise_analysis(by_reading, per_reading, args.data / NULL_FILE)
        atomic_write_text(args.data / "robustness.csv", robustness_csv(per_reading, analysis))
        sections.update_section(paths.REPORT, answer_section(per_reading, analysis),
                                MARKERS_ANSWER)
        sections.update_page("robustness", robustness_section(by_reading, per_reading, analysis),
                             MARKERS_ROBUSTNESS)
        if loaded.grid.profile == "paper":
            readme = paths.REPO_ROOT / "README.md"
            if MARKERS_README[0] not in readme.read_text(encoding="utf-8"):
                sys.exit(f"claims: {readme} lacks the markers {MARKERS_README[0]}")
            sections.update_section(readme, readme_result(per_reading, analysis), MARKERS_README)
    sections.update_section(paths.REPORT, appendices_section(paths.REPORT), MARKERS_APPENDICES)
    counts = claim_tables.summary(results)
    print(f"wrote {csv_path} and {paths.REPORT} from {grid_progress(loaded, n_base)}: "
          + ", ".join(f"{v} {k}" for k, v in counts.items()))


if __name__ == "__main__":
    main()
