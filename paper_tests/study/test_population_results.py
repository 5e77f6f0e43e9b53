"""The population study's results writer (replication/population_study.py) and the (b) rule with
its equivalence bound: on no data it says "not run"; on a real analysis with the bound and groups
(the stored Imazu study's runs, read as if they were a population) it writes the page, the
sentence and the figure from the numbers in analysis.json."""

from __future__ import annotations

import math
import sys

import pytest

from shipcolav import paths
from shipcolav.analysis import estimates
from shipcolav.analysis.estimates import NO_DEPENDENCE, SMALLER, verdict_with_bound

sys.path.insert(0, str(paths.REPO_ROOT / "replication"))
import population_study as writer  # noqa: E402

sys.path.pop(0)


@pytest.mark.parametrize("interval, interval90, expected", [
    ((0.1, 0.5), (0.15, 0.45), estimates.SUPPORTED),
    ((0.01, 0.2), (0.03, 0.18), f"{estimates.SUPPORTED} ({SMALLER})"),
    ((-0.5, -0.1), (-0.45, -0.15), estimates.CONTRADICTED),
    ((-0.3, 0.3), (-0.2, 0.2), NO_DEPENDENCE),
    ((-0.3, 0.3), (-0.26, 0.2), estimates.UNDECIDED),
    ((math.nan, math.nan), (math.nan, math.nan), estimates.UNDECIDED),
])
def test_b_is_read_first_by_its_95_interval_then_by_the_bound(interval, interval90, expected):
    assert verdict_with_bound(*interval, *interval90, 0.25) == expected


def test_with_no_analysis_every_text_says_not_run(tmp_path):
    readme, report = tmp_path / "README.md", tmp_path / "REPORT.md"
    readme.write_text("# x\n")
    report.write_text("# r\n")
    page = tmp_path / "page.md"
    assert writer.main(["--analysis", str(tmp_path / "none.json"), "--page", str(page),
                        "--figures", str(tmp_path), "--readme", str(readme),
                        "--report", str(report)]) == 0
    assert "Not run: 0 of 2430 runs" in page.read_text()
    assert "not run: 0 of 2430 runs" in readme.read_text()
    assert not list(tmp_path.glob("*.png"))


@pytest.mark.data
def test_a_complete_analysis_gives_its_verdicts_groups_and_figure(tmp_path, monkeypatch):
    import json

    from shipcolav.analysis import cases_similarity, imazu_similarity
    from shipcolav.study import cases_study, similarity_study

    names = imazu_similarity.SITUATIONS
    spec = cases_study.Spec("test", names, imazu_similarity.SEEDS, "bf16",
                            similarity_study.BASES["bf16"], equivalence_bound=0.25,
                            groups=(("generated", names[:11]), ("imazu", names[11:])))
    a = cases_similarity.analyse(imazu_similarity.ROOT, imazu_similarity.DESIGN, reps=40)
    summary = json.loads(json.dumps(similarity_study.summary(a, spec)))
    r = a.primary.measures["cka"]
    assert summary["equivalence"]["b90"]["cka"] == list(r.b90)
    assert summary["verdicts"]["b"] == verdict_with_bound(r.b.low, r.b.high, *r.b90, 0.25)
    assert set(summary["groups"]) == {"generated", "imazu"}
    (tmp_path / "analysis.json").write_text(json.dumps(summary))
    readme, report, page = tmp_path / "README.md", tmp_path / "REPORT.md", tmp_path / "p.md"
    readme.write_text("# x\n")
    report.write_text("# r\n")
    monkeypatch.setattr(writer.population, "groups", lambda: spec.groups)
    assert writer.main(["--analysis", str(tmp_path / "analysis.json"), "--page", str(page),
                        "--figures", str(tmp_path), "--readme", str(readme),
                        "--report", str(report)]) == 0
    text = page.read_text()
    assert f"**{summary['verdicts']['a']}**" in text and f"**{summary['verdicts']['b']}**" in text
    assert writer._est(summary["primary"]["cka"]["a"]) in text
    for name in ("generated", "imazu"):
        assert f"| {name} |" in text
    assert f"**{summary['verdicts']['a']}**" in readme.read_text()
    assert (tmp_path / f"{writer.FIGURE}.png").stat().st_size > 0


@pytest.mark.data
def test_the_committed_texts_are_what_the_writer_makes_from_the_stored_data(tmp_path):
    from shipcolav.report import sections

    readme, report = tmp_path / "README.md", tmp_path / "REPORT.md"
    readme.write_bytes((paths.REPO_ROOT / "README.md").read_bytes())
    report.write_bytes(paths.REPORT.read_bytes())
    page = tmp_path / "page.md"
    assert writer.main(["--page", str(page), "--figures", str(tmp_path), "--readme",
                        str(readme), "--report", str(report)]) == 0
    assert page.read_text() == writer.PAGE.read_text()
    assert readme.read_text() == (paths.REPO_ROOT / "README.md").read_text()
    assert sections.block(report, writer.REPORT_MARKERS) == sections.block(
        paths.REPORT, writer.REPORT_MARKERS)
