"""Which verdicts are the paper's and which are our reading's: claims version 2 under every reading.

A claim is **flipped** when some reading that has measured it gives it another verdict than its
comparison reading gives (``Reading.compare_with``: the reference, or the ``bf16`` reading for
readings run in bf16; the readings are named, and those that reverse it, between reproduced and
not reproduced), **not flipped** when every such reading gives the same verdict, and **untested**
while only the reference has measured it. A flip counts every verdict that differs, seed noise
included; which flips are reading effects beyond that noise is ``shipcolav.analysis.noise``'s rule
(docs/record/robustness_rule.md). A reading measures a claim only if the claim reads a case the
reading retrains: a claim about cases a reading reuses from the reference reads the same runs, which
tests nothing.

Pure functions over loaded studies (``load.load_reading``); ``replication/claims.py`` writes the
table into REPORT.md (``shipcolav.report.claim_tables.robustness_table``) and
data/robustness.csv, ``replication/forest.py`` draws the gains.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from shipcolav import paths, readings
from shipcolav.analysis import claims, load, study_statistics
from shipcolav.runs import results
from shipcolav.sim.cases import TARGET_CASES

NOT_FLIPPED, FLIPPED, UNTESTED = "not flipped", "flipped", "untested"
DECIDED = frozenset({"reproduced", "not reproduced"})
"""The verdicts that decide a claim; a flip between them is a reversal."""
UNMEASURED = frozenset({study_statistics.PENDING, study_statistics.NOT_RUN})
"""The verdicts of a claim a reading has not measured (yet: pending; ever: not run)."""


def readings_with_runs(root: Path | None = None) -> list[str]:
    """The reference, then every registered reading with at least one finished run under
    ``{root}/readings/{name}/runs`` (root: ``paths.PAPER_DATA``)."""
    root = paths.PAPER_DATA if root is None else Path(root)
    found = [readings.REFERENCE]
    for name in readings.READINGS:
        if any(readings.results_root(name, root).glob("runs/*/*/layers=*/seed=*/result.json")):
            found.append(name)
    return found


BASE_GOALS_REQUIRED = 9
"""A reading whose base network reaches the waypoint in its greedy episode for fewer than 9 of its
10 base seeds does not learn the base case (which the freeze requires of the reference,
docs/guide/decisions.md#findings-and-the-freeze), which is itself a finding."""


def base_goals(name: str, root: Path | None = None) -> tuple[int, int] | None:
    """(greedy goals, finished base runs) of the base runs reading ``name`` trains itself (the
    reference: its own); None for a reading that keeps the reference's base network, or has no
    finished base run yet."""
    if name != readings.REFERENCE and readings.READINGS[name].base == "reference":
        return None
    root = readings.results_root(name, paths.PAPER_DATA if root is None else root)
    found = sorted(root.glob(f"runs/base/baseline/layers=0/seed=*/{results.GREEDY_FILE}"))
    if not found:
        return None
    return sum(results.read_greedy(p).outcome == "goal" for p in found), len(found)


def run_hours(name: str, root: Path | None = None) -> tuple[float, int]:
    """(hours, runs): the summed ``wall_time_s`` of the runs reading ``name`` trained itself
    (the reference: its own), base runs included, cases it reuses not. One run at a time per core,
    so on 2 cores the wall time of a whole grid is about half of it."""
    root = readings.results_root(name, paths.PAPER_DATA if root is None else root)
    seconds, runs = run_seconds(root / "runs")
    return seconds / 3600.0, runs


def own_runs(name: str, loaded: load.Study, root: Path | None = None) -> tuple[int, int]:
    """(finished, expected): the runs reading ``name`` trains itself, base runs included, the
    cases it reuses from the reference not (``loaded``: its study, ``load.load_reading``)."""
    definition = readings.READINGS[name]
    seeds = len(loaded.grid.seeds)
    lines = [key for key in loaded.lines if key[0] in definition.cases]
    expected = len(lines) * seeds + (seeds if definition.base != "reference" else 0)
    return run_hours(name, root)[1], expected


def run_seconds(runs: Path) -> tuple[float, int]:
    """(seconds, runs): the summed ``wall_time_s`` (result.json: training, not the greedy
    evaluation or writing the result files) of the finished runs under the runs folder ``runs``."""
    found = sorted(Path(runs).glob(f"*/*/layers=*/seed=*/{results.RESULT_FILE}"))
    seconds = sum(float(json.loads(p.read_text(encoding="utf-8"))["wall_time_s"]) for p in found)
    return seconds, len(found)


def load_readings(names: Sequence[str], root: Path | None = None) -> dict[str, load.Study]:
    """Each reading's study (``load.load_reading``, partial: lines still training are missing,
    and the claims reading them pending)."""
    return {name: load.load_reading(name, partial=True, reference_root=root) for name in names}


@dataclass(frozen=True)
class Row:
    """One claim across the readings: its verdict in each, its class, who flips it, and who of
    those reverses it (between reproduced and not reproduced, not merely to or from
    inconclusive)."""

    claim_id: str
    verdicts: Mapping[str, str]
    klass: str
    flipped_by: tuple[str, ...]
    reversed_by: tuple[str, ...] = ()


def classify(results: Mapping[str, Sequence[claims.ClaimResult]]) -> list[Row]:
    """One ``Row`` per claim of the reference's results, in table order.

    Args:
        results: reading name -> that reading's evaluated claims (the same claims, same order);
            it must hold the reference.
    """
    by_reading = {name: {cr.claim.id: cr.verdict for cr in rs} for name, rs in results.items()}
    rows = []
    for cr in results[readings.REFERENCE]:
        cid = cr.claim.id
        verdicts = {name: by_reading[name][cid] for name in results}
        cases = claim_cases(cr.claim)
        flipped, reversed_, compared = [], [], 0
        for name, verdict in verdicts.items():
            if name == readings.REFERENCE or verdict in UNMEASURED:
                continue
            if not runs_cases(name, cases):
                continue  # it reads only cases the reading reuses: the same runs, not a test
            base = readings.READINGS[name].compare_with
            against = verdicts.get(base, study_statistics.PENDING)
            if against in UNMEASURED:
                continue
            compared += 1
            if verdict != against:
                flipped.append(name)
                if {verdict, against} == DECIDED:
                    reversed_.append(name)
        klass = FLIPPED if flipped else (NOT_FLIPPED if compared else UNTESTED)
        rows.append(Row(cid, verdicts, klass, tuple(flipped), tuple(reversed_)))
    return rows


def runs_cases(name: str, cases: set[str] | frozenset[str]) -> bool:
    """Whether reading ``name`` trains runs of its own in any of ``cases`` (the reference runs
    every case; any other reading reuses the reference's runs for the cases it leaves out)."""
    return name == readings.REFERENCE or bool(set(cases) & set(readings.READINGS[name].cases))


def claim_cases(claim: object) -> set[str]:
    """The target cases a claim's checks read (every case when it names no lines)."""
    cases = {ln.case for check in getattr(claim, "checks", ()) for ln in check.lines}
    return cases or set(TARGET_CASES)


def counts(rows: Sequence[Row]) -> dict[str, int]:
    """Claims per class."""
    return {k: sum(r.klass == k for r in rows) for k in (NOT_FLIPPED, FLIPPED, UNTESTED)}


@dataclass(frozen=True)
class Gain:
    """A line's gain over its case's baseline: AUC difference of the seed means, 95 % CI."""

    case: str
    method: str
    level: str
    estimate: float
    low: float
    high: float


def gains(loaded: load.Study) -> list[Gain]:
    """Every complete transfer line's AUC gain over its case's baseline (Welch, 95 % CI)."""
    out = []
    for case, method, level in loaded.runs:
        if method == "baseline" or (case, "baseline", "0") not in loaded.runs:
            continue
        contrast = study_statistics.compare(
            study_statistics.auc(loaded.rewards(case, method, level)),
            study_statistics.auc(loaded.rewards(case, "baseline", "0")))
        low, high = contrast.ci(0.95)
        out.append(Gain(case, method, level, float(contrast.estimate), float(low), float(high)))
    return out


def gain_rows(by_reading: Mapping[str, load.Study]) -> list[dict[str, object]]:
    """data/robustness_gains.csv's rows: reading, case, method, level, estimate, low, high."""
    return [{"reading": name, "case": g.case, "method": g.method, "level": g.level,
             "estimate": g.estimate, "ci_low": g.low, "ci_high": g.high}
            for name, loaded in by_reading.items() for g in gains(loaded)
            if np.isfinite(g.estimate)]
