"""The claims table of §5: complete, computed as defined, and in agreement with the stored runs.

``test_the_stored_claims_table_matches_the_stored_runs`` is the check of
docs/guide/decisions.md#findings-and-the-freeze (tests assert the table's verdicts against data/):
once data/runs holds a finished target-case run, data/claims.csv must exist and hold exactly the
verdicts recomputed from the runs, on whatever part of the grid is finished
(``load_study(partial=True)``: a claim needing an incomplete line is "pending"; a run still
training, without result.json, counts as missing, so a grid training in the background cannot make
the test flaky, only a run finishing can make the table stale).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from _fake_study import write_greedy, write_study
from _scripts import load_script
from shipcolav import architecture, paths
from shipcolav.analysis import claims, load, paper_claims, study_statistics
from shipcolav.report import claim_tables, sections
from shipcolav.sim.cases import TARGET_CASES

REPO = Path(__file__).resolve().parents[2]
SUBSECTIONS = ("5.1.1", "5.1.2", "5.2.1", "5.2.2")


# --- The table is complete ------------------------------------------------------------------------


def test_every_claim_names_its_section_sentence_and_checks():
    ids = [c.id for c in paper_claims.CLAIMS]
    assert len(ids) == len(set(ids)), "claim ids must be unique"
    for claim in paper_claims.CLAIMS:
        assert claim.section in paper_claims.SECTIONS, claim.id
        assert len(claim.sentence) > 20, claim.id
        assert claim.checks, claim.id
        for check in claim.checks:
            assert check.statistic in study_statistics.STATISTICS
            assert check.relation in (study_statistics.DIFFERENCE_RELATIONS
                                      + study_statistics.TREND_RELATIONS)
            for line in check.lines:
                assert line.case in TARGET_CASES, (claim.id, line)
                assert (line.method, line.level) in architecture.CONFIGURATIONS, (claim.id, line)


@pytest.mark.parametrize("bad", ["t", "5.1", "5.1-", "a.1-b", "-b", "5.1 -b"])
def test_a_claim_id_names_its_section_or_is_refused_in_one_line(bad):
    check = paper_claims.CLAIMS[0].checks[0]
    assert claims.Claim("5.1.1-b.case2", "s", (check,)).section == "5.1.1"
    with pytest.raises(ValueError, match=f"^claim id {re.escape(repr(bad))} is not a section"):
        claims.Claim(bad, "s", (check,))


def test_every_results_subsection_has_claims_and_every_case_is_tested():
    sections = {c.section for c in paper_claims.CLAIMS}
    assert set(SUBSECTIONS) <= sections
    lines = claims.required_lines(paper_claims.CLAIMS)
    assert {ln.case for ln in lines} == set(TARGET_CASES)
    for method in ("finetune", "feature_extraction"):
        for case in TARGET_CASES:
            assert any(ln.case == case and ln.method == method for ln in lines), (case, method)


def test_paired_sentences_of_the_paper_become_the_named_relations():
    by_id = {c.id: c for c in paper_claims.CLAIMS}
    assert [k.relation for k in by_id["5.1.1-b.case1"].checks] == ["increasing"]
    assert [k.relation for k in by_id["5.2.1-g"].checks] == ["decreasing"]
    assert {k.relation for k in by_id["5.2.1-e"].checks} == {"equivalent"}
    assert {k.relation for k in by_id["5.2.1-f"].checks} == {"not_greater"}
    assert by_id["5.1.2-g"].statistics == ("initial_mean",)
    assert by_id["5.2.2-e"].statistics == ("final_mean",)
    # 5.1.1-b excepts the whole network in case 1 (the sentence says so), not in case 2.
    assert len(by_id["5.1.1-b.case1"].checks[0].terms) == 4
    assert len(by_id["5.1.1-b.case2"].checks[0].terms) == 5


# --- Verdicts follow planted effects --------------------------------------------------------------

FT_CASE1 = {"0": 0.0, "1": 100.0, "2": 200.0, "3": 400.0, "4": 300.0, "4+2fc": 250.0}


def planted(sign: float):
    """Case 1 finetuning as §5.1.1 describes it (sign +1) or turned upside down (sign -1)."""

    def mean(case, method, level, episodes):
        value = FT_CASE1[level] if method in ("baseline", "finetune") else 0.0
        return np.full(episodes.shape, sign * value)

    return mean


def verdicts(root: Path) -> dict[str, str]:
    results = claims.evaluate(load.load_study(root), paper_claims.CLAIMS)
    return {r.claim.id: r.verdict for r in results}


def test_planted_effects_are_reproduced_and_their_opposites_are_not(tmp_path):
    as_paper = verdicts(write_study(tmp_path / "a", planted(+1.0), seeds=(0, 1, 2), episodes=5))
    opposite = verdicts(write_study(tmp_path / "b", planted(-1.0), seeds=(0, 1, 2), episodes=5))
    for claim_id in ("5.1.1-a.case1", "5.1.1-b.case1", "5.1.1-c", "5.1.1-d.case1",
                     "5.1.1-e.case1"):
        assert as_paper[claim_id] == "reproduced", claim_id
        assert opposite[claim_id] == "not reproduced", claim_id
    assert set(as_paper.values()) <= set(study_statistics.VERDICTS)


def test_noise_alone_is_inconclusive_or_equivalent(tmp_path):
    # Every line the same mean: no difference claim can be reproduced or refuted; equivalence
    # (within the margin, noise 10 over 3 seeds) is reproduced.
    loaded = load.load_study(write_study(tmp_path, seeds=(0, 1, 2), episodes=5))
    results = claims.evaluate(loaded, paper_claims.CLAIMS)
    for r in results:
        for check in r.checks:
            if check.check.relation in ("equivalent", "not_greater"):
                assert check.verdict == "reproduced", r.claim.id
            elif check.verdict != "inconclusive":
                # A chance result at alpha = 0.05 is possible but must then be significant.
                assert check.p_value < study_statistics.ALPHA, r.claim.id


def test_one_seed_decides_nothing(tmp_path):
    loaded = load.load_study(write_study(tmp_path, seeds=(0,), episodes=3))
    results = claims.evaluate(loaded, paper_claims.CLAIMS)
    assert {r.verdict for r in results} == {"inconclusive"}


# --- The report script ----------------------------------------------------------------------------


def test_the_report_script_writes_the_table_and_keeps_the_rest_of_the_report(tmp_path,
                                                                           monkeypatch):
    data = write_study(tmp_path / "data", planted(1.0), seeds=(0, 1), episodes=4,
                       profile="quick")
    write_greedy(data / "runs/case3/baseline/layers=0/seed=1", [(0, 0)], [[(0, 0)]], "goal")
    write_greedy(data / "runs/case3/baseline/layers=0/seed=0", [(0, 0)], [[(0, 0)]], "collision")
    report = tmp_path / "REPORT.md"
    report.write_text("# Report\n\nWritten by hand.\n")
    monkeypatch.setattr(paths, "REPORT", report)
    script = load_script("claims")
    script.main(["--data", str(data)])
    script.main(["--data", str(data)])  # a rerun replaces its section, nothing else
    assert report.read_text().startswith("# Report\n\nWritten by hand.\n")
    text = paths.report_page("claims_v1", report).read_text()  # its appendix, beside it
    assert text.count(script.MARKERS[0]) == 1 and text.count(script.MARKERS[1]) == 1
    assert "profile **quick**" in text and "2 seeds per configuration" in text
    assert "Not the paper profile" in text and "`abc123`" in text
    # what the runs cost, read from their result.json (the fake runs record 1 s each)
    assert "- **Compute**: the " in text and "case1: 20 runs, median 1 s" in text
    with open(data / "claims.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sum(len(c.checks) for c in paper_claims.CLAIMS)
    assert {r["claim_id"] for r in rows} == {c.id for c in paper_claims.CLAIMS}
    assert {r["check_verdict"] for r in rows} <= set(study_statistics.VERDICTS)
    assert all(r["section"] and r["sentence"] for r in rows)
    # where each line ends: the baseline's case-3 cell counts its one greedy goal of 2 seeds;
    # the other cells, whose runs have no greedy.json, say so rather than count 0 goals
    table = text.split("### Where each line ends", 1)[1].split(script.MARKERS[1])[0]
    baseline_row = next(ln for ln in table.splitlines() if ln.startswith("| baseline |"))
    assert baseline_row.count("no greedy rollout") == 3 and baseline_row.count("goal 1/2") == 1
    assert table.count("\n| ") == 1 + len(architecture.CONFIGURATIONS)  # header + one row each
    # the header lists every claim under its verdict, in the table's order
    result_line = next(ln for ln in text.splitlines() if ln.startswith("- **Result**"))
    for verdict in ("reproduced", "not reproduced", "inconclusive"):
        ids = list(dict.fromkeys(r["claim_id"] for r in rows if r["claim_verdict"] == verdict))
        assert (f"; {verdict}: {', '.join(ids)}" in result_line) == bool(ids), verdict


def test_the_report_script_strict_names_a_missing_run_and_fails(tmp_path, monkeypatch):
    data = write_study(tmp_path / "data", seeds=(0, 1), episodes=3, profile="quick")
    victim = data / "runs/case3/finetune/layers=4+2fc/seed=1/curve.csv"
    victim.unlink()
    monkeypatch.setattr(paths, "REPORT", tmp_path / "REPORT.md")
    with pytest.raises(SystemExit, match=r"case3/finetune/layers=4\+2fc/seed=1"):
        load_script("claims").main(["--data", str(data), "--strict"])
    assert not (data / "claims.csv").exists() and not (tmp_path / "REPORT.md").exists()


def test_the_report_script_refuses_a_foreign_run_even_on_a_partial_grid(tmp_path, monkeypatch):
    from _fake_study import write_run

    data = write_study(tmp_path / "data", seeds=(0, 1), episodes=3, cases=("case1",),
                       profile="quick")
    write_run(data, "case1", "finetune", "3", 1, [1.0] * 5)  # 5 episodes, the grid has 3
    monkeypatch.setattr(paths, "REPORT", tmp_path / "REPORT.md")
    with pytest.raises(SystemExit, match=r"finetune/layers=3/seed=1: 5 episodes"):
        load_script("claims").main(["--data", str(data)])
    assert not (data / "claims.csv").exists() and not (tmp_path / "REPORT.md").exists()


# --- A partial grid: claims that need a missing line are pending ---------------------------------


def partial_grid(root: Path) -> Path:
    """Case 1 complete (planted as §5.1.1 says), case 2 lacking two runs, cases 3-4 not started."""
    write_study(root, planted(+1.0), seeds=(0, 1, 2), episodes=5, cases=("case1", "case2"),
                profile="quick")
    (root / "runs/case2/finetune/layers=3/seed=0/result.json").unlink()  # still training
    victim = root / "runs/case2/feature_extraction/layers=4/seed=2"  # not started
    for f in victim.iterdir():
        f.unlink()
    victim.rmdir()
    return root


def test_claims_needing_a_missing_line_are_pending_the_others_are_measured(tmp_path):
    data = partial_grid(tmp_path)
    loaded = load.load_study(data, partial=True)
    results = {r.claim.id: r for r in claims.evaluate(loaded, paper_claims.CLAIMS)}
    verdict = {cid: r.verdict for cid, r in results.items()}
    # Case-1-only claims get their real verdicts, as without any missing run.
    for claim_id in ("5.1.1-a.case1", "5.1.1-b.case1", "5.1.1-c", "5.1.1-d.case1",
                     "5.1.1-e.case1"):
        assert verdict[claim_id] == "reproduced", claim_id
    # A case-2 claim whose lines are all complete is measured too: frozen 1-2 conv (0) are not
    # above finetuned 1-2 conv (100, 200).
    assert verdict["5.1.2-b"] == "not reproduced"
    # Any check reading case 2 finetuning 3 conv or feature extraction 4 conv is pending.
    for claim_id in ("5.1.1-a.case2", "5.1.1-b.case2", "5.1.1-d.case2", "5.1.1-e.case2",
                     "5.1-a", "5.1.2-a", "5.1.2-d", "5.1.2-i", "5.2.2-f"):
        assert verdict[claim_id] == "pending", claim_id
    # Cases 3 and 4 have no run at all.
    for cr in results.values():
        cases = {ln.case for check in cr.claim.checks for ln in check.lines}
        if cases & {"case3", "case4"}:
            assert cr.verdict == "pending", cr.claim.id
    # Within a pending claim the complete checks keep their measured verdicts.
    a2 = results["5.1.1-a.case2"]  # finetuning level > baseline, levels 1, 2, 3, 4, 4+2fc
    assert [c.verdict for c in a2.checks] == [
        "reproduced", "reproduced", "pending", "reproduced", "reproduced"]
    pending = a2.checks[2]
    assert (pending.runs_present, pending.runs_needed, pending.lines_missing) == (5, 6, 1)
    assert pending.result is None and pending.values == ()
    assert claim_tables.measured(pending) == ("pending: 5 of 6 needed runs in data/ "
                                        "(1 of 2 lines incomplete)")
    assert " vs " in claim_tables.measured(a2.checks[0])  # measured: about 100 vs about 0
    assert a2.checks[0].values[0] == pytest.approx(100.0, abs=15.0)
    counts = claim_tables.summary(list(results.values()))
    assert sum(counts.values()) == len(paper_claims.CLAIMS) and counts["pending"] > 0
    # A complete grid has nothing pending: the same claims, measured.
    complete = verdicts(write_study(tmp_path / "full", planted(+1.0), seeds=(0, 1, 2),
                                    episodes=5))
    assert "pending" not in complete.values()
    for claim_id in ("5.1.1-a.case1", "5.1.1-c", "5.1.2-b"):
        assert complete[claim_id] == verdict[claim_id]


def test_claims_reading_a_case_the_reading_leaves_out_are_not_run_not_pending(tmp_path):
    """A reading that omits cases (template: case2, case3) will never measure a claim reading
    them: "not run", which wins over pending; claims on the cases it runs are unaffected."""
    loaded = load.load_study(partial_grid(tmp_path), partial=True)
    omitting = dataclasses.replace(loaded, omitted=("case3",))
    before = {r.claim.id: r for r in claims.evaluate(loaded, paper_claims.CLAIMS_V2)}
    after = {r.claim.id: r for r in claims.evaluate(omitting, paper_claims.CLAIMS_V2)}
    for cid, cr in after.items():
        cases = {ln.case for check in cr.claim.checks for ln in check.lines}
        if "case3" in cases:
            assert cr.verdict == "not run", cid
        else:
            assert cr.verdict == before[cid].verdict, cid
    # A check reading a still-training case-2 line and the omitted case 3 (5.2.1-j compares the
    # two cases) is not run, never pending.
    both = [tr for cr in after.values() for tr in cr.checks
            if tr.verdict == "not run" and tr.lines_missing and
            {ln.case for ln in tr.check.lines} >= {"case2", "case3"}]
    assert both
    assert claim_tables.measured(both[0]) == "not run: its reading leaves out case3"
    assert claim_tables.summary(list(after.values()))["not run"] == sum(
        cr.verdict == "not run" for cr in after.values()) > 0
    assert study_statistics.combine(["pending", "not run", "reproduced"]) == "not run"


def test_the_report_script_writes_a_partial_grid_and_says_so(tmp_path, monkeypatch):
    data = partial_grid(tmp_path / "data")
    report = tmp_path / "REPORT.md"
    monkeypatch.setattr(paths, "REPORT", report)
    script = load_script("claims")
    script.main(["--data", str(data)])
    text = paths.report_page("claims_v1", report).read_text()
    # 4 cases x 10 configurations x 3 seeds, 58 finished; no base run in this fake data/.
    assert "58 of 123 runs (58 of 120 target-case runs: case1 30 of 30, case2 28 of 30, " \
           "case3 0 of 30, case4 0 of 30; 0 of 3 base-case runs) are in data/" in text
    assert "22 of 40 lines are not complete" in text
    assert "pending claims await the rest of the grid" in text
    assert "runs not yet in data/: the grid has not finished" in text
    with open(data / "claims.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sum(len(c.checks) for c in paper_claims.CLAIMS)
    by_check = {(r["claim_id"], r["check"]): r for r in rows}
    row = by_check[("5.1.1-a.case2", "3")]
    assert row["check_verdict"] == "pending" and row["claim_verdict"] == "pending"
    assert (row["runs_present"], row["runs_needed"]) == ("5", "6")
    assert row["estimate"] == row["p_value"] == row["value_a"] == ""
    row = by_check[("5.1.1-a.case1", "1")]
    assert row["check_verdict"] == "reproduced" and row["runs_present"] == row["runs_needed"]
    with pytest.raises(SystemExit, match=r"case2/finetune/layers=3/seed=0: no result.json"):
        script.main(["--data", str(data), "--strict"])


# --- The stored table against the stored runs -----------------------------------------------------


def _same_cell(stored: str, recomputed: object) -> bool:
    """A CSV cell as stored against its recomputed text: numbers within 1e-9 (relative), so a
    last-bit difference of another CPU's libm passes and any real change fails; text exactly."""
    text = "" if recomputed is None else str(recomputed)
    try:
        a, b = float(stored), float(text)
    except ValueError:
        return stored == text
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-9)


@pytest.mark.data
def test_the_stored_claims_table_matches_the_stored_runs_number_for_number():
    """data/claims.csv holds exactly what the stored runs give: every estimate, interval,
    p-value, value and verdict of every check (not only the verdicts), so a claim pointed at the
    wrong case or line, or a changed statistic, fails here. The committed paper grid must be
    there: a data/ without runs or without the table fails rather than passing empty."""
    rerun = "rerun python replication/claims.py (it reads data/runs, writes data/claims.csv)"
    assert any((paths.RUNS / case).exists() for case in TARGET_CASES), (
        f"{paths.RUNS} holds no target-case run: the paper grid is committed")
    assert paths.CLAIMS.exists(), f"{paths.CLAIMS} is missing: {rerun}"
    loaded = load.load_study(paths.DATA, partial=True)
    assert loaded.n_runs > 0
    recomputed = {(str(r["claim_id"]), str(r["check"])): r
                  for r in claim_tables.rows(claims.evaluate(loaded, paper_claims.CLAIMS))}
    with open(paths.CLAIMS, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == list(claim_tables.CSV_COLUMNS)
        stored = {(r["claim_id"], r["check"]): r for r in reader}
    assert set(stored) == set(recomputed), (
        f"checks only stored: {sorted(set(stored) - set(recomputed))[:5]}, only recomputed: "
        f"{sorted(set(recomputed) - set(stored))[:5]}: {rerun}")
    stale = [f"{cid} check {n} {column}: stored {stored[cid, n][column]!r}, runs give "
             f"{recomputed[cid, n][column]!r}"
             for cid, n in sorted(stored) for column in claim_tables.CSV_COLUMNS
             if not _same_cell(stored[cid, n][column], recomputed[cid, n][column])]
    assert not stale, (f"{paths.CLAIMS} disagrees with the {loaded.n_runs} finished target-case "
                       f"runs in {paths.RUNS} in {len(stale)} cell(s), e.g.\n  "
                       + "\n  ".join(stale[:8]) + f"\n{rerun}")


@pytest.mark.data
def test_report_md_holds_the_claims_section_the_stored_runs_give():
    """The generated part of REPORT.md's version-1 appendix (docs/report/claims_v1.md, between
    the markers) is what replication/claims.py writes from the stored runs now: header, claims
    table and where each line ends, character for character."""
    script = load_script("claims")
    loaded = load.load_study(paths.DATA, partial=True)
    results = claims.evaluate(loaded, paper_claims.CLAIMS)
    expected = sections.on_page("claims_v1", script.report_section(loaded, results, paths.DATA))
    section = sections.block(paths.report_page("claims_v1"), script.MARKERS)
    if section != expected:
        import difflib

        diff = "\n".join(list(difflib.unified_diff(section.splitlines(), expected.splitlines(),
                                                   "REPORT.md", "from data/", lineterm=""))[:30])
        pytest.fail(f"REPORT.md's claims section is stale; rerun python replication/claims.py\n"
                    f"{diff}")


@pytest.mark.data
@pytest.mark.parametrize("name", ["report_intro", "report_caveats", "results"])
def test_the_hand_written_prose_holds_the_tables_and_facts_the_stored_runs_give(name):
    """The hand-written paragraphs of REPORT.md and docs/ stand around tables made from the
    stored runs (``replication/_tables.py``) and a few facts of the grid, placed by
    ``replication/templates/{name}.md``; the file must hold the template rendered now."""
    script = load_script("claims")
    loaded = load.load_study(paths.DATA, partial=True)
    results = claims.evaluate(loaded, paper_claims.CLAIMS)
    target = script.prose_targets(paths.DATA)[name]
    expected = script.render_prose(name, loaded, results, paths.DATA)
    if script.REPORT_PROSE.get(name):  # an appendix: its links written for its folder
        expected = sections.on_page(script.REPORT_PROSE[name], expected)
    begin, end = script.prose_markers(name)
    text = target.read_text(encoding="utf-8")
    assert begin in text and end in text, f"{target.name} lacks the markers of {name}"
    block = text.split(begin, 1)[1].split(end, 1)[0].strip("\n")
    assert block == expected, (f"{target.name}'s {name} is stale: rerun python "
                               "replication/claims.py")


VERDICT_WORDS = re.compile(r"(?<![\"“*])\b(reproduced|inconclusive|pending|harmless)\b")
"""A verdict typed in a template's own words (quoted, it is the term)."""
COUNTS = re.compile(r"(?<![\w.-])\d+(?:[.,]\d+)*\s*"
                    r"(?:of \d|claims?\b|checks?\b|runs?\b|seeds?\b|h\b|%)")
"""A count, share or run time typed in a template's own words ("3 of 10", "38 claims", "44 %")."""


@pytest.mark.parametrize("name", ["report_intro", "report_caveats", "results"])
def test_the_templates_type_no_verdict_and_no_count(name):
    """A template's own words name a verdict only in quotes (the term, as in \"reproduced\"
    means), and type no count, share or run time: those come from a placeholder."""
    prose = load_script("_prose", register=True)
    template = (paths.REPO_ROOT / "replication" / "templates" / f"{name}.md").read_text("utf-8")
    words = prose.PLACEHOLDER.sub("", template)
    assert not VERDICT_WORDS.findall(words), VERDICT_WORDS.findall(words)
    allowed = {"90 %", "95 %", "20 %"}  # the rule's CI levels and the last-20 % statistic
    counts = [m.group(0) for m in COUNTS.finditer(words) if m.group(0) not in allowed]
    assert not counts, counts
    for used in prose.PLACEHOLDER.finditer(template):
        assert used.group(1) in {**prose.FACTS, **prose.TABLES}, used.group(0)
    assert len(prose.FACTS) <= 6


def test_the_verdict_words_and_counts_a_template_must_not_type_are_caught():
    assert VERDICT_WORDS.findall("so 5.1.1-a is not reproduced") == ["reproduced"]
    assert not VERDICT_WORDS.findall('What "reproduced" means')
    assert [m.group(0) for m in COUNTS.finditer("3 of 10 seeds, 38 claims, 8.7 h, 44 %")] == [
        "3 of 1", "38 claims", "8.7 h", "44 %"]
    assert not COUNTS.findall("Eq. 13, seed 0, case-1 runs, 4 conv + 2 fc, fig7.png, p < 0.05")


@pytest.mark.data
def test_a_placeholder_that_names_nothing_or_takes_arguments_is_an_error_naming_it():
    prose = load_script("_prose", register=True)
    tables = load_script("_tables", register=True)

    loaded = load.load_study(paths.DATA, partial=True)
    results = claims.evaluate(loaded, paper_claims.CLAIMS)
    ctx = prose.Context(loaded, results, paths.DATA)
    assert prose.render("over {{seeds}} seeds", ctx) == f"over {len(loaded.grid.seeds)} seeds"
    assert prose.render("{{verdicts}}", ctx).startswith("| verdict | claims | checks |")
    for bad, named in (("{{nonsense}}", "unknown placeholder"),
                       ("{{seeds 3}}", "takes no arguments"),
                       ("see {{verdicts}} here", "alone on its line"),
                       ("{{seeds", "malformed")):
        with pytest.raises(prose.ProseError, match=named):
            prose.render(bad, ctx)
    table = tables.checks_table(results, ["5.1.1-c:1"])
    assert "**5.1.1-c**" in table and "1 of 1" in table
    for specs, named in ((["9.9-z"], "9.9-z"), (["5.1.1-c:7"], "no check 7")):
        with pytest.raises(tables.TableError, match=named):
            tables.checks_table(results, specs)
    with pytest.raises(tables.TableError, match="case9"):
        tables.line_ends_table(loaded, [("case9", "baseline", "0")])


# --- Version 2 ------------------------------------------------------------------------------------


def test_version_2_keeps_version_1_and_names_real_claims():
    v1 = {c.id: c for c in paper_claims.CLAIMS}
    v2 = {c.id: c for c in paper_claims.CLAIMS_V2}
    assert set(v1) < set(v2), "version 2 extends version 1"
    revised = {cid for cid in v1 if dataclasses.replace(v2[cid], contradicts=(), overlaps=())
               != v1[cid]}
    assert revised == {"5.1.2-g", "5.2.2-a.case3", "5.2.2-a.case4"}
    for a, b, _ in (*paper_claims.CONTRADICTIONS, *paper_claims.OVERLAPS):
        assert a in v2 and b in v2, (a, b)
    assert v2["5.1.2-i"].contradicts == ("5.1.2-d",) and v2["5.1.2-d"].contradicts == ("5.1.2-i",)
    # 43 claims; 4 overlapping pairs make 39 independent results
    groups = claims.independent_groups(paper_claims.CLAIMS_V2)
    assert len(groups) == len(v2) - len(paper_claims.OVERLAPS)
    # the central finding reads the gain over the baseline in cases 2, 3 and 4, deeper levels only
    central = v2["5.2-a.finetune"]
    assert {ln.case for k in central.checks for ln in k.lines} == {"case2", "case3", "case4"}
    assert {ln.level for k in central.checks for ln in k.lines} == {"0", "3", "4", "4+2fc"}


@pytest.mark.data
def test_the_stored_version_2_table_matches_the_stored_runs_number_for_number():
    loaded = load.load_study(paths.DATA, partial=True)
    recomputed = {(r["claim_id"], r["check"]): r
                  for r in claim_tables.rows_v2(claims.evaluate(loaded, paper_claims.CLAIMS_V2))}
    path = paths.DATA / "claims_v2.csv"
    assert path.exists(), f"{path} is missing: rerun python replication/claims.py"
    with open(path, newline="", encoding="utf-8") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == list(claim_tables.CSV_COLUMNS_V2)
        stored = {(r["claim_id"], r["check"]): r for r in reader}
    assert set(stored) == set(recomputed)
    stale = [(key, column) for key in sorted(stored) for column in claim_tables.CSV_COLUMNS_V2
             if not _same_cell(stored[key][column], recomputed[key][column])]
    assert not stale, f"{path} is stale in {stale[:5]}: rerun python replication/claims.py"
    script = load_script("claims")
    section = sections.block(paths.report_page("claims_v2_checks"), script.MARKERS_V2)
    expected = script.report_section_v2(claims.evaluate(loaded, paper_claims.CLAIMS_V2))
    assert section == sections.on_page("claims_v2_checks", expected)


# --- Within the margin (not registered) ----------------------------------------------------------

A, B, C = (claims.Line("case1", "finetune", lv) for lv in ("1", "2", "3"))


def _claim_of(*checks: tuple[str, tuple], samples: dict) -> claims.ClaimResult:
    """A claim of the checks ``(relation, lines)`` measured on per-seed ``samples``
    (line -> array), its verdict combined as ``claims.evaluate`` combines it."""
    built = []
    for relation, lines in checks:
        terms = tuple(((1.0, ln),) for ln in lines)
        built.append(claims.Check("auc", relation, terms))
    measured = tuple(claims.evaluate_check(k, lambda ln, _stat: samples[ln]) for k in built)
    claim = claims.Claim("5.1-z", "constructed", tuple(built))
    return claims.ClaimResult(claim, measured,
                              study_statistics.combine(tr.verdict for tr in measured))


def test_within_the_margin_needs_every_inconclusive_check_shown_equivalent():
    """Inconclusive by the registered rule, then split: a difference whose 90 % CI lies inside
    ±100 is within the margin; a wide one, or any trend check, leaves the claim undecided; a
    decided claim has no such status."""
    rng = np.random.default_rng(0)
    tight = {A: 500 + rng.normal(0, 5, 10), B: 501 + rng.normal(0, 5, 10),
             C: 499 + rng.normal(0, 5, 10)}
    wide = {A: 500 + rng.normal(0, 300, 10), B: 500 + rng.normal(0, 300, 10), C: tight[C]}
    far = {A: tight[A] + 400, B: tight[B], C: tight[C]}

    close = _claim_of(("greater", (A, B)), samples=tight)
    assert close.verdict == "inconclusive" and claims.shown_equivalent(close.checks[0])
    assert claims.margin_status(close) == claims.WITHIN_MARGIN

    loose = _claim_of(("greater", (A, B)), samples=wide)
    assert loose.verdict == "inconclusive" and not claims.shown_equivalent(loose.checks[0])
    assert claims.margin_status(loose) == claims.UNDECIDED

    # a decided check beside an equivalent one: only the inconclusive checks are read
    mixed = _claim_of(("greater", (A, B)), ("greater", (A, C)), samples=far)
    assert [tr.verdict for tr in mixed.checks] == ["reproduced", "reproduced"]
    assert claims.margin_status(mixed) is None  # reproduced: no status
    half = _claim_of(("greater", (A, C)), ("greater", (B, C)), samples=far)
    assert [tr.verdict for tr in half.checks] == ["reproduced", "inconclusive"]
    assert claims.margin_status(half) == claims.WITHIN_MARGIN

    # a trend has no margin: flat levels, inconclusive, and still undecided
    trend = _claim_of(("greater", (A, B)), ("increasing", (A, B, C)), samples=tight)
    assert [tr.verdict for tr in trend.checks] == ["inconclusive", "inconclusive"]
    assert claims.shown_equivalent(trend.checks[0]) and not claims.shown_equivalent(
        trend.checks[1])
    assert claims.margin_status(trend) == claims.UNDECIDED

    # a claim the rule decides against has no status either
    against = _claim_of(("less", (A, B)), samples=far)
    assert against.verdict == "not reproduced" and claims.margin_status(against) is None


def test_the_margin_cell_names_the_readings_each_way():
    script = load_script("claims")
    rng = np.random.default_rng(1)
    tight = {A: 500 + rng.normal(0, 5, 10), B: 501 + rng.normal(0, 5, 10), C: np.zeros(10)}
    wide = {A: 500 + rng.normal(0, 300, 10), B: 500 + rng.normal(0, 300, 10), C: np.zeros(10)}
    far = {A: tight[A] + 400, B: tight[B], C: np.zeros(10)}
    within, undecided, decided = (_claim_of(("greater", (A, B)), samples=s)
                                  for s in (tight, wide, far))
    assert script.margin_cell({"r1": within, "r2": undecided, "r3": decided}) == (
        "within: r1; undecided: r2")
    assert script.margin_cell({"r1": within, "r2": within}) == "within: all"
    assert script.margin_cell({"r1": decided}) == ""


@pytest.mark.data
def test_report_is_the_answer_and_its_appendices_hold_the_rest():
    """REPORT.md holds the answer, the similarity verdicts, the key figures and the caveats in
    at most about 4,000 words; every detail section is an appendix page in docs/report/, each
    one of ``sections.APPENDICES``, linked from REPORT and linking back."""
    text = paths.REPORT.read_text(encoding="utf-8")
    assert len(text.split()) <= 4000
    script = load_script("claims")
    for markers in (script.MARKERS_ANSWER, script.prose_markers("report_caveats"),
                    script.MARKERS_APPENDICES):
        assert sections.block(paths.REPORT, markers)
    folder = paths.report_page("x").parent
    pages = {p.stem for p in folder.glob("*.md")}
    assert set(sections.APPENDICES) <= pages
    for name in sections.APPENDICES:
        assert "[REPORT.md](../../REPORT.md)" in paths.report_page(name).read_text("utf-8")
    for name in pages:  # every page there, the population study's included, linked from REPORT
        assert f"(docs/report/{name}.md)" in text, name
    for moved in (script.MARKERS, script.MARKERS_V2, script.MARKERS_ROBUSTNESS):
        assert moved[0] not in text  # a detail section lives in its appendix only
