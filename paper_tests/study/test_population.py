"""The registered population study (docs/record/population_study.md): its situations are the
committed generated files and Imazu's 21 distinct ones, it plans 2,430 runs, its CPU-kind rule holds
(on made-up folders and on the stored runs), its registration commit precedes every one of its runs,
and its registration numbers are what the script computes."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from shipcolav import paths
from shipcolav.study import cases_study, population, similarity_study

REPO = paths.REPO_ROOT
REGISTRATION = population.REGISTRATION


def _registration() -> dict:
    return json.loads(REGISTRATION.read_text(encoding="utf-8"))


def test_the_study_is_60_generated_situations_then_imazus_21_without_the_duplicate():
    names = population.names()
    assert len(names) == 81 and len(set(names)) == 81
    assert names[:60] == tuple(f"generated-s2024-{i:03d}" for i in range(1, 61))
    assert names[60:] == tuple(f"imazu-{i:02d}" for i in range(1, 23) if i != 8)
    assert similarity_study.registered(population.ROOT).names == names
    assert population.BASE == similarity_study.BASES["bf16"]


def test_the_committed_case_files_are_the_registered_ones():
    import hashlib

    stored = _registration()["case_files_sha256"]
    found = {p.stem: hashlib.sha256(p.read_bytes()).hexdigest()
             for p in population.generated_files()}
    assert found == stored


@pytest.mark.data  # checks committed files, and generating them takes a quarter minute
def test_the_generator_redraws_the_first_registered_files_byte_for_byte(tmp_path):
    out = tmp_path / "cases"
    subprocess.run([sys.executable, "-m", "shipcolav", "cases", "generate", "--n", "2",
                    "--seed", "2024", "--out", str(out)], check=True, capture_output=True)
    for p in sorted(out.glob("*.toml")):
        assert p.read_bytes() == (population.CASES / p.name).read_bytes(), p.name


def test_the_study_plans_every_line_and_seed_of_every_situation_from_the_bf16_base():
    cases, checks = similarity_study._cases(population.case_arguments())
    spec = cases_study.Spec(population.NAME, cases, population.SEEDS, "bf16",
                            similarity_study.BASES["bf16"], checks=checks, doc=population.DOC)
    plan = cases_study.planned(spec)
    assert len(plan) == 81 * 6 * 5 == 2430
    assert len(checks) == 60  # every generated file's scripted checks give its descriptors
    assert {c.precision for c in plan} == {"bf16"}
    assert {c.seed for c in plan} == {1, 2, 3, 4, 5}


def test_study_population_is_refused_in_one_line_without_bf16(monkeypatch):
    from shipcolav.agent import bf16

    monkeypatch.setattr(bf16, "bf16_unavailable", lambda: "this CPU has no bf16")
    args = similarity_study.SimilarityArgs(cases=population.case_arguments(), seeds="1-5",
                                           out=population.ROOT, precision="bf16")
    with pytest.raises(similarity_study.UsageError, match="registered in bf16: this CPU"):
        similarity_study.study_spec(args)


def _machine(model: int) -> dict:
    return {"cpu": {"vendor": "AuthenticAMD", "family": 26, "model": model, "stepping": 0},
            "isa": {"onednn": "AVX512_CORE_BF16", "aten": "AVX512"}}


def _run(root, machine, name="imazu-01/baseline/layers=0/seed=1"):
    d = root / "runs" / name
    d.mkdir(parents=True)
    (d / "config.json").write_text(json.dumps({"config": {}, "machine": machine}))


@pytest.fixture
def fake_root(tmp_path, monkeypatch):
    root = tmp_path / "population"
    monkeypatch.setattr(population, "ROOT", root)
    monkeypatch.setattr(population, "OTHER_KINDS", root / "other_kinds")
    return root


def test_a_cpu_of_another_kind_may_train_only_its_check_runs_apart(fake_root):
    x, y = _machine(2), _machine(9)
    assert population.kind_error(fake_root, x) is None  # no run yet: the first kind is free
    _run(fake_root, x)
    assert population.kind_error(fake_root, x) is None
    refusal = population.kind_error(fake_root, y)
    assert refusal is not None and "--apart" in refusal and "model 2" in refusal
    apart = fake_root / "other_kinds" / population.kind_slug(y)
    assert population.kind_error(apart, y) is None
    assert "another CPU kind" in population.kind_error(apart, x)
    own = fake_root / "other_kinds" / population.kind_slug(x)
    assert "study's own kind" in population.kind_error(own, x)


def test_the_kind_rule_check_finds_mixed_unrecorded_and_misfiled_runs(fake_root):
    x, y = _machine(2), _machine(9)
    _run(fake_root, x)
    assert population.kind_problems(fake_root) == []
    _run(fake_root / "other_kinds" / population.kind_slug(y), y)
    assert population.kind_problems(fake_root) == []
    _run(fake_root, y, "imazu-02/baseline/layers=0/seed=1")
    _run(fake_root, None, "imazu-03/baseline/layers=0/seed=1")
    _run(fake_root / "other_kinds" / "somewhere-else", x)
    problems = population.kind_problems(fake_root)
    assert any("3 CPU kinds" in p for p in problems)
    assert any("record no machine kind" in p for p in problems)
    assert any("somewhere-else" in p for p in problems)


def test_status_says_whether_this_cpu_may_train_the_rest(fake_root, monkeypatch):
    from shipcolav.agent import bf16

    x, y = _machine(2), _machine(9)
    _run(fake_root, x)  # the study's first run fixes its kind
    monkeypatch.setattr(bf16, "bf16_unavailable", lambda: None)
    assert similarity_study.may_train(fake_root, x, 5).endswith(
        "may train it: python -m shipcolav study population --jobs 2")
    assert similarity_study.may_train(fake_root, x, 0).endswith("has nothing left to train")
    assert "may not train it" in (other := similarity_study.may_train(fake_root, y, 5))
    assert "--apart" in other
    apart = fake_root / "other_kinds" / population.kind_slug(y)
    assert similarity_study.may_train(apart, y, 5).endswith(
        "may train it: python -m shipcolav study population --apart --jobs 2")
    monkeypatch.setattr(bf16, "bf16_unavailable", lambda: "this CPU has no bf16")
    assert similarity_study.may_train(fake_root, x, 5).endswith(
        "may not train it: this CPU has no bf16")


@pytest.mark.slow
def test_status_counts_the_runs_in_and_the_kind_they_were_trained_on(fake_root):
    _run(fake_root, _machine(2))  # a configuration without a result: not complete
    head, kind, _ = similarity_study.population_status(fake_root)
    assert head.endswith(f"0 of 2430 runs complete under {fake_root}, 2430 to train")
    assert kind == "trained on: AuthenticAMD family 26 model 2 stepping 0 (oneDNN " \
                   "AVX512_CORE_BF16, ATen AVX512)"


@pytest.mark.data
def test_every_stored_run_of_the_study_is_of_one_cpu_kind():
    assert population.kind_problems() == []


def _git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(REPO), *args], check=True, capture_output=True,
                          text=True).stdout


@pytest.mark.data
def test_the_registration_commit_precedes_every_run_of_the_study():
    if _git("rev-parse", "--is-shallow-repository").strip() == "true":
        pytest.skip("a shallow clone has no history to check")
    rel = REGISTRATION.relative_to(REPO).as_posix()
    added = _git("log", "--diff-filter=A", "--format=%H", "--", rel).split()
    assert added, f"{rel} is not committed: the study is not registered"
    registration = added[-1]
    runs = population.ROOT.relative_to(REPO).as_posix()
    assert _git("ls-tree", "-r", "--name-only", registration, "--", f"{runs}/runs",
                f"{runs}/other_kinds") == "", "the registration commit holds runs"
    log = _git("log", "--diff-filter=A", "--format=commit %H", "--name-only", "--",
               f"{runs}/runs", f"{runs}/other_kinds")
    commit = None
    for line in log.splitlines():
        if line.startswith("commit "):
            commit = line.split()[1]
        elif line.strip():
            assert commit != registration, line
            assert subprocess.run(["git", "-C", str(REPO), "merge-base", "--is-ancestor",
                                   registration, commit]).returncode == 0, (line, commit)


@pytest.mark.data
def test_the_documents_registration_numbers_are_the_stored_ones():
    sys.path.insert(0, str(REPO / "replication"))
    try:
        import population_registration as reg
    finally:
        sys.path.pop(0)
    text = (REPO / population.DOC).read_text(encoding="utf-8")
    begin, end = reg.MARKERS
    assert text.split(begin, 1)[1].split(end, 1)[0].strip() == reg.section(_registration())


@pytest.mark.slow
def test_the_registration_numbers_recompute_from_the_imazu_study_and_the_files():
    done = subprocess.run([sys.executable, "-m", "shipcolav.study.population_numbers", "--check"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
