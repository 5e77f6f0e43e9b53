"""The rule of docs/record/robustness_rule.md (``shipcolav.analysis.noise``) on planted studies: a
reading equal to its comparison up to seed noise changes nothing, a planted shift is found, a
reversal is always a change, identical runs cancel; and data/robustness.csv's noise columns
recomputed from the stored runs (reading committed data). About 5 s."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest
from scipy import stats

from shipcolav import architecture, paths, readings
from shipcolav.analysis import claims, load, noise, paper_claims
from shipcolav.sim.cases import TARGET_CASES

SEEDS, EPISODES = 10, 20
LINES = [(case, m, lv) for case in TARGET_CASES for m, lv in architecture.CONFIGURATIONS]


def _mean(key: tuple[str, str, str]) -> float:
    """A planted mean reward per line: levels apart by 40 (in seed sd 30), so most claims are
    decided and none sits on a threshold."""
    case, method, level = key
    depth = 0 if method == "baseline" else 1 + architecture.CONFIGURATIONS.index((method, level))
    return 100.0 * TARGET_CASES.index(case) + 40.0 * depth


def _curves(seed: int, shift: dict | None = None) -> dict:
    """Per line ``(SEEDS, EPISODES)`` rewards: the planted mean, a per-seed offset of sd 30 and
    episode noise of sd 10, from ``numpy.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    out = {}
    for key in LINES:
        per_seed = _mean(key) + (shift or {}).get(key, 0.0) + 30.0 * rng.standard_normal(SEEDS)
        out[key] = per_seed[:, None] + 10.0 * rng.standard_normal((SEEDS, EPISODES))
    return out


def _study(curves: dict) -> load.Study:
    grid = load.Grid("fake", tuple(range(SEEDS)), EPISODES, "test")
    return load.Study(grid, curves, {k: () for k in curves}, {})


@pytest.fixture
def planted(monkeypatch):
    """A registered reading ``planted`` compared with the reference, retraining every case."""
    change = ("x" * 30,)
    monkeypatch.setitem(readings.READINGS, "planted", readings.Reading("planted", "test only",
                                                                      change))

    def analyse(reference: dict, reading: dict) -> noise.Analysis:
        by_reading = {"reference": _study(reference), "planted": _study(reading)}
        results = {n: claims.evaluate(s, paper_claims.CLAIMS_V2) for n, s in by_reading.items()}
        return noise.analyse(by_reading, results)

    return analyse


def test_the_verdicts_from_per_seed_statistics_are_claims_evaluate_s(planted) -> None:
    analysis = planted(_curves(0), _curves(1))
    pair = analysis.pairs["planted"]
    assert len(pair.claims) == len(paper_claims.CLAIMS_V2)
    assert noise.verdicts(pair.claims, pair.r) == dict(pair.verdicts_r)
    assert noise.verdicts(pair.claims, pair.c) == dict(pair.verdicts_c)
    assert {v for v in pair.verdicts_r.values()} >= {"reproduced", "not reproduced"}


def test_the_same_runs_in_another_seed_order_change_nothing(planted) -> None:
    reference = _curves(0)
    order = np.roll(np.arange(SEEDS), 1)  # no seed stays in its place
    analysis = planted(reference, {k: v[order] for k, v in reference.items()})
    pair = analysis.pairs["planted"]
    assert not any(m.any() for m in pair.shared.values())  # other seeds: not the same runs
    assert pair.observed_flips == 0
    assert all(ch.status == noise.SAME and not ch.significant for ch in analysis.changes["planted"])
    weights = {("case1", "finetune", "3"): 1.0, ("case1", "baseline", "0"): -1.0}
    assert noise.difference_test(pair, weights, "auc")[0] == pytest.approx(0.0, abs=1e-9)
    assert {k.klass for k in analysis.classes.values()} == {noise.ROBUST}


def test_a_reading_equal_up_to_seed_noise_changes_nothing(planted) -> None:
    analysis = planted(_curves(0), _curves(1))
    assert not [ch.claim_id for ch in analysis.changes["planted"] if ch.status == noise.CHANGED]
    null = noise.null_summary(analysis.pairs["planted"],
                              noise.null_flips(analysis.pairs["planted"], replicates=20))
    assert null.replicates == 20 and null.low <= null.mean <= null.high
    assert null.p > 0.05  # its flips are what two replicates of one reading give


def test_a_planted_shift_in_one_line_is_found(planted) -> None:
    line = ("case1", "finetune", "3")
    reference = _curves(0)
    shifted = {**reference, line: reference[line] + 150.0}  # every other run the same
    analysis = planted(reference, shifted)
    pair = analysis.pairs["planted"]
    assert [k for k, m in pair.shared.items() if not m.all()] == [line]
    reads = {c.id for c in paper_claims.CLAIMS_V2
             if any((ln.case, ln.method, ln.level) == line for k in c.checks for ln in k.lines)}
    found = analysis.changes["planted"]
    assert {ch.claim_id for ch in found if ch.status != noise.SAME} <= reads
    changed = [ch for ch in found if ch.status == noise.CHANGED]
    assert changed and all(ch.significant for ch in changed if not ch.reversed)
    assert not [ch for ch in found if ch.status == noise.WITHIN_NOISE]
    assert {k.claim_id for k in analysis.classes.values() if k.klass == noise.CHANGED} == {
        ch.claim_id for ch in changed}
    assert all(k.changed_by == ("planted",) for k in analysis.classes.values() if k.changed_by)
    assert noise.gain_changes(pair) == {k: k == line for k in noise.gain_changes(pair)}
    # the null resamples the one line that differs; the shared ones stay as they are
    null = noise.null_summary(pair, noise.null_flips(pair, replicates=20))
    assert null.mean < null.observed == len(changed)


def test_a_reversal_is_a_change_without_significance_and_a_soft_move_is_noise(planted) -> None:
    analysis = planted(_curves(0), _curves(0))  # identical: every run shared
    pair = analysis.pairs["planted"]
    a, b = pair.claims[0].id, pair.claims[1].id
    moved = dataclasses.replace(pair, verdicts_r={**pair.verdicts_r, a: "reproduced",
                                                  b: "inconclusive"},
                                verdicts_c={**pair.verdicts_c, a: "not reproduced",
                                            b: "reproduced"})
    status = {ch.claim_id: ch for ch in noise.changes(moved)}
    assert (status[a].status, status[a].significant) == (noise.CHANGED, ())
    assert (status[b].status, status[b].significant) == (noise.WITHIN_NOISE, ())


def test_identical_runs_cancel(planted) -> None:
    analysis = planted(_curves(0), _curves(0))
    pair = analysis.pairs["planted"]
    assert all(m.all() for m in pair.shared.values())
    found = analysis.changes["planted"]
    assert all(p == 1.0 for ch in found for p in ch.p_values)
    assert not any(ch.significant for ch in found)
    assert not any(noise.gain_changes(pair).values())
    assert set(noise.null_flips(pair, replicates=5)) == {0}  # one sample used for both


def test_the_difference_test_is_welch_on_the_runs_that_differ(planted) -> None:
    reference = _curves(0)
    other = _curves(1)
    line = ("case2", "baseline", "0")
    partly = {**reference, line: np.vstack([reference[line][:1], other[line][1:]])}
    pair = planted(reference, partly).pairs["planted"]
    assert pair.shared[line].tolist() == [True] + [False] * (SEEDS - 1)
    r, c = other[line][1:].mean(axis=1), reference[line][1:].mean(axis=1)
    d, p = noise.difference_test(pair, {line: 1.0}, "auc")
    assert d == pytest.approx((SEEDS - 1) / SEEDS * (r.mean() - c.mean()))
    assert p == pytest.approx(stats.ttest_ind(r, c, equal_var=False).pvalue)
    trend = next(k for c in paper_claims.CLAIMS_V2 for k in c.checks
                 if k.relation in ("increasing", "decreasing"))
    delta, p_trend = noise.trend_test(pair, trend, np.random.default_rng(0), resamples=50)
    if not {line} & {(ln.case, ln.method, ln.level) for ln in trend.lines}:
        assert (delta, p_trend) == (0.0, 1.0)  # its lines are all shared


def test_a_claim_is_changed_by_a_reading_robust_if_only_moved_within_noise_else_untested() -> None:
    def change(cid: str, status: str) -> noise.ClaimChange:
        return noise.ClaimChange(cid, "x", "y", (), (), status)

    found = noise.classes(["a", "b", "c"], {
        "bf16": [change("a", noise.SAME), change("b", noise.WITHIN_NOISE)],
        "schedule": [change("a", noise.CHANGED), change("b", noise.SAME)]})
    assert [(k.klass, k.changed_by, k.moved_by, k.label) for k in found] == [
        (noise.CHANGED, ("schedule",), (), "changed by schedule"),
        (noise.ROBUST, (), ("bf16",), "robust"),
        (noise.UNTESTED, (), (), "untested")]


@pytest.mark.data
def test_the_stored_noise_columns_are_what_the_stored_runs_give() -> None:
    """Reads committed data: data/robustness.csv's noise_class, changed_by and
    moved_within_noise_by, recomputed from data/ and data/readings/ (the nulls, minutes, are
    left out: test_robustness checks them against their inputs' digest)."""
    from shipcolav.analysis import robustness

    names = robustness.readings_with_runs()
    by_reading = robustness.load_readings(names)
    results = {n: claims.evaluate(s, paper_claims.CLAIMS_V2) for n, s in by_reading.items()}
    analysis = noise.analyse(by_reading, results)
    for pair in analysis.pairs.values():
        assert noise.verdicts(pair.claims, pair.r) == dict(pair.verdicts_r), pair.reading
    with open(paths.PAPER_DATA / "robustness.csv", newline="", encoding="utf-8") as f:
        stored = {row["claim_id"]: row for row in csv.DictReader(f)}
    assert list(stored) == list(analysis.classes)
    for cid, k in analysis.classes.items():
        row = stored[cid]
        assert (row["noise_class"], row["changed_by"], row["moved_within_noise_by"]) == (
            k.klass, " ".join(k.changed_by), " ".join(k.moved_by)), cid
