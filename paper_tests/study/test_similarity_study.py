"""``python -m shipcolav study similarity`` (docs/guide/similarity_study.md): the similarity study
over any list of cases. Over 2 generated case files, a tiny profile (two-episode runs, seed 1, fp32)
trains, measures and writes its analysis; a rerun trains and measures nothing; bad input gives one
``error:`` line, exit 2 and no file; and the Imazu study is one instance of it, its stored runs
planned with their stored hashes and its stored analysis recomputed exactly (data tests).

The slow test trains 12 two-episode runs (about 40 s on 2 cores) and measures with fewer random
episodes than registered (``probing.RANDOM_EPISODES`` and ``MAX_PROBE_EPISODES`` patched: the
registered 200 and 5,000 take minutes), since it tests the plumbing, not the numbers."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from _scripts import load_script
from shipcolav import cli, paths
from shipcolav.analysis import cases_similarity, imazu_similarity
from shipcolav.report import sections
from shipcolav.runs import results

BAD = {
    "a missing case file": ["--cases", "{tmp}/none.toml", "--seeds", "1", "--precision", "fp32"],
    "bad seeds": ["--cases", "{gen}", "--seeds", "1-x", "--precision", "fp32"],
    "unknown precision": ["--cases", "{gen}", "--seeds", "1", "--precision", "fp16"],
    "a base of the other precision": ["--cases", "{gen}", "--seeds", "1", "--precision", "fp32",
                                      "--base", "data/readings/bf16/base/model.pt"],
}


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> list[Path]:
    """``cases generate --n 2 --seed 1``: two case files."""
    out = tmp_path_factory.mktemp("gen") / "cases"
    assert cli.main(["cases", "generate", "--n", "2", "--seed", "1", "--out", str(out),
                     "--no-figure", "--no-progress"]) == 0
    return sorted(out.glob("*.toml"))


def _error(capsys, argv: list[str]) -> str:
    assert cli.main(["study", "similarity", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    return err[0]


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_input_is_one_error_line_and_writes_nothing(name, generated, tmp_path, capsys):
    out = tmp_path / "study"
    argv = [a.format(tmp=tmp_path, gen=generated[0]) for a in BAD[name]]
    _error(capsys, [*argv, "--out", str(out)])
    assert not out.exists()


def test_an_out_inside_data_must_be_a_registered_root_with_its_study(generated, capsys):
    inside = paths.PAPER_DATA / "similarity_test_scratch"
    line = _error(capsys, ["--cases", str(generated[0]), "--seeds", "1", "--precision", "fp32",
                           "--out", str(inside)])
    assert "data/imazu" in line and not inside.exists()
    line = _error(capsys, ["--cases", str(generated[0]), "--seeds", "1-5", "--precision", "fp32",
                           "--out", str(imazu_similarity.ROOT)])
    assert "holds a registered study" in line
    line = _error(capsys, ["--cases", str(generated[0]), str(generated[0]), "--precision", "fp32",
                           "--out", "/tmp/x"])
    assert "named twice" in line


def test_a_bf16_study_on_a_cpu_without_bf16_is_refused(generated, tmp_path, capsys):
    from shipcolav.agent.bf16 import bf16_unavailable

    if bf16_unavailable() is None:
        pytest.skip("this CPU has bf16 kernels")
    line = _error(capsys, ["--cases", str(generated[0]), "--out", str(tmp_path / "s")])
    assert "--precision fp32" in line and not (tmp_path / "s").exists()


@pytest.mark.slow
def test_a_tiny_study_trains_measures_and_analyses_and_a_rerun_does_nothing(
        generated, tmp_path, capsys, monkeypatch):
    from shipcolav.study import cases_measures, probing

    monkeypatch.setattr(probing, "RANDOM_EPISODES", 5)
    monkeypatch.setattr(probing, "MAX_PROBE_EPISODES", 3)
    out = tmp_path / "study"
    argv = ["study", "similarity", "--cases", *map(str, generated), "--seeds", "1",
            "--episodes", "2", "--precision", "fp32", "--out", str(out), "--jobs", "2"]
    assert cli.main(argv) == 0
    printed = capsys.readouterr().out
    assert "runs: 12, 12 trained, 0 already complete, 0 failed" in printed
    names = [p.stem for p in generated]
    for name in names:
        for method, level in cases_similarity.LINES:
            run = results.run_dir(out, name, method, level, 1)
            config = json.loads((run / results.CONFIG_FILE).read_text(encoding="utf-8"))
            assert results.is_complete(run) and config["config"]["case_spec"]
            assert config["config"].get("precision", "fp32") == "fp32"
    analysis = json.loads((out / "analysis.json").read_text(encoding="utf-8"))
    assert analysis["cases"] == names and analysis["n_runs"] == analysis["n_expected"] == 12
    assert analysis["precision"] == "fp32" and set(analysis["situations"]) == set(names)
    assert analysis["base"]["model"].endswith("data/base/model.pt")
    measures = json.loads((out / "similarity.json").read_text(encoding="utf-8"))
    for name, entry in measures["situations"].items():  # the generator's checks, recorded
        record = {k: v for k, v in entry["descriptors"].items()}
        assert record["ships"] >= 1 and isinstance(record["escape"], bool), name
    stamps = {p: p.stat().st_mtime_ns for p in out.glob("runs/**/result.json")}

    def again(*args, **kwargs):
        raise AssertionError("a situation measured over the same networks was measured again")

    monkeypatch.setattr(cases_measures, "measure_situation", again)
    assert cli.main(argv) == 0
    assert "runs: 12, 0 trained, 12 already complete, 0 failed" in capsys.readouterr().out
    assert stamps == {p: p.stat().st_mtime_ns for p in out.glob("runs/**/result.json")}


# --- The Imazu study: one instance ------------------------------------------------------------


def _imazu_spec():
    from shipcolav.study import similarity_study

    args = similarity_study.SimilarityArgs(
        cases=imazu_similarity.SITUATIONS, seeds="1-5", precision="bf16",
        out=imazu_similarity.ROOT)
    try:
        return similarity_study.study_spec(args)
    except ValueError as exc:  # a CPU without bf16: the same spec, the bf16 check aside
        if "--precision bf16" not in str(exc):
            raise
        return similarity_study.registered(imazu_similarity.ROOT)


def test_the_imazu_instance_is_the_registered_study():
    from shipcolav.study import cases_study, imazu_study

    spec = _imazu_spec()
    assert spec.design() == imazu_similarity.DESIGN
    assert [c.to_dict() for c in cases_study.planned(spec)] == [
        c.to_dict() for c in imazu_study.planned(imazu_study.PROFILES["registered"])]


@pytest.mark.data
def test_every_stored_imazu_run_is_complete_for_the_general_study():
    """The command over Imazu's 22 situations into data/imazu would train nothing: every run
    it plans is stored, complete, with the configuration hash it expects."""
    from shipcolav.study import cases_study

    have, left = cases_study.todo(_imazu_spec(), imazu_similarity.ROOT)
    assert len(have) == 660 and not left


@pytest.mark.data
def test_the_general_analysis_of_data_imazu_is_the_stored_one():
    """The study's analysis recomputed by the general code from the command's spec is what
    REPORT's Imazu appendix and verdicts and README's sentence hold."""
    from shipcolav.analysis import imazu_cpu_check

    script = load_script("imazu_study")
    a = cases_similarity.analyse(imazu_similarity.ROOT, _imazu_spec().design())
    readme = (paths.REPO_ROOT / "README.md").read_text(encoding="utf-8")
    section = script.section(a, imazu_cpu_check.compare())
    assert sections.block(paths.report_page(script.PAGE), script.MARKERS) == sections.on_page(
        script.PAGE, section)
    assert sections.block(paths.REPORT, script.REPORT_MARKERS) == script.report_verdicts(a)
    sentence = script.verdict_sentence(a)
    assert f"{script.README_MARKERS[0]}\n{sentence}\n{script.README_MARKERS[1]}" in readme
