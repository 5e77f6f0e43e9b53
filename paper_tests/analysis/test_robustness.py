"""The robustness table (``shipcolav.analysis.robustness``): classes worked by hand, and the stored
table and REPORT section recomputed from data/."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from _scripts import load_script
from shipcolav import paths, readings
from shipcolav.analysis import paper_claims, robustness
from shipcolav.report import claim_tables, sections


@dataclass(frozen=True)
class _Claim:
    id: str


@dataclass(frozen=True)
class _Result:
    claim: _Claim
    verdict: str


def _results(**verdicts: str) -> list[_Result]:
    return [_Result(_Claim(cid), v) for cid, v in verdicts.items()]


def test_a_claim_is_flipped_by_each_reading_that_changes_its_verdict_against_its_comparison(
        monkeypatch) -> None:
    ref = _results(a="reproduced", b="inconclusive", c="not reproduced", d="reproduced")
    head_on = _results(a="reproduced", b="reproduced", c="pending", d="reproduced")
    bf16 = _results(a="reproduced", b="inconclusive", c="not reproduced", d="inconclusive")
    change = ("x" * 30,)
    monkeypatch.setitem(readings.READINGS, "bf16", readings.Reading("bf16", "test only", change))
    monkeypatch.setitem(readings.READINGS, "in-bf16", readings.Reading(
        "in-bf16", "test only", change, compare_with="bf16"))
    later = _results(a="reproduced", b="inconclusive", c="not reproduced", d="reproduced")
    rows = {r.claim_id: r for r in robustness.classify(
        {"reference": ref, "head-on": head_on, "bf16": bf16, "in-bf16": later})}
    assert (rows["a"].klass, rows["a"].flipped_by) == ("not flipped", ())
    assert (rows["b"].klass, rows["b"].flipped_by) == ("flipped", ("head-on",))
    assert (rows["c"].klass, rows["c"].flipped_by) == ("not flipped", ())  # head-on's c: pending
    # d: bf16 flips it against the reference; in-bf16 is compared with bf16, and flips it back
    assert rows["d"].flipped_by == ("bf16", "in-bf16")
    assert rows["b"].reversed_by == rows["d"].reversed_by == ()  # to or from inconclusive
    reversed_ = robustness.classify({"reference": ref, "bf16": _results(
        a="not reproduced", b="inconclusive", c="reproduced", d="reproduced")})
    assert [r.reversed_by for r in reversed_] == [("bf16",), (), ("bf16",), ()]
    assert "flipped (by bf16; reversed by bf16)" in claim_tables.robustness_table(
        reversed_, ["reference", "bf16"])
    only_reference = robustness.classify({"reference": ref})
    assert {r.klass for r in only_reference} == {"untested"}
    # a claim a reading will never measure (it leaves out a case the claim reads) is no flip
    never = robustness.classify({"reference": ref, "bf16": _results(
        a="not run", b="inconclusive", c="not reproduced", d="reproduced")})
    assert (never[0].klass, never[0].flipped_by) == ("untested", ())


def test_a_claim_on_cases_a_reading_reuses_is_not_tested_by_it() -> None:
    """head-on retrains case 2 only: a case-1 claim keeps the reference's verdict there by
    construction (the same runs), so it stays untested; a case-2 claim is compared."""

    by_id = {c.id: c for c in paper_claims.CLAIMS_V2}
    case1, case2 = by_id["5.1.1-c"], by_id["5.1.2-c"]
    ref = [_Result(case1, "reproduced"), _Result(case2, "reproduced")]
    head_on = [_Result(case1, "reproduced"), _Result(case2, "reproduced")]
    rows = {r.claim_id: r.klass for r in robustness.classify(
        {"reference": ref, "head-on": head_on})}
    assert rows == {"5.1.1-c": "untested", "5.1.2-c": "not flipped"}


def test_runs_cases_names_the_readings_that_train_a_case() -> None:
    assert robustness.runs_cases(readings.REFERENCE, {"case2"})
    assert robustness.runs_cases("head-on", {"case1", "case2"})
    assert not robustness.runs_cases("head-on", {"case1", "case3"})
    assert robustness.runs_cases("template", {"case2", "case3"})  # since its extension
    assert robustness.runs_cases("template", {"case4"})


def _claims_script():
    return load_script("claims")


@pytest.mark.data
def test_the_stored_robustness_table_is_what_data_gives() -> None:
    """data/robustness.csv, REPORT.md's answer and its robustness appendix, recomputed from data/
    and data/readings/ (a reading still training counts its finished lines only, as the script)."""
    script = _claims_script()
    by_reading, per_reading = script.reading_results(paths.PAPER_DATA)
    # the nulls of flips (minutes) are read from data/robustness_null.json, which must hold the
    # digest of today's inputs; shipcolav.analysis.noise's tests check how they are computed
    analysis = script.noise_analysis(by_reading, per_reading,
                                     paths.PAPER_DATA / script.NULL_FILE, recompute=False)
    stored = (paths.PAPER_DATA / "robustness.csv").read_text(encoding="utf-8")
    assert stored == script.robustness_csv(per_reading, analysis), (
        "data/robustness.csv is stale: rerun python replication/claims.py")
    section = sections.block(paths.report_page("robustness"), script.MARKERS_ROBUSTNESS)
    assert section == sections.on_page(
        "robustness", script.robustness_section(by_reading, per_reading, analysis))
    assert sections.block(paths.REPORT, script.MARKERS_ANSWER) == script.answer_section(
        per_reading, analysis), "REPORT.md's answer is stale: rerun python replication/claims.py"
    begin, end = script.MARKERS_README
    readme = (paths.REPO_ROOT / "README.md").read_text(encoding="utf-8")
    result = readme.split(begin, 1)[1].split(end, 1)[0].strip("\n")
    assert result == script.readme_result(per_reading, analysis), (
        "README.md's Result is stale: rerun python replication/claims.py")
    # the Result's form: a table and at most 120 words of prose, which name every reading's
    # verdict of the central finding
    prose_lines = [line for line in result.splitlines() if not line.startswith("|")]
    assert len(" ".join(prose_lines).split()) <= 120
    central = prose_lines[-1].split(script.CENTRAL, 1)[1]
    assert all(f"`{name}`" in central for name in per_reading)


@pytest.mark.data
def test_the_stored_table_is_pending_only_where_template_s_cases_2_and_3_are_training() -> None:
    """Every reading but template is complete, so nothing of theirs is pending; template runs
    every case since its extension to cases 2 and 3, so no claim of it is "not run", and only the
    claims that read case 2 or case 3 may still be pending while those runs land."""
    import csv

    with open(paths.PAPER_DATA / "robustness.csv", newline="", encoding="utf-8") as f:
        rows = {r["claim_id"]: r for r in csv.DictReader(f)}
    assert rows
    assert readings.READINGS["template"].omitted == ()
    for claim in paper_claims.CLAIMS_V2:
        row = rows[claim.id]
        assert "not run" not in row.values(), claim.id
        for name in robustness.readings_with_runs():
            if name != "template":
                assert row[name] != "pending", (claim.id, name)
        if not robustness.claim_cases(claim) & {"case2", "case3"}:
            assert row["template"] != "pending", claim.id


@pytest.mark.data
def test_base_goals_count_each_reading_s_own_base_runs(tmp_path) -> None:
    import json
    import shutil

    assert robustness.base_goals("reference") == (10, 10)
    assert robustness.base_goals("bf16") == (9, 10)  # seed 8 collides (data/bf16_base.md)
    assert robustness.base_goals("head-on") is None  # it keeps the reference's base network
    line = "runs/base/baseline/layers=0"
    for seed, outcome in ((0, "goal"), (1, "collision")):
        source = paths.PAPER_DATA / line / f"seed={seed}" / "greedy.json"
        target = tmp_path / "readings" / "exploit-early" / line / f"seed={seed}" / "greedy.json"
        target.parent.mkdir(parents=True)
        shutil.copy(source, target)
        data = json.loads(target.read_text())
        target.write_text(json.dumps({**data, "outcome": outcome}))
    assert robustness.base_goals("exploit-early", tmp_path) == (1, 2)
    assert robustness.base_goals("schedule", tmp_path) is None  # no base run finished yet


@pytest.mark.data
def test_run_hours_sum_each_reading_s_own_runs(tmp_path) -> None:
    import json

    for rel, seconds in (("runs/case1/baseline/layers=0/seed=0", 1800.0),
                         ("runs/base/baseline/layers=0/seed=0", 900.0),
                         ("readings/head-on/runs/case2/baseline/layers=0/seed=0", 360.0)):
        run = tmp_path / rel
        run.mkdir(parents=True)
        (run / "result.json").write_text(json.dumps({"wall_time_s": seconds}))
    assert robustness.run_hours("reference", tmp_path) == (0.75, 2)
    assert robustness.run_hours("head-on", tmp_path) == (0.1, 1)
    assert robustness.run_hours("schedule", tmp_path) == (0.0, 0)
    hours, runs = robustness.run_hours("reference")
    assert runs == 410 and hours > 1.0  # the stored paper profile


@pytest.mark.data
def test_within_the_margin_follows_its_rule_on_the_stored_runs() -> None:
    """The column labelled "within the margin (not registered)", recomputed from the stored runs
    by its definition, here from each check's 90 % CI rather than through the verdict rule: an
    inconclusive claim is within the margin when every inconclusive check is a difference whose
    90 % CI lies inside ±margin, undecided otherwise (always where a trend check is
    inconclusive); REPORT's answer and README's counts say the same."""
    from shipcolav.analysis import claims, study_statistics
    from shipcolav.analysis.study_statistics import Contrast, Trend

    script = _claims_script()
    _, per_reading = script.reading_results(paths.PAPER_DATA)
    margin = study_statistics.EQUIVALENCE_MARGIN
    seen, status, verdict = set(), {}, {}
    for name, results in per_reading.items():
        for cr in results:
            status[(cr.claim.id, name)] = got = claims.margin_status(cr)
            verdict[(cr.claim.id, name)] = cr.verdict
            if cr.verdict != "inconclusive":
                assert got is None, (cr.claim.id, name)
                continue
            open_checks = [tr for tr in cr.checks if tr.verdict == "inconclusive"]
            inside = all(isinstance(tr.result, Contrast)
                         and -margin < tr.result.ci(0.90)[0] and tr.result.ci(0.90)[1] < margin
                         for tr in open_checks)
            assert got == (claims.WITHIN_MARGIN if inside else claims.UNDECIDED), (
                cr.claim.id, name)
            if any(isinstance(tr.result, Trend) for tr in open_checks):
                assert got == claims.UNDECIDED
                seen.add("trend")
            seen.add(got)
    assert {claims.WITHIN_MARGIN, claims.UNDECIDED, "trend"} <= seen  # the data hold all three
    names = list(per_reading)
    answer = sections.block(paths.REPORT, script.MARKERS_ANSWER).splitlines()
    header = next(ln for ln in answer if ln.startswith("| claim |"))
    assert header.rstrip(" |").endswith(claims.MARGIN_LABEL)
    rows = [ln.strip("| ").split(" | ") for ln in answer if ln.startswith("| 5")]
    assert len(rows) == len(per_reading[readings.REFERENCE])
    for cells in rows:
        claim_id, cell = cells[0], cells[-1] if len(cells) == len(names) + 3 else ""
        shown = dict(part.split(": ", 1) for part in cell.split("; ") if part)
        measured = [n for n in names if verdict[(claim_id, n)] != "not run"]
        for word, expected in (("within", claims.WITHIN_MARGIN),
                               ("undecided", claims.UNDECIDED)):
            listed = (measured if shown.get(word) == "all"
                      else shown.get(word, "").split(", ") if word in shown else [])
            assert [n for n in names if status[(claim_id, n)] == expected] == listed, (
                claim_id, word)
    readme = sections.block(paths.REPO_ROOT / "README.md", script.MARKERS_README).splitlines()
    head = next(ln for ln in readme if ln.startswith("| reading |")).strip("| ").split(" | ")
    column = head.index(claims.MARGIN_LABEL)
    for line in readme:
        if line.startswith("| `"):
            cells = line.strip("| ").split(" | ")
            name = cells[0].strip("`")
            assert int(cells[column]) == sum(status[(cr.claim.id, name)] == claims.WITHIN_MARGIN
                                             for cr in per_reading[name])
