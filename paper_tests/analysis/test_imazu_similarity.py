"""The Imazu similarity study's analysis (docs/record/imazu_study.md) on planted studies: a planted
dependence of gain on similarity is found with the registered verdict, the bootstrap is
reproducible, a missing seed is reported and never replaced, and the undefined-normalisation rule
drops exactly the situations it names. No training but in the one slow test (the runner's tiny
profile, then the measures: about 15 s); each bootstrap of 400 resamples over 22 planted
situations takes 1-4 s, the study written to files (5 situations x 6 lines x 3 seeds) 2-3 s, once
per module."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from _fake_study import write_base, write_run
from _scripts import load_script
from shipcolav import paths
from shipcolav.analysis import cases_bootstrap as imazu_bootstrap
from shipcolav.analysis import estimates, imazu_similarity, load, similarity
from shipcolav.analysis import similarity_measures as sm
from shipcolav.analysis.imazu_similarity import (
    DEEP,
    SHALLOW,
    SITUATIONS,
    TRANSFER_LINES,
    Descriptors,
    Situation,
    SituationMeasures,
)
from shipcolav.report import sections
from shipcolav.runs import atomic, results
from shipcolav.runs.run_config import config_hash

REPS = 100
"""Resamples in these tests: enough for a planted effect to decide, a twentieth of the registered
2000 (the registered number is the default, checked apart)."""


def _descriptors(i: int) -> Descriptors:
    return Descriptors(ships=1 + i % 3, head_on=i % 2, give_way=1, stand_on=0, overtaking=0,
                       breaks_rule=i % 4 == 0, escape=i % 5 != 0, unavoidable=False)


def _measures(case: str, i: int, cka: np.ndarray, *, random_return: float = -900.0,
              scripted_return: float = 1200.0, zero_shot_return: float = 0.0
              ) -> SituationMeasures:
    seeds = range(1, cka.size + 1)
    return SituationMeasures(
        case=case, zero_shot_return=zero_shot_return, zero_shot_outcome="collision",
        random_return=random_return, scripted_return=scripted_return, scripted_policy="x",
        agreement={s: float(v) for s, v in zip(seeds, cka, strict=True)},
        cka={layer: {s: float(v) for s, v in zip(seeds, cka, strict=True)}
             for layer in sm.MEASURE_LAYERS},
        descriptors=_descriptors(i), n_frames=400)


def planted(slope: float, seed: int = 1, n: int = 22, noise: float = 30.0) -> list[Situation]:
    """``n`` situations with similarity (every measure) rising from 0.2 to 0.9 across them, a
    little seed jitter, and each deep line's gain ``slope * 1000 * similarity`` plus seed noise of
    sd ``noise``; the shallow control's gain is noise only."""
    rng = np.random.default_rng(seed)
    out = []
    for i, case in enumerate(SITUATIONS[:n]):
        level = 0.2 + 0.7 * i / (n - 1)
        cka = level + 0.01 * rng.standard_normal(5)
        base = rng.normal(0.0, noise, 5)
        lines = {}
        for line in TRANSFER_LINES:
            effect = slope * 1000.0 * level if line in DEEP else 0.0
            lines[line] = effect + rng.normal(0.0, noise, 5)
        m = _measures(case, i, cka, zero_shot_return=-900.0 + 2100.0 * level)
        out.append(Situation(case, m, base, {"agreement": cka,
                                             **{lay: cka for lay in sm.MEASURE_LAYERS}}, lines))
    return out


# --- The verdicts on planted dependences -----------------------------------------------------


def test_a_planted_positive_dependence_is_supported():
    result = imazu_bootstrap.run(planted(slope=1.0), reps=REPS)
    for measure in imazu_similarity.MEASURES:
        r = result.measures[measure]
        assert r.a.value > 0.8 and r.a.low > 0, (measure, r.a)
        assert r.a.verdict == estimates.SUPPORTED
        assert r.b.verdict == estimates.SUPPORTED, (measure, r.b)  # the control is flat


def test_a_planted_negative_dependence_is_contradicted():
    result = imazu_bootstrap.run(planted(slope=-1.0), reps=REPS)
    r = result.measures[imazu_similarity.PRIMARY]
    assert r.a.value < -0.8 and r.a.high < 0
    assert r.a.verdict == estimates.CONTRADICTED
    assert r.b.verdict == estimates.CONTRADICTED


def test_pure_noise_is_not_decided():
    result = imazu_bootstrap.run(planted(slope=0.0), reps=REPS)
    for measure in imazu_similarity.MEASURES:
        r = result.measures[measure]
        assert r.a.low < 0 < r.a.high, (measure, r.a)
        assert r.a.verdict == estimates.UNDECIDED
        assert r.b.verdict == estimates.UNDECIDED


def test_the_registered_bootstrap_is_the_default():
    assert (imazu_bootstrap.REPS, imazu_bootstrap.SEED) == (2000, 0)
    assert DEEP == (("finetune", "3"), ("finetune", "4+2fc"), ("feature_extraction", "3"),
                    ("feature_extraction", "4"))
    assert SHALLOW == ("finetune", "1") and imazu_similarity.N_RUNS == 660


def test_the_lines_are_the_runners():
    from shipcolav.study import imazu_study

    assert imazu_study.LINES == imazu_similarity.LINES
    assert imazu_study.PROFILES["registered"].seeds == imazu_similarity.SEEDS


# --- The statistic and the bootstrap ----------------------------------------------------------


def test_the_bootstrap_is_reproducible_and_its_seed_matters():
    sits = planted(slope=0.3, noise=200.0)
    first = imazu_bootstrap.run(sits, reps=20)
    assert first == imazu_bootstrap.run(sits, reps=20)
    other = imazu_bootstrap.run(sits, reps=20, seed=1)
    assert other.measures["cka"].a.value == first.measures["cka"].a.value  # the point: no draw
    assert other.measures["cka"].a.low != first.measures["cka"].a.low


def test_spearman_matches_the_packages_and_the_partial_correlation_by_hand():
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=22), rng.normal(size=22)
    assert imazu_bootstrap.spearman(x, y) == pytest.approx(sm.spearman(x, y), abs=1e-12)
    # with a constant covariate there is nothing to partial out: the partial rho is rho
    assert imazu_bootstrap.partial_spearman(x, y, np.ones(22)) == pytest.approx(
        sm.spearman(x, y), abs=1e-12)
    # the textbook formula on the rank correlations
    z = x + rng.normal(size=22)
    r_xy, r_xz, r_yz = sm.spearman(x, y), sm.spearman(x, z), sm.spearman(y, z)
    assert imazu_bootstrap.partial_spearman(x, y, z) == pytest.approx(
        (r_xy - r_xz * r_yz) / math.sqrt((1 - r_xz ** 2) * (1 - r_yz ** 2)), abs=1e-12)
    # x and y functions of z alone: given z nothing is left, undefined
    z = np.arange(10.0)
    assert math.isnan(imazu_bootstrap.partial_spearman(z ** 2, z ** 3, z))
    # two situations cannot give a rho
    assert math.isnan(imazu_bootstrap.spearman(np.array([1.0, 2.0]), np.array([2.0, 1.0])))


def test_the_partial_correlation_removes_a_planted_ease_effect():
    """Gain and similarity both driven by the baseline's level only: the raw rho is high, the
    partial one is not."""
    rng = np.random.default_rng(5)
    sits = []
    for i, case in enumerate(SITUATIONS):
        ease = rng.uniform(0, 1)
        cka = np.full(5, ease + 0.1 * rng.standard_normal())
        m = _measures(case, i, cka)
        base = np.full(5, -900.0 + 2100.0 * ease)  # normalised level = ease
        gain = 500.0 * ease + 50.0 * rng.standard_normal()
        lines = {ln: base + gain + rng.normal(0, 1, 5) for ln in TRANSFER_LINES}
        sits.append(Situation(case, m, base, {"agreement": cka,
                                              **{lay: cka for lay in sm.MEASURE_LAYERS}}, lines))
    r = imazu_bootstrap.run(sits, reps=50).measures["cka"]
    assert r.a.value > 0.6
    assert abs(r.partial_mean.value) < 0.3


# --- The rule for an undefined normalisation ---------------------------------------------------


def test_the_undefined_normalisation_drops_exactly_its_situations():
    sits = planted(slope=1.0)
    gaps = {2: 99.9, 7: 0.0, 11: -50.0, 15: 100.0}  # scripted - random; 100 itself is defined
    for i, gap in gaps.items():
        s = sits[i]
        m = _measures(s.case, i, s.base_similarity["agreement"], random_return=-900.0,
                      scripted_return=-900.0 + gap)
        sits[i] = Situation(s.case, m, s.base_auc, s.base_similarity, s.line_auc)
    dropped = {sits[i].case for i, gap in gaps.items() if gap < 100.0}
    assert {s.case for s in sits if not s.measures.normalisable} == dropped
    assert all(math.isnan(s.measures.zero_shot) for s in sits if s.case in dropped)
    result = imazu_bootstrap.run(sits, reps=20)
    for line in TRANSFER_LINES:
        assert result.measures["zero_shot"].rho[line].n == 22 - 3  # left out of the normalised one
        assert result.measures["cka"].rho[line].n == 22  # and of nothing else
    # the partial correlation (a normalised baseline level) runs on the other 19 only
    kept = [s for s in sits if s.case not in dropped]
    line = DEEP[0]
    pick = np.arange(5)
    by_hand = imazu_bootstrap.partial_spearman(
        np.array([s.similarity("cka", line, pick) for s in kept]),
        np.array([s.line_auc[line].mean() - s.base_auc.mean() for s in kept]),
        np.array([s.level(pick) for s in kept]))
    assert result.measures["cka"].partial[line].value == pytest.approx(by_hand, abs=1e-12)


# --- A planted study on disk: missing runs and networks, the script ----------------------------

GRID = load.Grid("test", (1, 2, 3), 4, "test")
FILE_CASES = SITUATIONS[:5]


def _write_study(root: Path) -> Path:
    """5 situations x 6 lines x 3 seeds of 4 episodes, planted positive, and similarity.json;
    returns the base network's config.json."""
    base = write_base(root / "base_net")
    rng = np.random.default_rng(0)
    situations = {}
    for i, case in enumerate(FILE_CASES):
        level = 0.2 + 0.15 * i
        for method, lv in imazu_similarity.LINES:
            effect = 1000.0 * level if (method, lv) in DEEP else 0.0
            for seed in GRID.seeds:
                write_run(root, case, method, lv, seed, effect + rng.normal(0, 5, 4))
        gap = 50.0 if i == 3 else 2000.0  # imazu-04: undefined normalisation
        baselines = {str(s): {"agreement": level, "cka": {lay: level + 0.01 * s
                                                           for lay in sm.MEASURE_LAYERS}}
                     for s in GRID.seeds if not (i == 1 and s == 2)}  # imazu-02 seed 2: none
        situations[case] = {
            "zero_shot": {"outcome": "collision", "return": -900.0 + gap * level},
            "random": {"mean": -900.0}, "scripted_best": "x",
            "scripted": {"x": {"return": -900.0 + gap}}, "baselines": baselines,
            "descriptors": _descriptors(i).__dict__,
            "probe": {"n_frames": 5 if i == 4 else 400}}
    atomic.write_json(root / imazu_similarity.MEASURES_FILE, {"situations": situations})
    return base / results.CONFIG_FILE


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> tuple[Path, Path]:
    """The planted study on disk, written once (root, the base network's config.json)."""
    root = tmp_path_factory.mktemp("imazu")
    return root, _write_study(root)


def _copy(written: tuple[Path, Path], to: Path) -> tuple[Path, Path]:
    root, base = written
    shutil.copytree(root, to / "study")
    return to / "study", to / "study" / base.relative_to(root)


def test_a_missing_seed_is_reported_missing_not_replaced(written, tmp_path):
    tmp_path, base = _copy(written, tmp_path)
    gone = results.run_dir(tmp_path, "imazu-03", "finetune", "3", 2)
    shutil.rmtree(gone)
    a = imazu_similarity.analyse(tmp_path, base, reps=20, grid=GRID)
    assert a.n_runs == 5 * 6 * 3 - 1 and a.n_expected == 22 * 6 * 3
    assert "imazu-03/finetune/layers=3/seed=2 (not started)" in a.missing
    assert "imazu-02/baseline/layers=0/seed=2 (network not measured)" in a.missing
    # the line with a lost seed has no gain there (not one made of the other seeds) ...
    assert ("imazu-03", "finetune", "3") not in a.gains
    assert ("imazu-03", "finetune", "4+2fc") in a.gains
    assert a.primary.measures["cka"].rho[("finetune", "3")].n == 4
    assert a.primary.measures["cka"].rho[("finetune", "4+2fc")].n == 5
    # ... and the baseline without a network: its similarity over the other two seeds
    s = next(s for s in a.situations if s.case == "imazu-02")
    assert s.similarity("cka", ("finetune", "1"), np.arange(3)) == pytest.approx(
        0.35 + 0.01 * (1 + 3) / 2)
    assert a.undefined == ("imazu-04",)
    assert a.primary.measures["zero_shot"].rho[("finetune", "3")].n == 3


def test_the_baseline_level_is_the_packages(written):
    tmp_path, base = written
    loaded = imazu_similarity.load_runs(tmp_path, base, GRID)
    s = next(s for s in imazu_similarity.situations(
        imazu_similarity.read_situations(tmp_path / imazu_similarity.MEASURES_FILE), loaded)
        if s.case == "imazu-01")
    m = s.measures
    assert s.level(np.arange(3)) == pytest.approx(similarity.baseline_level(
        None, loaded, "imazu-01", reference=(m.random_return, m.scripted_return)))


def test_a_foreign_run_is_refused(written, tmp_path):
    tmp_path, base = _copy(written, tmp_path)
    write_run(tmp_path, "imazu-01", "finetune", "3", 1, [0.0] * 4, base_hash="other")
    with pytest.raises(load.StudyDataError, match="transferred from a base"):
        imazu_similarity.analyse(tmp_path, base, reps=5, grid=GRID)


def test_unknown_situation_in_the_measures_is_one_line(tmp_path):
    path = tmp_path / imazu_similarity.MEASURES_FILE
    path.write_text(json.dumps({"situations": {"imazu-99": {}}}), encoding="utf-8")
    with pytest.raises(sm.MeasuresError, match="unknown situation 'imazu-99'"):
        imazu_similarity.read_situations(path)


def test_ranks_average_ties_as_scipy_does():
    from scipy import stats

    a = np.array([3.0, 1.0, 3.0, 2.0, 3.0, 1.0])
    assert imazu_bootstrap.ranks(a).tolist() == stats.rankdata(a).tolist()


# --- The script: REPORT's section, the figure, README's sentence --------------------------------

script = load_script("imazu_study")


def test_with_no_run_the_script_says_not_run_and_writes_no_figure(tmp_path):
    report, readme = tmp_path / "REPORT.md", tmp_path / "README.md"
    report.write_text("# Report\n\nkept\n", encoding="utf-8")
    assert script.main(["--data", str(tmp_path / "none"), "--figures", str(tmp_path / "fig"),
                        "--report", str(report), "--readme", str(readme)]) == 0
    text = report.read_text(encoding="utf-8")
    assert "kept" in text and script.REPORT_MARKERS[0] in text
    assert "Not run: 0 of 660 runs" in text
    page = paths.report_page(script.PAGE, report).read_text(encoding="utf-8")
    assert script.MARKERS[0] in page and "Not run: 0 of 660 runs" in page
    assert "is not run: 0 of 660 runs" in readme.read_text(encoding="utf-8")
    assert not (tmp_path / "fig").exists()


def test_the_section_and_sentence_carry_the_verdicts(written, tmp_path):
    root, base = written
    a = imazu_similarity.analyse(root, base, reps=20, grid=GRID)
    text = script.section(a)
    r = a.primary.measures["cka"]
    assert f"**{a.n_runs} of {a.n_expected} runs.**" in text
    assert not a.complete  # 90 of 396 runs of this grid: interim, every verdict pending
    assert f"**Interim: {a.n_runs} of {a.n_expected} runs, 5 of 22 situations.**" in text
    assert f"(a) mean deep rho {script.fmt_est(r.a)}: **pending**" in text
    assert f"**{r.a.verdict}**" not in text
    assert "Normalisation undefined (scripted - random below 100; left out of the zero-shot " \
           "measure and the partial correlation): imazu-04." in text
    assert "imazu-02/baseline/layers=0/seed=2 (network not measured)" in text
    assert "there are): imazu-05 (5)." in text
    for s in FILE_CASES:
        assert f"| {s} |" in text
    sentence = script.verdict_sentence(a)
    assert "under way: 90 of 396 runs, 5 of 22 situations measured" in sentence
    assert "**pending**" in sentence and f"**{r.a.verdict}**" not in sentence
    done = dataclasses.replace(a, n_runs=a.n_expected, missing=())  # as if every run were in
    assert done.complete
    text, sentence = script.section(done), script.verdict_sentence(done)
    assert "Interim" not in text and "pending" not in text + sentence
    assert f"(a) mean deep rho {script.fmt_est(r.a)}: **{r.a.verdict}**" in text
    assert f"is **{r.a.verdict}**" in sentence and f"is **{r.b.verdict}**" in sentence
    paper = [imazu_similarity.PaperPoint("case1", line, m, 0.5, 10.0)
             for line in TRANSFER_LINES for m in imazu_similarity.MEASURES]
    written_files = script.figure(a, paper, tmp_path)
    assert any(p.name == f"{script.FIGURE}.png" for p in written_files)


@pytest.mark.data
def test_report_and_readme_say_what_the_runs_give_now():
    """REPORT's verdicts, its appendix and README's sentence are what
    replication/imazu_study.py writes from data/imazu/ now (rerun it when runs land)."""
    from shipcolav.analysis import imazu_cpu_check

    if imazu_similarity.load_runs().n_runs == 0:
        section, sentence = script.not_run_texts()
        verdicts = script.report_verdicts(None)
    else:
        a = imazu_similarity.analyse()
        section = script.section(a, imazu_cpu_check.compare())
        sentence = script.verdict_sentence(a)
        verdicts = script.report_verdicts(a)
    readme = (paths.REPO_ROOT / "README.md").read_text(encoding="utf-8")
    assert sections.block(paths.report_page(script.PAGE), script.MARKERS) == sections.on_page(
        script.PAGE, section)
    assert sections.block(paths.REPORT, script.REPORT_MARKERS) == verdicts
    assert f"{script.README_MARKERS[0]}\n{sentence}\n{script.README_MARKERS[1]}" in readme


@pytest.mark.slow
def test_the_measures_are_made_from_the_networks_and_read_back(tmp_path, monkeypatch):
    """The runner's tiny profile (4 two-episode runs, seconds), then the measures of imazu-01:
    written as the analysis reads them, a greedy.json added to each run, and kept on a rerun.
    The study trains in bf16 (the ``bf16`` reading), so it needs a CPU with bf16 kernels."""
    from shipcolav.agent.bf16 import bf16_unavailable
    from shipcolav.study import cases_measures, imazu_measures, imazu_study

    if bf16_unavailable() is not None:
        pytest.skip(f"the Imazu study trains in bf16, and {bf16_unavailable()}")

    imazu_study.run(imazu_study.PROFILES["tiny"], tmp_path)
    imazu_measures.measure(tmp_path, imazu_study.BASE, ["imazu-01"])  # 2 of 30 runs: waits
    assert not (tmp_path / imazu_similarity.MEASURES_FILE).exists()
    assert imazu_measures.complete_runs("imazu-01", tmp_path) == 2
    imazu_measures.measure(tmp_path, imazu_study.BASE, ["imazu-01"], partial=True)
    m = imazu_similarity.read_situations(tmp_path / imazu_similarity.MEASURES_FILE)["imazu-01"]
    assert m.seeds == (1,) and m.n_frames == 400
    assert 0.0 <= m.agreement[1] <= 1.0 and all(0.0 <= m.cka[lay][1] <= 1.0 + 1e-9
                                                for lay in sm.MEASURE_LAYERS)
    assert m.descriptors == imazu_similarity.read_descriptors()["imazu-01"]
    assert m.normalisable and m.scripted_return > m.random_return
    for method, level in (("baseline", "0"), ("finetune", "3")):
        assert (results.run_dir(tmp_path, "imazu-01", method, level, 1)
                / results.GREEDY_FILE).is_file()

    def again(*args, **kwargs):
        raise AssertionError("a situation measured over the same networks was measured again")

    monkeypatch.setattr(cases_measures, "measure_situation", again)
    imazu_measures.measure(tmp_path, imazu_study.BASE, ["imazu-01"], partial=True)


@pytest.mark.data
def test_the_descriptors_are_the_registered_ones():
    """The task descriptors come from data/imazu.json as committed in df0e424, before the
    registration (checked where the clone has that commit)."""
    import subprocess

    from shipcolav import paths

    shown = subprocess.run(["git", "-C", str(paths.REPO_ROOT), "show", "df0e424:data/imazu.json"],
                           capture_output=True, text=True, check=False)
    if shown.returncode != 0:
        pytest.skip("no full git history here (a shallow clone or no git)")
    registered = {row["case"]: Descriptors.of_row(row) for row in json.loads(shown.stdout)}
    assert imazu_similarity.read_descriptors() == registered
    assert sum(d.escape for d in registered.values()) == 13
    assert sum(d.breaks_rule for d in registered.values()) == 22 - 9


def _stored_study_runs() -> list[Path]:
    from shipcolav import paths

    return sorted((paths.PAPER_DATA / "imazu" / "runs").glob("*/*/layers=*/seed=*"))


@pytest.mark.data
def test_every_stored_run_of_the_study_is_a_registered_one():
    """Each run under data/imazu/runs is one the registered profile plans, with the
    configuration hash the runner gives it now, trained from a clean tree; none is foreign."""
    from shipcolav.study import imazu_study

    assert len(imazu_study.prepared_plan(imazu_study.PROFILES["registered"])) == 660
    wrong = _unplanned(_stored_study_runs(), "registered")
    assert not wrong, "\n".join(wrong)


def _unplanned(directories: list[Path], profile: str) -> list[str]:
    """What is wrong, run by run, with each stored run of ``directories`` that is not one
    ``profile`` plans, with the hash the runner gives it now, from a clean tree, complete."""
    from shipcolav.study import imazu_study

    plan = {results.run_dir(Path("."), c.case, c.method, c.level, c.seed): c
            for c in imazu_study.prepared_plan(imazu_study.PROFILES[profile])}
    out = []
    for directory in directories:
        key = directory.relative_to(directory.parents[4])
        config = json.loads((directory / results.CONFIG_FILE).read_text(encoding="utf-8"))
        if key not in plan:
            out.append(f"{key}: not a run of the {profile} profile")
        elif config["config_hash"] != config_hash(plan[key]) or config["git_dirty"]:
            out.append(f"{key}: hash {config['config_hash']}, dirty {config['git_dirty']}")
        elif not results.is_complete(directory):
            out.append(f"{key}: not complete")
    return out


@pytest.mark.data
def test_the_registration_precedes_every_run_of_the_study():
    """The commit that added docs/record/imazu_study.md is an ancestor of (and not) every commit
    that trained a stored run of the study (checked where the clone has the history)."""
    import subprocess

    from shipcolav import paths

    def git(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run(["git", "-C", str(paths.REPO_ROOT), *args], capture_output=True,
                              text=True, check=False)

    if git("rev-parse", "--is-shallow-repository").stdout.strip() != "false":
        pytest.skip("no full git history here (a shallow clone or no git)")
    added = git("log", "--follow", "--diff-filter=A", "--format=%H", "--",
                "docs/record/imazu_study.md")  # --follow: through the move into record/
    registration = added.stdout.split()[-1]
    assert registration.startswith("8ffd6b5")
    commits = {json.loads((d / results.CONFIG_FILE).read_text(encoding="utf-8"))["git_commit"]
               for d in _stored_study_runs()}
    for commit in commits:
        assert commit != registration
        assert git("merge-base", "--is-ancestor", registration, commit).returncode == 0, commit


# --- Two CPUs (docs/record/imazu_study_cpu.md): which made what, the sensitivity and the check ----

XEON = {"model": "Xeon", "flags": ["avx2", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16"]}
EPYC = {"model": "EPYC", "flags": ["avx2", "avx512f", "avx512_bf16"]}


def _made_on(root: Path, cases: tuple[str, ...], cpu: dict) -> None:
    """Rewrite the CPU that the runs of ``cases`` under ``root`` record."""
    for case in cases:
        for path in (root / "runs" / case).glob("*/layers=*/seed=*/" + results.CONFIG_FILE):
            record = json.loads(path.read_text(encoding="utf-8"))
            record["cpu"] = cpu
            path.write_text(json.dumps(record), encoding="utf-8")


def test_the_cpu_label_names_the_model_and_its_bf16_kernels():
    from shipcolav.runs import provenance

    assert provenance.cpu_label(XEON) == "Xeon (AMX-BF16)"
    assert provenance.cpu_label(EPYC) == "EPYC (AVX512-BF16)"
    assert provenance.cpu_label({"model": None, "flags": ["avx2"]}) == \
        "unknown CPU (no bf16 kernels)"
    assert provenance.cpu_label(None) == "not recorded"


def test_situations_on_two_cpus_get_the_registered_one_cpu_sensitivity(written, tmp_path):
    root, base = _copy(written, tmp_path)
    _made_on(root, FILE_CASES, XEON)
    one = imazu_similarity.analyse(root, base, reps=30, grid=GRID)
    from shipcolav.analysis import imazu_cpu_check

    assert set(one.cpus.values()) == {("Xeon (AMX-BF16)",)}
    assert imazu_cpu_check.one_cpu_sensitivity(one) is None
    _made_on(root, FILE_CASES[3:], EPYC)
    two = imazu_similarity.analyse(root, base, reps=30, grid=GRID)
    assert imazu_cpu_check.first_cpu(two) == "Xeon (AMX-BF16)"
    assert two.cpus["imazu-04"] == ("EPYC (AVX512-BF16)",)
    sensitivity = imazu_cpu_check.one_cpu_sensitivity(two)
    assert tuple(sensitivity.situations) == FILE_CASES[:3]
    alone = imazu_bootstrap.run([s for s in two.situations if s.case in FILE_CASES[:3]], 30, 0)
    assert sensitivity.measures["cka"].a == alone.measures["cka"].a
    assert two.primary.measures["cka"].a == one.primary.measures["cka"].a  # all 5 still in
    text = script.section(two)
    assert ("EPYC (AVX512-BF16): imazu-04, imazu-05 (2 situations)" in text
            and "On the 3 situations made on Xeon (AMX-BF16) alone:" in text)
    done = dataclasses.replace(two, n_runs=two.n_expected, missing=())
    assert "Its runs were made on two CPUs" in script.verdict_sentence(done)
    assert "two CPUs" not in script.verdict_sentence(
        dataclasses.replace(one, n_runs=one.n_expected, missing=()))


def _check_root(written: tuple[Path, Path], to: Path) -> tuple[Path, Path, Path]:
    """The planted study (on the Xeon) and imazu-01 retrained on the EPYC: the same runs but the
    baseline's seed 2, whose rewards are 100 higher; returns (study, check, base config)."""
    from shipcolav.analysis import imazu_cpu_check

    study, base = _copy(written, to)
    _made_on(study, FILE_CASES, XEON)
    check = to / "check"
    shutil.copytree(study / "runs" / imazu_cpu_check.CASE, check / "runs" / imazu_cpu_check.CASE)
    shutil.copy(study / imazu_similarity.MEASURES_FILE, check / imazu_similarity.MEASURES_FILE)
    shifted = results.load_run(results.run_dir(study, "imazu-01", "baseline", "0", 2))
    write_run(check, "imazu-01", "baseline", "0", 2, shifted.curve["reward"] + 100.0)
    _made_on(check, (imazu_cpu_check.CASE,), EPYC)
    return study, check, base


def test_the_cpu_check_compares_the_situation_seed_by_seed(written, tmp_path):
    from shipcolav.analysis import imazu_cpu_check

    study, check, base = _check_root(written, tmp_path)
    c = imazu_cpu_check.compare(study, check, base, GRID)
    assert c.complete and c.n_runs == c.n_expected == 6 * 3
    assert c.study_cpus == ("Xeon (AMX-BF16)",) and c.check_cpus == ("EPYC (AVX512-BF16)",)
    by = {lc.line: lc for lc in c.lines}
    base_line = by[imazu_similarity.BASELINE]
    assert base_line.difference.value == pytest.approx(100.0 / 3)
    assert base_line.same_curve == 2
    assert all(by[line].same_curve == 3 and by[line].difference.value == 0.0
               for line in TRANSFER_LINES)
    for study_gain, check_gain in c.gains().values():
        assert check_gain == pytest.approx(study_gain - 100.0 / 3)
    assert c.similarity["cka"][SHALLOW][0] == c.similarity["cka"][SHALLOW][1]
    text = "\n".join(script.cpu_section(imazu_similarity.analyse(study, base, reps=5,
                                                                 grid=GRID), c))
    assert "**The check: imazu-01 retrained on EPYC (AVX512-BF16)** (18 of 18 runs" in text
    assert "| baseline | " in text or "| Baseline | " in text


def test_an_unfinished_cpu_check_shows_no_comparison(written, tmp_path):
    from shipcolav.analysis import imazu_cpu_check

    study, check, base = _check_root(written, tmp_path)
    assert imazu_cpu_check.compare(study, tmp_path / "none", base, GRID) is None
    shutil.rmtree(results.run_dir(check, "imazu-01", "finetune", "3", 1))
    c = imazu_cpu_check.compare(study, check, base, GRID)
    assert not c.complete and c.n_runs == 17 and c.lines == ()
    text = "\n".join(script.cpu_section(imazu_similarity.analyse(study, base, reps=5,
                                                                 grid=GRID), c))
    assert "(17 of 18 runs" in text and "shown once all of its runs are in" in text


def test_the_cpu_check_profile_is_the_registered_runs_of_its_situation():
    from shipcolav.analysis import imazu_cpu_check
    from shipcolav.study import imazu_study

    check = imazu_study.prepared_plan(imazu_study.PROFILES["cpu_check"])
    registered = [c for c in imazu_study.prepared_plan(imazu_study.PROFILES["registered"])
                  if c.case == imazu_cpu_check.CASE]
    assert len(check) == 30
    assert [config_hash(c) for c in check] == [config_hash(c) for c in registered]


@pytest.mark.data
def test_every_stored_run_of_the_cpu_check_is_a_registered_one_made_on_another_cpu():
    """Each run under data/imazu/cpu_check is one of the registered study's, trained from a clean
    tree, on another CPU's bf16 kernels than the study's run of the same name
    (docs/record/imazu_study_cpu.md)."""
    from shipcolav import paths
    from shipcolav.analysis import imazu_cpu_check
    from shipcolav.runs import provenance

    stored = sorted((paths.PAPER_DATA / "imazu" / "cpu_check" / "runs").glob(
        "*/*/layers=*/seed=*"))
    wrong = _unplanned(stored, "cpu_check")
    for directory in stored:
        key = directory.relative_to(directory.parents[4])
        mine = json.loads((directory / results.CONFIG_FILE).read_text(encoding="utf-8"))
        study = paths.PAPER_DATA / "imazu" / key / results.CONFIG_FILE
        theirs = json.loads(study.read_text(encoding="utf-8"))
        if provenance.bf16_kernels(mine.get("cpu")) == provenance.bf16_kernels(theirs.get("cpu")):
            wrong.append(f"{key}: made on the same kernels as the study's run")
    assert not wrong, "\n".join(wrong)
    assert imazu_cpu_check.CASE == "imazu-01"
