"""The claims table of §5: complete, computed as defined, and in agreement with the stored runs.

``test_the_stored_claims_table_matches_the_stored_runs`` is the check SPEC asks for ("tests
assert the table's verdicts against the data in data/"): once data/runs holds a target-case run,
data/claims.csv must exist and hold exactly the verdicts recomputed from the runs; before that, no
claims table may exist at all.
"""

from __future__ import annotations

import csv
import importlib.util
from pathlib import Path

import numpy as np
import pytest

from _fake_study import write_study
from shipcolav import claims, paths, study

REPO = Path(__file__).resolve().parents[1]
SUBSECTIONS = ("5.1.1", "5.1.2", "5.2.1", "5.2.2")


# --- The table is complete ------------------------------------------------------------------------


def test_every_claim_names_its_section_sentence_and_checks():
    ids = [c.id for c in claims.CLAIMS]
    assert len(ids) == len(set(ids)), "claim ids must be unique"
    for claim in claims.CLAIMS:
        assert claim.section in claims.SECTIONS, claim.id
        assert claim.id.startswith(claim.section + "-"), claim.id
        assert len(claim.sentence) > 20, claim.id
        assert claim.checks, claim.id
        for check in claim.checks:
            assert check.statistic in study.STATISTICS
            assert check.relation in study.DIFFERENCE_RELATIONS + study.TREND_RELATIONS
            for line in check.lines:
                assert line.case in study.TARGET_CASES, (claim.id, line)
                assert (line.method, line.level) in study.CONFIGURATIONS, (claim.id, line)


def test_every_results_subsection_has_claims_and_every_case_is_tested():
    sections = {c.section for c in claims.CLAIMS}
    assert set(SUBSECTIONS) <= sections
    lines = claims.required_lines()
    assert {ln.case for ln in lines} == set(study.TARGET_CASES)
    for method in ("finetune", "feature_extraction"):
        for case in study.TARGET_CASES:
            assert any(ln.case == case and ln.method == method for ln in lines), (case, method)


def test_paired_sentences_of_the_paper_become_the_named_relations():
    by_id = {c.id: c for c in claims.CLAIMS}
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
    return {r.claim.id: r.verdict for r in claims.evaluate(study.load_study(root))}


def test_planted_effects_are_reproduced_and_their_opposites_are_not(tmp_path):
    as_paper = verdicts(write_study(tmp_path / "a", planted(+1.0), seeds=(0, 1, 2), episodes=5))
    opposite = verdicts(write_study(tmp_path / "b", planted(-1.0), seeds=(0, 1, 2), episodes=5))
    for claim_id in ("5.1.1-a.case1", "5.1.1-b.case1", "5.1.1-c", "5.1.1-d.case1",
                     "5.1.1-e.case1"):
        assert as_paper[claim_id] == "reproduced", claim_id
        assert opposite[claim_id] == "not reproduced", claim_id
    assert set(as_paper.values()) <= set(study.VERDICTS)


def test_noise_alone_is_inconclusive_or_equivalent(tmp_path):
    # Every line the same mean: no difference claim can be reproduced or refuted; equivalence
    # (within the margin, noise 10 over 3 seeds) is reproduced.
    results = claims.evaluate(study.load_study(write_study(tmp_path, seeds=(0, 1, 2),
                                                           episodes=5)))
    for r in results:
        for check in r.checks:
            if check.check.relation in ("equivalent", "not_greater"):
                assert check.verdict == "reproduced", r.claim.id
            elif check.verdict != "inconclusive":
                # A chance result at alpha = 0.05 is possible but must then be significant.
                assert check.p_value < study.ALPHA, r.claim.id


def test_one_seed_decides_nothing(tmp_path):
    results = claims.evaluate(study.load_study(write_study(tmp_path, seeds=(0,), episodes=3)))
    assert {r.verdict for r in results} == {"inconclusive"}


# --- The report script ----------------------------------------------------------------------------


def load_script(name: str):
    spec = importlib.util.spec_from_file_location(f"replication_{name}",
                                                  REPO / "replication" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_report_script_writes_the_table_and_keeps_the_rest_of_the_report(tmp_path,
                                                                           monkeypatch):
    data = write_study(tmp_path / "data", planted(1.0), seeds=(0, 1), episodes=4,
                       profile="quick")
    report = tmp_path / "REPORT.md"
    report.write_text("# Report\n\nWritten by hand.\n")
    monkeypatch.setattr(paths, "REPORT", report)
    script = load_script("claims")
    script.main(["--data", str(data)])
    script.main(["--data", str(data)])  # a rerun replaces its section, nothing else
    text = report.read_text()
    assert text.startswith("# Report\n\nWritten by hand.\n")
    assert text.count(script.MARKERS[0]) == 1 and text.count(script.MARKERS[1]) == 1
    assert "profile **quick**" in text and "2 seeds per configuration" in text
    assert "Not the paper profile" in text and "`abc123`" in text
    with open(data / "claims.csv", newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == sum(len(c.checks) for c in claims.CLAIMS)
    assert {r["claim_id"] for r in rows} == {c.id for c in claims.CLAIMS}
    assert {r["check_verdict"] for r in rows} <= set(study.VERDICTS)
    assert all(r["section"] and r["sentence"] for r in rows)


def test_the_report_script_names_a_missing_run_and_fails(tmp_path, monkeypatch):
    data = write_study(tmp_path / "data", seeds=(0, 1), episodes=3, profile="quick")
    victim = data / "runs/case3/finetune/layers=4+2fc/seed=1/curve.csv"
    victim.unlink()
    monkeypatch.setattr(paths, "REPORT", tmp_path / "REPORT.md")
    with pytest.raises(SystemExit, match=r"case3/finetune/layers=4\+2fc/seed=1"):
        load_script("claims").main(["--data", str(data)])
    assert not (data / "claims.csv").exists() and not (tmp_path / "REPORT.md").exists()


# --- The stored table against the stored runs -----------------------------------------------------


def read_verdicts(path: Path) -> dict[tuple[str, str], tuple[str, str]]:
    with open(path, newline="", encoding="utf-8") as f:
        return {(r["claim_id"], r["check"]): (r["check_verdict"], r["claim_verdict"])
                for r in csv.DictReader(f)}


def test_the_stored_claims_table_matches_the_stored_runs():
    target_runs = [paths.RUNS / case for case in study.TARGET_CASES]
    if not any(p.exists() for p in target_runs):
        assert not paths.CLAIMS.exists(), (
            f"{paths.CLAIMS} exists but {paths.RUNS} holds no target-case run it could come from"
        )
        return
    assert paths.CLAIMS.exists(), f"{paths.CLAIMS} missing: run python replication/claims.py"
    recomputed = {(r["claim_id"], r["check"]): (r["check_verdict"], r["claim_verdict"])
                  for r in claims.rows(claims.evaluate(study.load_study(paths.DATA)))}
    assert read_verdicts(paths.CLAIMS) == recomputed
