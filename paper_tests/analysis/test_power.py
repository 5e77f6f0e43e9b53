"""Power and the statistic as a sensitivity (``shipcolav.analysis.power``, docs/record/power.md):
seed counts against textbook cases and the rule itself, the 'never' of equivalence, the statistic
swap, the pre-registration of docs/record/thirty_seeds.md recomputed from data/, and the extra-seed
grid (tiny: six smoke runs of 2 episodes, about 15 s)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import stats

from _scripts import load_script
from shipcolav import cli, paths
from shipcolav.analysis import claims, load, paper_claims, power
from shipcolav.analysis.claims import Line
from shipcolav.analysis.study_statistics import ALPHA, Contrast, compare, verdict
from shipcolav.report import sections
from shipcolav.runs import atomic, results
from shipcolav.study import grid, grid_plan

# --- Seed counts ----------------------------------------------------------------------------------


@pytest.mark.parametrize("d, textbook", [(0.5, 64), (0.8, 26), (1.0, 17)])
def test_two_sample_counts_are_the_textbook_ones(d, textbook):
    """Cohen's d with equal SDs, two-sided alpha 0.05, 80 %: 64, 26, 17 per group (Cohen 1988,
    Table 2.4.1; statsmodels' TTestIndPower gives the same after rounding up)."""
    from statsmodels.stats.power import TTestIndPower

    decide, _ = power.contrast_seeds("greater", d, [1.0, 1.0], margin=math.inf)
    assert decide == textbook
    assert decide == math.ceil(TTestIndPower().solve_power(d, alpha=0.05, power=0.8))
    assert power.contrast_seeds("less", -d, [1.0, 1.0], margin=math.inf)[0] == textbook


def test_welch_count_holds_for_the_rule_itself():
    """Unequal SDs (1 and 3), effect 1.5: at the count, the rule's Welch test decides >= 80 % of
    simulated experiments; at half of it, clearly fewer."""
    decide, _ = power.contrast_seeds("greater", 1.5, [1.0, 9.0], margin=math.inf)
    rng = np.random.default_rng(0)

    def decided(n: int, reps: int = 4000) -> float:
        a = rng.normal(1.5, 1.0, (reps, n))
        b = rng.normal(0.0, 3.0, (reps, n))
        return float(np.mean(stats.ttest_ind(a, b, axis=1, equal_var=False).pvalue < ALPHA))

    assert decided(decide) >= 0.78
    assert decided(decide // 2) < 0.7


def test_tost_count_matches_the_hand_worked_one():
    """Effect 0, SD 1 per line, margin 0.5: by the normal formula n = 2 (z_0.95 + z_0.90)^2 /
    0.5^2 = 68.5; with the t quantiles a little more. Monte Carlo TOST at that n: >= 80 %."""
    hand = 2 * (stats.norm.ppf(0.95) + stats.norm.ppf(0.90)) ** 2 / 0.5**2
    decide, equivalent = power.contrast_seeds("equivalent", 0.0, [1.0, 1.0], margin=0.5)
    assert decide == equivalent and math.ceil(hand) <= equivalent <= math.ceil(hand) + 2
    rng = np.random.default_rng(1)
    shown = 0
    for _ in range(1000):
        c = compare(rng.normal(0, 1, equivalent), rng.normal(0, 1, equivalent))
        shown += verdict(c, "equivalent", margin=0.5) == "reproduced"
    assert shown / 1000 >= 0.78


def test_an_effect_outside_the_margin_never_shows_equivalence():
    for relation in ("equivalent", "greater", "not_greater"):
        decide, equivalent = power.contrast_seeds(relation, 150.0, [100.0**2, 100.0**2])
        assert equivalent == power.NEVER
        assert isinstance(decide, int)  # the other way it is decided: beyond the margin
    assert power.contrast_seeds("greater", 0.0, [1.0, 1.0])[0] == power.NEVER
    assert power.contrast_seeds("not_greater", 100.0, [1.0, 1.0])[0] == power.NEVER


def test_trend_count_is_fishers():
    """rho 0.3, one sample per level: N = ((z_0.975 + z_0.8) / atanh 0.3)^2 x 1.06 + 3."""
    hand = ((stats.norm.ppf(0.975) + stats.norm.ppf(0.8)) / math.atanh(0.3)) ** 2 * 1.06 + 3
    assert power.smallest_n(lambda n: power.trend_power(0.3, 1, n)) == math.ceil(hand)
    assert power.smallest_n(lambda n: power.trend_power(0.0, 4, n)) == power.NEVER


def test_largest_and_the_against_mark():
    assert power.largest([3, 40, 7]) == 40
    assert power.largest([3, power.NOT_DEFINED]) == power.NOT_DEFINED
    assert power.largest([power.NOT_DEFINED, power.NEVER, 2]) == power.NEVER
    low = Contrast(-10.0, 5.0, 18.0, (0.0, 10.0), (10, 10))  # one-sided p ~0.03, two-sided 0.06
    assert verdict(low, "greater") == "inconclusive"
    assert power._against(low, "greater", 100.0, ALPHA) == (True, True)
    assert power._against(low, "less", 100.0, ALPHA) == (False, False)
    flat = Contrast(-2.0, 5.0, 18.0, (0.0, 2.0), (10, 10))
    assert power._against(flat, "greater", 100.0, ALPHA) == (True, False)  # leans only


# --- The reference's counts and the registration --------------------------------------------------


@pytest.fixture(scope="module")
def reference():
    loaded = load.load_study(paths.PAPER_DATA)
    evaluated = claims.evaluate(loaded, paper_claims.CLAIMS_V2)
    return loaded, evaluated, power.claim_power(loaded, evaluated)


@pytest.mark.data
def test_every_inconclusive_claim_gets_its_counts(reference):
    _, evaluated, powers = reference
    assert [p.claim.id for p in powers] == [
        cr.claim.id for cr in evaluated if cr.verdict == "inconclusive"]
    for p in powers:
        assert p.undecided and all(c.verdict in ("reproduced", "inconclusive") for c in p.checks)
        trend = any(c.check.relation in ("increasing", "decreasing") for c in p.undecided)
        assert (p.equivalent in (power.NOT_DEFINED, power.NEVER)) or not trend


@pytest.mark.data
def test_the_registration_is_what_the_code_computes(reference):
    """docs/record/thirty_seeds.md, committed before its runs, is the script's output from data/."""
    script = load_script("power")
    _, _, powers = reference
    text = script.REGISTRATION.read_text(encoding="utf-8")
    ids, lines = script.read_registration(text)
    chosen = power.registered(powers, 30)
    assert ids == [p.claim.id for p in chosen]
    assert lines == claims.required_lines([p.claim for p in chosen])
    assert all(not p.against for p in chosen)
    assert text == script.registration_text(powers)


# --- The statistic as a sensitivity ---------------------------------------------------------------


def test_the_swap_changes_the_statistic_and_nothing_else():
    both = [c for c in paper_claims.CLAIMS_V2 if power.allows_both(c)]
    assert both
    for claim in both:
        swapped = power.with_other_statistic(claim)
        assert [c.statistic for c in swapped.checks] == [
            power.OTHER_STATISTIC[c.statistic] for c in claim.checks]
        assert [dataclasses.replace(c, statistic="auc") for c in swapped.checks] == [
            dataclasses.replace(c, statistic="auc") for c in claim.checks]
        assert dataclasses.replace(swapped, checks=claim.checks) == claim
        assert power.with_other_statistic(swapped) == claim
    by_id = {c.id: c for c in paper_claims.CLAIMS_V2}
    assert power.pinned_by(by_id["5.1.1-b.case1"]) == "auc"  # "converges faster"
    assert power.pinned_by(by_id["5.2.2-e"]) == "final_mean"  # "the lowest reward finally"
    assert not power.allows_both(by_id["5.1.2-g"])  # early_mean: no counterpart
    assert power.allows_both(by_id["5.2.1-b"])  # "performs best"


# --- The extra seeds ------------------------------------------------------------------------------

LINES = [("case1", "baseline", "0"), ("case1", "finetune", "1")]


def _tree(root):
    return sorted(p.relative_to(root) for p in (root / "runs").rglob("*") if p.is_file())


@pytest.mark.data
@pytest.mark.slow
def test_extra_seeds_extend_a_grid_without_touching_it(tmp_path, capsys):
    root = tmp_path / "r"
    profile = grid_plan.get_profile("smoke")  # 1 seed of 2 episodes: the 'grid' is seed 0
    for line in LINES:
        report = grid.run_one(grid_plan.RunSpec(*line, 0), profile, root, paths.BASE_CHECKPOINT)
        assert report["status"] == "done", report
    atomic.write_json(root / results.GRID_FILE, {"profile": dataclasses.asdict(profile),
                                                   "base_checkpoint": str(paths.BASE_CHECKPOINT)})
    configurations = tuple((m, lv) for _, m, lv in LINES)
    before = load.load_study(root, cases=("case1",), configurations=configurations)
    manifest, tree = (root / results.GRID_FILE).read_bytes(), _tree(root)
    argv = ["--profile", "smoke", "--out", str(root), "--jobs", "1", "--seeds", "1-2",
            "--lines", *(":".join(line) for line in LINES)]
    assert cli.main(["grid", *argv]) == 0
    assert "4 done, 0 skipped" in capsys.readouterr().out
    assert cli.main(["grid", *argv]) == 0  # resumed: every run finished, so skipped
    assert "0 done, 4 skipped" in capsys.readouterr().out
    after = load.load_study(root, cases=("case1",), configurations=configurations)
    assert (root / results.GRID_FILE).read_bytes() == manifest and _tree(root) == tree
    assert after.grid == before.grid and not after.ignored
    assert all(np.array_equal(after.curves[k], before.curves[k]) for k in before.curves)
    lines = [Line(*line) for line in LINES]
    base_config = paths.BASE_CHECKPOINT.parent / results.CONFIG_FILE
    three = power.thirty_seed_study(after, root, lines, (1, 2), base_config)
    assert three.grid.seeds == (0, 1, 2) and not three.missing
    for key in before.curves:
        assert three.curves[key].shape == (3, profile.episodes)
        assert np.array_equal(three.curves[key][:1], before.curves[key])
        assert [r.config["seed"] for r in three.runs[key]] == [0, 1, 2]
    four = power.thirty_seed_study(after, root, lines, (1, 2, 3), base_config)
    assert not four.curves and set(four.missing) == set(before.curves)  # never over fewer
    verdicts = claims.evaluate(four, [claims.Claim("5.1-t", "s", (claims.Check(
        "auc", "greater", (((1.0, lines[1]),), ((1.0, lines[0]),))),))])
    assert verdicts[0].verdict == "pending"


@pytest.mark.parametrize("extra, named", [
    (["--seeds", "0-2", "--lines", "case1:finetune:1"], "[0]"),
    (["--seeds", "1-2", "--lines", "case9:finetune:1"], "case9:finetune:1"),
    (["--seeds", "x", "--lines", "case1:finetune:1"], "'x'"),
    (["--seeds", "1-2", "--lines", "case1:finetune:1", "--reading", "base-per-seed"],
     "base-per-seed"),
])
def test_bad_extra_seed_arguments_are_refused_in_one_line(tmp_path, capsys, extra, named):
    root = tmp_path / "r"
    root.mkdir()
    atomic.write_json(root / results.GRID_FILE, {"profile": dataclasses.asdict(
        grid_plan.get_profile("smoke"))})
    assert cli.main(["grid", "--profile", "smoke", "--out", str(root), *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and named in err[0]
    assert not (root / power.EXTRA_SEEDS_DIR).exists()


# --- The stored study: the 30 seeds and REPORT ----------------------------------------------------


@pytest.mark.data
def test_thirty_seeds_read_seeds_0_to_29_of_the_registered_lines_or_are_pending():
    """Before the runs every registered claim is pending; after, each registered line holds the
    bf16 reading's seeds 0-9 unchanged and 20 more, and the 10-seed study is as it was."""
    script = load_script("power")
    ids, lines = script.read_registration(script.REGISTRATION.read_text(encoding="utf-8"))
    ten = load.load_reading(script.READING)
    assert ten.grid.seeds == tuple(range(10)) and not ten.ignored
    root = paths.reading_data(script.READING)
    thirty = power.thirty_seed_study(ten, root, lines, script.EXTRA_SEEDS,
                                     root / "base" / results.CONFIG_FILE)
    assert thirty.grid.seeds == tuple(range(30))
    for line in lines:
        key = (line.case, line.method, line.level)
        if key in thirty.missing:
            assert key not in thirty.curves
            continue
        assert thirty.curves[key].shape == (30, ten.grid.episodes)
        assert np.array_equal(thirty.curves[key][:10], ten.curves[key])
    by_id = {c.id: c for c in paper_claims.CLAIMS_V2}
    for cr in claims.evaluate(thirty, [by_id[i] for i in ids]):
        incomplete = any((ln.case, ln.method, ln.level) in thirty.missing
                         for ln in claims.required_lines([cr.claim]))
        assert (cr.verdict == "pending") == incomplete


@pytest.mark.data
@pytest.mark.slow
def test_report_sections_are_current():
    """REPORT's Power and Statistic sensitivity appendices are what replication/power.py writes
    from data/ now (rerun it when runs land)."""
    from shipcolav.analysis import robustness

    script = load_script("power")
    _, _, powers = script.reference_power()
    ids, lines = script.read_registration(script.REGISTRATION.read_text(encoding="utf-8"))
    by_reading = robustness.load_readings(robustness.readings_with_runs())
    per_reading = {n: claims.evaluate(s, paper_claims.CLAIMS_V2) for n, s in by_reading.items()}
    verdicts = {n: {cr.claim.id: cr.verdict for cr in r} for n, r in per_reading.items()}
    for page, markers, section in (
            ("power", script.MARKERS, script.power_section(powers, ids, lines, verdicts)),
            ("sensitivity", script.MARKERS_STATISTIC,
             script.statistic_section(per_reading, by_reading))):
        assert sections.block(paths.report_page(page), markers) == sections.on_page(page, section)


def test_the_stated_registration_commit_is_the_one_that_added_the_registration():
    """REGISTERED_IN is the commit that added docs/record/thirty_seeds.md and precedes every 30-seed
    run (checked where the clone has the history; a shallow clone cannot say, so the test skips)."""
    import subprocess

    script = load_script("power")

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(paths.REPO_ROOT), *args], capture_output=True,
                              text=True, check=False).stdout.strip()

    if git("rev-parse", "--is-shallow-repository") != "false":
        pytest.skip("no full git history here (a shallow clone or no git)")
    added = git("log", "--follow", "--diff-filter=A", "--format=%H", "--",  # through its move
                str(script.REGISTRATION)).split()
    assert added, "git names no commit adding docs/record/thirty_seeds.md"
    assert added[-1].startswith(script.REGISTERED_IN)
    first_run = git("log", "--diff-filter=A", "--format=%H", "--",
                    "data/readings/bf16/extra_seeds").split()
    assert first_run, "no 30-seed run is committed"
    is_ancestor = subprocess.run(["git", "-C", str(paths.REPO_ROOT), "merge-base",
                                  "--is-ancestor", added[-1], first_run[-1]], check=False)
    assert is_ancestor.returncode == 0
    assert added[-1] != first_run[-1]
