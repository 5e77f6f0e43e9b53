"""Check us, do not trust us: ``python -m shipcolav verify`` and the stored paths.

The stored runs: no committed JSON under data/ names an absolute path (a run's checkpoint is
named relative to its results root, ``stored_paths``), and every config.json still gives its
stored configuration hash. The check itself: on a smoke grid trained here (three
runs of two episodes, seconds), unchanged runs are ``same``, a planted byte in a curve is found
with its episode, a bf16 run on a CPU without bf16 kernels cannot repeat, and bad input is one
error line with exit status 2. And the whole smoke grid retrained from scratch by
``run_all.sh --fresh`` and compared with the committed one (slow; last section).
"""

from __future__ import annotations

import dataclasses
import json
import os
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from shipcolav import cli, paths
from shipcolav.analysis import claims
from shipcolav.runs import atomic, identity, provenance, results, stored_paths
from shipcolav.study import grid, grid_plan, verify

DATA = paths.PAPER_DATA


def _committed(pattern: str) -> list:
    """The committed files under data/ matching ``pattern`` (git ls-files; a glob without git)."""
    try:
        listed = subprocess.run(["git", "-C", str(paths.REPO_ROOT), "ls-files", "data"],
                                capture_output=True, text=True, check=True, timeout=60).stdout
    except (OSError, subprocess.SubprocessError):
        return sorted(DATA.rglob(pattern))
    files = [paths.REPO_ROOT / line for line in listed.splitlines()]
    return [f for f in files if f.match(pattern) and f.is_file()]


# --- The stored files ----------------------------------------------------------------------------

_ABSOLUTE = re.compile(r"(?<![\w.:/])/[\w.+=-]+(?:/[\w.+=-]+)+")
"""An absolute POSIX path inside a text (``/work/wt/data/runs/...``), up to a space or a colon."""


def _absolute_paths(value: Any) -> list[str]:
    """Every absolute path in a JSON value's strings (keys too), in order."""
    if isinstance(value, str):
        return _ABSOLUTE.findall(value)
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in (*_absolute_paths(k), *_absolute_paths(v))]
    if isinstance(value, list):
        return [p for v in value for p in _absolute_paths(v)]
    return []


@pytest.mark.data
def test_no_committed_json_under_data_names_an_absolute_path() -> None:
    files = _committed("*.json")
    assert len(files) > 2000, "the stored runs are missing"
    found = [(f, p) for f in files
             for p in _absolute_paths(json.loads(f.read_text(encoding="utf-8")))]
    assert not found, f"{len(found)} absolute paths, first {found[:3]}"


@pytest.mark.data
def test_every_stored_configuration_keeps_its_hash_and_names_its_checkpoint() -> None:
    assert "checkpoint" in identity.HASH_EXCLUDED  # the rewrite cannot change a hash
    configs = _committed("config.json")
    transfers = 0
    for path in configs:
        stored = json.loads(path.read_text(encoding="utf-8"))
        assert identity.config_hash(stored["config"]) == stored["config_hash"], path
        checkpoint = stored["config"].get("checkpoint")
        if checkpoint is None:
            continue
        transfers += 1
        sha = stored[results.CHECKPOINT_SHA256]
        named = stored_paths.resolve_path(checkpoint, stored_paths.results_root_of(path.parent))
        if named.is_file():
            assert sha == _sha(named), path
        else:  # a base run committed without its model.pt (the per-seed reading)
            result = json.loads((named.parent / results.RESULT_FILE).read_text(encoding="utf-8"))
            assert sha == result["model_sha256"], path
    assert transfers > 1800, transfers


_SHAS: dict = {}


def _sha(path) -> str:
    if path not in _SHAS:
        _SHAS[path] = results.file_sha256(path)
    return _SHAS[path]


@pytest.mark.data
def test_the_hash_leaves_the_checkpoint_path_out() -> None:
    stored = json.loads((DATA / "runs/case1/finetune/layers=3/seed=0/config.json").read_text())
    moved = {**stored["config"], "checkpoint": "/elsewhere/data/base/model.pt"}
    assert identity.config_hash(moved) == identity.config_hash(stored["config"])


# --- The check, on a smoke grid ------------------------------------------------------------------

RUNS = ("runs/base/baseline/layers=0/seed=0", "runs/case1/baseline/layers=0/seed=0",
        "runs/case1/finetune/layers=2/seed=0")


def _smoke_grid(out) -> None:
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(grid_plan, "CONFIGURATIONS", (("baseline", "0"), ("finetune", "2")))
        summary = grid.run_grid("smoke", out, jobs=1, cases=("base", "case1"), progress=False,
                                base=grid_plan.base_checkpoint(out))
    assert summary["counts"] == {"done": 3, "skipped": 0, "failed": 0}, summary


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    out = tmp_path_factory.mktemp("stored")
    _smoke_grid(out)
    return out


def _verify(capsys, *argv) -> tuple[int, list[str]]:
    """The exit status and output lines of ``python -m shipcolav verify ARGV``."""
    try:
        status = cli.main(["verify", *map(str, argv)])
    except SystemExit as exc:  # argparse refuses a flag's value
        status = exc.code
    captured = capsys.readouterr()
    return status, captured.out.splitlines() + captured.err.splitlines()


def _copy(stored, tmp_path, *runs: str):
    data = tmp_path / "data"
    for run in runs:
        shutil.copytree(stored / run, data / run)
    return data


def _copy_as_bf16(stored, tmp_path, run: str, *, cpu_recorded: bool = True):
    """A copy of ``run`` whose config.json says bf16 (its CPU record dropped unless
    ``cpu_recorded``, as every run stored before verify existed); returns the copy's root."""
    data = _copy(stored, tmp_path, run)
    config = data / run / "config.json"
    record = json.loads(config.read_text())
    record["config"]["precision"] = "bf16"
    if not cpu_recorded:
        del record["cpu"]
    atomic.write_json(config, record)
    return data


@pytest.mark.slow  # on the module's grid, trained for these tests
def test_the_smoke_grid_names_its_base_relative_to_its_root(stored) -> None:
    config = json.loads((stored / RUNS[2] / "config.json").read_text())
    assert config["config"]["checkpoint"] == "base/model.pt"
    assert config[results.CHECKPOINT_SHA256] == results.file_sha256(stored / "base/model.pt")
    assert json.loads((stored / "grid.json").read_text())["base_checkpoint"] == "base/model.pt"


@pytest.mark.slow  # on the module's grid, trained for these tests
def test_unchanged_runs_are_the_same(stored, capsys) -> None:
    status, lines = _verify(capsys, "--data", stored, "--all")
    assert status == 0, lines
    assert [f"{run}: same" for run in RUNS] == lines[1:4]
    assert lines[-1].startswith("3 of 3 the same; 0 differ; 0 cannot repeat here")


@pytest.mark.slow  # on the module's grid, trained for these tests
def test_a_planted_byte_change_in_a_curve_is_found_with_its_episode(stored, tmp_path,
                                                                    capsys) -> None:
    data = _copy(stored, tmp_path, RUNS[1])
    curve = data / RUNS[1] / "curve.csv"
    text = curve.read_bytes()
    row = text.index(b"\n1,") + 3  # the reward of episode 1
    curve.write_bytes(text[:row] + bytes([text[row] ^ 1]) + text[row + 1:])
    status, lines = _verify(capsys, "--data", data)
    assert status == 1, lines
    assert f"{RUNS[1]}: differs (first differing episode 1)" in lines
    assert lines[-1].startswith("0 of 1 the same; 1 differ")
    assert verify.curve_difference(b"a\nb\n", b"a\nb\nc\n") == "first differing episode 1"
    assert verify.curve_difference(b"h\n", b"H\n") == "curve.csv header"


@pytest.mark.slow  # on the module's grid, trained for these tests
def test_a_changed_greedy_episode_is_found(stored, tmp_path, capsys) -> None:
    data = _copy(stored, tmp_path, RUNS[1])
    greedy = data / RUNS[1] / "greedy.json"
    greedy.write_text(greedy.read_text().replace('"return": ', '"return": 1'))
    status, lines = _verify(capsys, "--data", data)
    assert status == 1 and f"{RUNS[1]}: differs (greedy.json)" in lines, lines


@pytest.mark.slow  # on the module's grid, trained for these tests
def test_a_transfer_whose_base_network_is_not_stored_retrains_it(stored, tmp_path,
                                                                capsys) -> None:
    data = _copy(stored, tmp_path, RUNS[2], "base")
    (data / "base/model.pt").unlink()  # as the per-seed reading's base runs are committed
    status, lines = _verify(capsys, "--data", data)
    assert status == 0 and f"{RUNS[2]}: same" in lines, lines


@pytest.mark.slow  # on the module's grid, trained for these tests
def test_a_bf16_run_on_a_cpu_without_bf16_kernels_cannot_repeat(stored, tmp_path, capsys,
                                                                monkeypatch) -> None:
    data = _copy_as_bf16(stored, tmp_path, RUNS[1], cpu_recorded=False)
    record = json.loads((data / RUNS[1] / "config.json").read_text())
    monkeypatch.setattr(verify, "cpu_flags", lambda: {"avx2", "avx512f"})
    status, lines = _verify(capsys, "--data", data)
    assert status == 3, lines
    assert (f"{RUNS[1]}: cannot repeat here: bf16 run made on the project's AMX-BF16 Xeon (not "
            "recorded) needs AMX-BF16; this CPU has neither AMX-BF16 nor AVX512-BF16") in lines
    assert lines[-2].startswith("0 of 1 the same; 0 differ; 1 cannot repeat here")
    assert lines[-1].startswith("none of these 1 runs can repeat bit for bit on this CPU")
    assert "verify --lines 2" in lines[-1] and "verify --claim ID" in lines[-1]
    assert "AVX512-BF16 only" in verify.repeat_obstacle(record, {"avx512_bf16"})
    recorded = {**record, "cpu": {"model": "some EPYC", "flags": ["avx512_bf16"]}}
    assert verify.repeat_obstacle(recorded, {"avx512_bf16"}) is None
    assert "AVX512-BF16" in verify.repeat_obstacle(recorded, set())
    older = {**record, "versions": {**record["versions"], "torch": "0.1"}}
    assert verify.repeat_obstacle(older, {"amx_bf16"}).startswith("trained with torch 0.1")
    fp32 = {**record, "config": {**record["config"], "precision": "fp32"}}
    del fp32["machine"]  # as the stored runs made before the machine kind was recorded
    assert verify.repeat_obstacle(fp32, set()) is None
    assert verify.repeat_obstacle(fp32, set(), fp32_repeats=False).startswith(
        "fp32 run made on a CPU it does not record; this CPU")
    here = {**fp32, "cpu": provenance.cpu_info()}
    assert verify.repeat_obstacle(here, set(), fp32_repeats=False) is None


@pytest.mark.slow  # on the module's grid, trained for these tests
def test_a_fresh_grid_compared_against_the_stored_one(stored, tmp_path, capsys) -> None:
    """--against compares two results roots run by run: a copy of the fixture's grid at another
    root (what run_all.sh --fresh leaves, its base named relative to that root) is the same, a
    planted byte differs. That retraining gives those bytes is the golden tests' (same seed, same
    run) and, for the whole smoke grid, test_fresh_smoke_retrains_every_run_and_compares_it."""
    fresh = tmp_path / "fresh"
    shutil.copytree(stored, fresh)
    status, lines = _verify(capsys, "--against", fresh, "--data", stored)
    assert status == 0 and [f"{run}: same" for run in RUNS] == lines[1:4], lines
    curve = fresh / RUNS[0] / "curve.csv"
    curve.write_bytes(curve.read_bytes().replace(b"\n0,", b"\n0,1", 1))
    status, lines = _verify(capsys, "--against", fresh, "--data", stored)
    assert status == 1 and f"{RUNS[0]}: differs (first differing episode 0)" in lines, lines


@pytest.mark.parametrize(("argv", "message"), [
    (("--sample", "0"), "'0' is not a positive integer"),
    (("--sample", "-2"), "'-2' is not a positive integer"),
    (("--reading", "nope"), "unknown reading 'nope'"),
    (("--data", "{empty}"), "holds no complete run"),
    (("--data", "{empty}/missing"), "is not a directory"),
    (("--reading", "head-on", "--data", "{stored}"), "no complete run (no readings/head-on/"),
])
@pytest.mark.slow  # on the module's grid, trained for these tests
def test_bad_input_is_one_error_line(argv, message, stored, tmp_path, capsys) -> None:
    argv = [a.format(empty=tmp_path, stored=stored) for a in argv]
    status, lines = _verify(capsys, *argv)
    errors = [line for line in lines if "error" in line]
    assert status == 2 and len(errors) == 1 and message in errors[0], lines


def test_run_all_refuses_a_fresh_folder_that_is_not_new(tmp_path) -> None:
    (tmp_path / "x").write_text("")
    for argv, message in ((["--fresh"], "needs a folder"),
                          (["--fresh", str(tmp_path)], "not a new or empty folder")):
        done = subprocess.run(["bash", str(paths.REPO_ROOT / "run_all.sh"), *argv],
                              capture_output=True, text=True, timeout=60, check=False)
        assert done.returncode == 2 and message in done.stderr, done.stderr


def test_the_imazu_study_s_runs_are_in_the_sample(tmp_path) -> None:
    """The runs of every results root are drawn from: data/runs, each reading's, the Imazu
    study's (data/imazu/runs) and its CPU check's (data/imazu/cpu_check/runs)."""
    data = tmp_path / "data"
    made = []
    for root in ("", "readings/bf16/", "imazu/", "imazu/cpu_check/"):
        run = data / f"{root}runs/imazu-01/baseline/layers=0/seed=1"
        run.mkdir(parents=True)
        (run / results.RESULT_FILE).write_text("{}", encoding="utf-8")
        made.append(run)
    (data / "imazu/runs/imazu-01/finetune/layers=3/seed=1").mkdir(parents=True)  # in flight
    assert verify.stored_runs(data) == sorted(made)
    assert verify.stored_runs(data, "bf16") == [made[1]]


def test_every_results_root_under_data_is_in_the_pool(tmp_path) -> None:
    """The 30-seed lines' extra seeds, bf16_base and the Imazu roots are drawn from; a root's
    base/ (a copy of its base seed 0) is not; --reading keeps a reading's runs and its extra
    seeds."""
    data = tmp_path / "data"
    made = []
    for root in ("", "readings/bf16/", "readings/bf16/extra_seeds/", "bf16_base/",
                 "imazu/", "imazu/cpu_check/"):
        run = data / f"{root}runs/case2/finetune/layers=3/seed=12"
        run.mkdir(parents=True)
        (run / results.RESULT_FILE).write_text("{}", encoding="utf-8")
        made.append(run)
    (data / "base").mkdir()
    (data / "base" / results.RESULT_FILE).write_text("{}", encoding="utf-8")
    assert verify.stored_runs(data) == sorted(made)
    assert verify.stored_runs(data, "bf16") == sorted(made[1:3])
    assert verify.stored_runs(data, "reference") == [made[0]]


@pytest.mark.data
def test_the_pool_holds_every_stored_run() -> None:
    """Every result.json under data/ but a root's base/ copy (and the smoke runs, which another
    check owns) is in verify's pool."""
    found = {p.parent for p in DATA.rglob(f"seed=*/{results.RESULT_FILE}")
             if not p.relative_to(DATA).as_posix().startswith("smoke/")}
    assert set(verify.stored_runs(DATA)) == found and len(found) > 3400


def _machine(family: str) -> dict:
    return {"cpu": {"vendor": "AuthenticAMD", "family": family, "model": "1", "stepping": "2"},
            "isa": {"onednn": "AVX2", "aten": "AVX2"}}


@pytest.mark.slow  # on the module's grid, trained for these tests
def test_against_a_run_made_on_another_machine_kind_cannot_repeat(stored, tmp_path,
                                                                 capsys) -> None:
    fresh = _copy(stored, tmp_path, *RUNS)
    for run, family in ((RUNS[0], "23"), (RUNS[1], "26")):  # RUNS[2] as made here
        record = json.loads((fresh / run / "config.json").read_text())
        record["machine"] = _machine(family)
        atomic.write_json(fresh / run / "config.json", record)
    kept = tmp_path / "kept"
    for run in RUNS:
        shutil.copytree(stored / run, kept / run)
    record = json.loads((kept / RUNS[1] / "config.json").read_text())
    record["machine"] = _machine("23")
    atomic.write_json(kept / RUNS[1] / "config.json", record)
    record = json.loads((kept / RUNS[2] / "config.json").read_text())
    record.pop("machine", None)  # an older stored run: unknown kind, compared bit for bit
    atomic.write_json(kept / RUNS[2] / "config.json", record)
    curve = fresh / RUNS[2] / "curve.csv"
    curve.write_bytes(curve.read_bytes().replace(b"\n0,", b"\n0,1", 1))
    status, lines = _verify(capsys, "--against", fresh, "--data", kept)
    assert status == 1, lines
    assert f"{RUNS[0]}: same" in lines  # made on family 23; its stored run records no kind
    assert (f"{RUNS[1]}: cannot repeat here: made on AuthenticAMD family 26 model 1 stepping 2 "
            "(oneDNN AVX2, ATen AVX2), stored on AuthenticAMD family 23 model 1 stepping 2 "
            "(oneDNN AVX2, ATen AVX2)") in lines
    assert f"{RUNS[2]}: differs (first differing episode 0)" in lines


@pytest.mark.slow  # on the module's grid, trained for these tests
def test_an_fp32_run_of_another_machine_kind_is_not_retrained_to_be_called_differs(
        stored, tmp_path, capsys, monkeypatch) -> None:
    data = _copy(stored, tmp_path, RUNS[1])
    config = data / RUNS[1] / "config.json"
    record = json.loads(config.read_text())
    record["machine"] = {**_machine("99"), "isa": {"onednn": "AVX512_CORE_AMX", "aten": "AVX512"}}
    atomic.write_json(config, record)
    status, lines = _verify(capsys, "--data", data)
    assert status == 3, lines
    assert lines[1].startswith(f"{RUNS[1]}: cannot repeat here: fp32 run made on AuthenticAMD "
                               "family 99")
    assert "verify --lines 2" in lines[-1] and "verify --claim ID" in lines[-1], lines
    # no machine record: repeats only where this CPU is known to repeat the committed fp32 runs
    del record["machine"]
    record.pop("cpu", None)
    monkeypatch.setattr(verify.golden, "recorded", lambda name: None)
    assert verify.fp32_repeats_here({"amx_bf16"})
    assert not verify.fp32_repeats_here({"avx2"})
    assert "is not known to repeat it" in verify.repeat_obstacle(record, {"avx2"},
                                                                 fp32_repeats=False)


# --- By distribution: verify --lines and --claim --------------------------------------------------

SEEDS = np.arange(10)


def test_a_paired_difference_far_inside_the_margin_is_equivalent() -> None:
    stored = 500.0 + 80.0 * np.sin(SEEDS)  # a seed-to-seed spread the pairing removes
    here = stored + np.array([3.0, -2.0, 1.0, -4.0, 2.0, 0.5, -1.5, 2.5, -3.0, 1.5])
    (c,) = verify.adjust([verify.compare_seeds("AUC", stored, here)])
    assert c.verdict == verify.EQUIVALENT and c.q_equivalence < 1e-6
    sd = float(np.std(here - stored, ddof=1))
    assert c.mdd == pytest.approx(verify.minimal_detectable_difference(sd, 10))
    # the noncentral-t answer lies a little above the normal approximation (z 1.96 + 0.84)
    assert 2.80 * sd / np.sqrt(10) < c.mdd < 3.4 * sd / np.sqrt(10)


def test_a_shift_beyond_the_margin_differs_and_a_noisy_one_is_not_decided() -> None:
    stored = 500.0 + 80.0 * np.sin(SEEDS)
    shifted = stored + 150.0 + np.cos(SEEDS) * 10.0
    noisy = stored + np.array([200.0, -180.0, 150.0, -210.0, 90.0, -60.0, 170.0, -140.0,
                               30.0, 10.0])
    differs, open_ = verify.adjust([verify.compare_seeds("AUC", stored, shifted),
                                          verify.compare_seeds("AUC", stored, noisy)])
    assert differs.verdict == verify.DIFFERS
    assert open_.verdict == verify.UNDECIDED and open_.mdd > 100.0
    assert verify.line_verdict([differs, open_]) == verify.DIFFERS
    assert verify.line_verdict([open_, open_]) == verify.UNDECIDED


def test_benjamini_hochberg_runs_over_every_p_value_that_enters() -> None:
    from statsmodels.stats.multitest import multipletests

    stored = 500.0 + 80.0 * np.sin(SEEDS)
    alternating = np.array([1.0, -1.0] * 5) * np.linspace(0.5, 1.5, 10)
    close = stored + 55.0 + 50.0 * alternating  # equivalent alone: TOST p about 0.012
    noisy = [stored + k * np.array([200.0, -180.0, 150.0, -210.0, 90.0, -60.0, 170.0, -140.0,
                                    30.0, 10.0]) for k in (2.0, 2.2, 2.4, 2.6, 2.8)]
    raw = [verify.compare_seeds("AUC", stored, here) for here in (close, *noisy)]
    adjusted = verify.adjust(raw)
    ps = [p for c in raw for p in (c.p_difference, c.p_equivalence)]
    expected = multipletests(ps, method="fdr_bh")[1]
    got = [q for c in adjusted for q in (c.q_difference, c.q_equivalence)]
    assert got == pytest.approx(list(expected))
    assert raw[0].p_equivalence < 0.05
    assert verify.adjust([raw[0]])[0].verdict == verify.EQUIVALENT
    # among the twelve p-values that enter together it is no longer decided
    assert adjusted[0].verdict == verify.UNDECIDED, adjusted[0]
    assert adjusted[0].q_equivalence > raw[0].p_equivalence


def test_identical_seeds_are_equivalent_and_a_constant_offset_is_tested_by_the_margin() -> None:
    same = verify.compare_seeds("AUC", SEEDS * 1.0, SEEDS * 1.0)
    assert (same.p_difference, same.p_equivalence, same.mdd) == (1.0, 0.0, 0.0)
    far = verify.compare_seeds("AUC", SEEDS * 1.0, SEEDS + 150.0)
    assert (far.p_difference, far.p_equivalence) == (0.0, 1.0)
    with pytest.raises(ValueError, match="one value per seed"):
        verify.compare_seeds("AUC", [1.0, 2.0], [1.0])


def _line(root: str, level: str, precision: str) -> verify.StoredLine:
    return verify.StoredLine(root, "case2", "finetune", level, (), precision)


def test_lines_are_drawn_seeded_among_those_this_cpu_can_train() -> None:
    lines = [_line(root, level, precision) for root, precision in
             (("", "fp32"), ("readings/bf16", "bf16"), ("readings/head-on", "fp32"))
             for level in ("1", "2", "3", "4")]
    no_bf16 = "this CPU (AMD EPYC) has neither AMX-BF16 nor AVX512-BF16"
    drawn = verify.draw(lines, 3, 5, no_bf16)
    assert len(drawn) == 3 and all(x.precision == "fp32" for x in drawn)
    assert drawn == verify.draw(lines, 3, 5, no_bf16)  # seeded
    assert any(verify.draw(lines, 3, s, no_bf16) != drawn for s in range(6, 12))
    assert len(verify.draw(lines, 50, 0, no_bf16)) == 8  # all that can be trained
    assert any(x.precision == "bf16" for x in verify.draw(lines, 12, 0, None))
    with pytest.raises(ValueError, match="no line of the 4 stored can be trained"):
        verify.draw(lines[4:8], 1, 0, no_bf16)


@pytest.mark.data
def test_the_stored_lines_group_every_seed_of_a_configuration() -> None:
    lines = {line.label: line for line in verify.stored_lines(DATA)}
    line = lines["readings/bf16/extra_seeds/runs/case2/finetune/layers=3"]
    assert [r.name for r in line.runs] == [f"seed={s}" for s in range(10, 30)]
    assert line.precision == "bf16" and lines["runs/case1/finetune/layers=3"].precision == "fp32"
    assert len(lines["runs/case1/finetune/layers=3"].runs) == 10


@pytest.mark.data
def test_a_claim_reads_exactly_its_lines_runs() -> None:
    from shipcolav.analysis import load

    claim = verify.find_claim("5.1.1-e.case2")
    runs = verify.claim_runs(load.load_reading("reference"), claim)
    assert {(ln.case, ln.method, ln.level) for ln in runs} == {("case2", "finetune", "4"),
                                                                ("case2", "finetune", "3")}
    for line, paths_ in runs.items():
        assert [p.relative_to(DATA).as_posix() for p in paths_] == [
            f"runs/{line.case}/{line.method}/layers={line.level}/seed={s}" for s in range(10)]
    head_on = verify.claim_runs(load.load_reading("head-on"),
                                      verify.find_claim("5.1.2-c"))
    assert all(p.is_relative_to(DATA / "readings/head-on/runs")
               for paths_ in head_on.values() for p in paths_)  # the reading's own case 2
    with pytest.raises(ValueError, match="unknown claim 'nope'"):
        verify.find_claim("nope")


def test_a_claim_s_checks_are_measured_on_the_curves_given() -> None:
    claim = verify.find_claim("5.1.1-e.case2")
    rng = np.random.default_rng(0)
    lines = claims.required_lines([claim])
    far = {ln: rng.normal(1000.0 if ln.level == "4" else 0.0, 5.0, (10, 40)) for ln in lines}
    results_ = verify.evaluate_here(claim, far)
    assert len(results_) == len(claim.checks)
    swapped = {ln: far[other] for ln, other in zip(lines, lines[::-1], strict=True)}
    verdicts = [r.verdict for r in results_]
    assert verdicts != [r.verdict for r in verify.evaluate_here(claim, swapped)]
    assert verify.projection([], 2, 0.02) == 0.0


@pytest.mark.slow  # on the module's grid, trained for these tests
def test_the_projection_is_decisions_times_the_time_per_decision_over_the_jobs(stored) -> None:
    runs = [stored / run for run in RUNS]
    decisions = verify.stored_decisions(runs)
    assert decisions > 0
    assert verify.projection(runs, 2, 0.5) == pytest.approx(decisions * 0.5 / 2)
    assert verify.projection(runs[:1], 8, 0.5) == pytest.approx(
        verify.stored_decisions(runs[:1]) * 0.5)


@pytest.mark.parametrize(("argv", "message"), [
    (("--lines", "0"), "'0' is not a positive integer"),
    (("--lines", "2", "--reading", "nope"), "unknown reading 'nope'"),
    (("--lines", "2", "--data", "{empty}"), "holds no complete run"),
    (("--lines", "2", "--against", "{stored}"), "--against retrains nothing"),
    (("--claim", "nope"), "unknown claim 'nope'"),
    (("--lines", "2", "--claim", "5.1.1-c"), "not allowed with"),
])
@pytest.mark.slow  # on the module's grid, trained for these tests
def test_bad_input_to_the_checks_by_distribution_is_one_error_line(argv, message, stored,
                                                                   tmp_path, capsys) -> None:
    argv = [a.format(empty=tmp_path, stored=stored) for a in argv]
    status, lines = _verify(capsys, *argv)
    errors = [line for line in lines if "error" in line]
    assert status == 2 and len(errors) == 1 and message in errors[0], lines


@pytest.mark.slow  # on the module's grid, trained for these tests
def test_no_line_this_cpu_can_train_is_one_error_line(stored, tmp_path, capsys,
                                                      monkeypatch) -> None:
    data = _copy_as_bf16(stored, tmp_path, RUNS[1])
    from shipcolav.agent import bf16

    monkeypatch.setattr(bf16, "bf16_unavailable", lambda: "no bf16 here")
    status, lines = _verify(capsys, "--lines", 1, "--data", data)
    errors = [line for line in lines if "error" in line]
    assert status == 2 and len(errors) == 1 and "can be trained on this CPU" in errors[0], lines


@pytest.mark.slow
def test_lines_retrained_here_are_compared_with_the_stored_seeds(tmp_path, capsys) -> None:
    """Four seeds of one tiny line, trained here and checked with --lines: the same bits, so
    equivalent (identical pairs); a planted shift of 150 in every stored reward differs."""
    out = tmp_path / "data"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(grid_plan, "CONFIGURATIONS", (("baseline", "0"),))
        mp.setitem(grid_plan.PROFILES, "smoke",
                   dataclasses.replace(grid_plan.PROFILES["smoke"], seeds=4))
        grid.run_grid("smoke", out, jobs=1, cases=("case1",), progress=False)
    status, lines = _verify(capsys, "--lines", 1, "--data", out, "--jobs", 2)
    assert status == 0, lines
    assert lines[1].startswith("runs/case1/baseline/layers=0 (4 seeds, fp32): equivalent: AUC "
                               "stored "), lines
    for seed in range(4):
        curve = out / f"runs/case1/baseline/layers=0/seed={seed}/curve.csv"
        head, *rows = curve.read_text().splitlines()
        assert head.split(",")[1] == "reward"
        rows = [row.split(",") for row in rows]
        curve.write_text("\n".join([head, *(",".join([r[0], repr(float(r[1]) + 150.0), *r[2:]])
                                             for r in rows)]) + "\n")
    status, lines = _verify(capsys, "--lines", 1, "--data", out, "--jobs", 1)
    assert status == 1 and ": differs: AUC stored " in lines[1], lines
    assert "-150.0" in lines[1] and lines[-1].startswith("0 equivalent, 1 differs"), lines


# --- run_all.sh --fresh: the whole grid retrained from scratch and compared ----------------------
# ``bash run_all.sh --fresh DIR --profile smoke`` end to end: the smoke grid retrained from scratch
# into DIR and every run compared with the committed one in data/smoke (``verify --against``).
# Bit for bit where this CPU is of the machine kind that made the committed smoke runs (their
# config.json's "machine": ``provenance.machine_kind``): exit status 0 and ``N of N the same``.
# On a CPU of another kind (or under the AVX2 emulation) the kernels differ, the 41 tiny runs
# carry no statistics, and verify reports them as "cannot repeat here" (exit status 3) or the
# same (0); the test then passes and says so in one line naming both kinds. A run that differs on
# the kind that made it fails.

REPO = paths.REPO_ROOT
STORED_SMOKE = paths.profile_data("smoke")
SMOKE_PROFILE = grid_plan.get_profile("smoke")
SUMMARY = re.compile(r"^(\d+) of (\d+) the same; (\d+) differ; (\d+) cannot repeat here$", re.M)
RUN_LINE = re.compile(r"^(runs/\S+): (same|differs|cannot repeat here)\b", re.M)


def _describe(kind: Any) -> str:
    """A machine kind in one phrase: vendor family/model/stepping, oneDNN's and ATen's ISA."""
    if not isinstance(kind, dict):
        return "not recorded"
    cpu, isa = kind.get("cpu", {}), kind.get("isa", {})
    return (f"{cpu.get('vendor')} family {cpu.get('family')} model {cpu.get('model')} stepping "
            f"{cpu.get('stepping')}, oneDNN {isa.get('onednn')}, ATen {isa.get('aten')}")


def _stored_runs() -> list[Path]:
    return sorted(p.parent for p in (STORED_SMOKE / "runs").glob(
        f"*/*/layers=*/seed=*/{results.RESULT_FILE}"))


def _stored_kinds(runs: list[Path]) -> list[Any]:
    """The distinct machine kinds recorded by the stored smoke runs (None: not recorded)."""
    kinds: list[Any] = []
    for run in runs:
        record = json.loads((run / results.CONFIG_FILE).read_text(encoding="utf-8"))
        kind = record.get("machine")
        if kind not in kinds:
            kinds.append(kind)
    return kinds


def _venv_ready() -> bool:
    """run_all.sh installs nothing when .venv's stamp matches environment.lock."""
    import hashlib

    stamp = REPO / ".venv" / ".environment.lock.sha256"
    if not (REPO / ".venv" / "bin" / "python").exists() or not stamp.is_file():
        return False
    lock = hashlib.sha256((REPO / "environment.lock").read_bytes()).hexdigest()
    return stamp.read_text(encoding="utf-8").strip() == lock


@pytest.mark.data
def test_the_paper_profile_s_fresh_plan_rebuilds_every_stored_results_root(tmp_path) -> None:
    """``run_all.sh --fresh`` (paper) runs ``shipcolav.study.fresh``: one step per results root
    that verify draws from, each a command the CLI accepts, writing into that root under DIR; a
    reading on the reference's base transfers from DIR's own base, never the committed one."""
    from shipcolav import readings
    from shipcolav.study import fresh

    assert "-m shipcolav.study.fresh --out" in (REPO / "run_all.sh").read_text(encoding="utf-8")
    steps = fresh.plan(tmp_path, jobs=2)
    stored = {"" if rel == "." else rel for rel in (
        root.relative_to(paths.PAPER_DATA).as_posix()
        for root in verify.results_roots(paths.PAPER_DATA))}
    assert {step.root for step in steps} == stored
    for step in steps:
        command, args = cli.parse(list(step.argv))
        extra = step.root.endswith("/extra_seeds")  # the grid's --seeds write OUT/extra_seeds
        assert Path(args.out) == tmp_path / step.root.removesuffix("/extra_seeds"), step
        assert bool(getattr(args, "seeds", None)) if extra else True
        assert str(paths.PAPER_DATA) not in " ".join(step.argv)  # nothing stored is reused
        if step.root.startswith("readings/") and not step.root.endswith("extra_seeds"):
            name = step.root.split("/")[1]
            on_reference = readings.get_reading(name).base == "reference"
            assert (args.base == str(tmp_path / "base" / "model.pt")) == on_reference, name
            assert step.bf16 == (readings.get_reading(name).dqn.get("precision") == "bf16")


def test_fresh_on_a_profile_with_no_stored_runs_stops_before_training(tmp_path) -> None:
    if not _venv_ready():
        pytest.skip(".venv is not set up from environment.lock; run_all.sh would install it")
    env = {**os.environ, "SHIPCOLAV_DATA": str(tmp_path / "none")}
    done = subprocess.run(["bash", str(REPO / "run_all.sh"), "--fresh", str(tmp_path / "fresh"),
                           "--profile", "quick"], env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2 and "holds none" in done.stderr, done.stderr
    assert not (tmp_path / "fresh").exists()


@pytest.mark.data
def test_the_committed_smoke_runs_are_the_whole_smoke_grid() -> None:
    names = {run.relative_to(STORED_SMOKE).as_posix() for run in _stored_runs()}
    expected = {f"runs/{spec.label}" for spec in
                [*grid_plan.base_runs(SMOKE_PROFILE), *grid_plan.expected_runs(SMOKE_PROFILE)]}
    assert names == expected, (f"missing {sorted(expected - names)[:3]}, extra "
                               f"{sorted(names - expected)[:3]}: bash run_all.sh --profile smoke")
    for run in _stored_runs():
        for name in (results.CURVE_FILE, results.GREEDY_FILE, results.CONFIG_FILE):
            assert (run / name).is_file(), f"{run / name} is not committed"


@pytest.mark.slow
def test_fresh_smoke_retrains_every_run_and_compares_it(tmp_path) -> None:
    if not _venv_ready():
        pytest.skip(".venv is not set up from environment.lock (bash run_all.sh --tests does it); "
                    "run_all.sh would install it")
    stored = _stored_runs()
    assert stored, f"no smoke runs are stored under {STORED_SMOKE}: bash run_all.sh --profile smoke"
    here = provenance.machine_kind()
    kinds = _stored_kinds(stored)
    same_kind = kinds == [here]

    env = {k: v for k, v in os.environ.items() if k not in ("SHIPCOLAV_DATA", "SHIPCOLAV_FIGURES")}
    env.update(SDL_VIDEODRIVER="dummy", OMP_NUM_THREADS="1")
    out = tmp_path / "fresh"
    done = subprocess.run(["bash", str(REPO / "run_all.sh"), "--fresh", str(out),
                           "--profile", "smoke"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=900)
    output = done.stdout + done.stderr
    tail = output[-3000:]
    assert "setting up .venv" not in output, "run_all.sh reinstalled .venv"
    lines = dict(RUN_LINE.findall(done.stdout))
    found = SUMMARY.findall(done.stdout)
    assert found, f"no verify summary (exit status {done.returncode}):\n{tail}"
    same, total, differ, cannot = (int(x) for x in found[-1])
    names = {run.relative_to(STORED_SMOKE).as_posix() for run in stored}
    assert set(lines) == names and total == len(stored), (
        f"compared {total} runs, stored {len(stored)}; left out "
        f"{sorted(names - set(lines))[:3]}:\n{tail}")
    if same_kind:
        assert done.returncode == 0 and same == total == len(stored), (
            f"exit status {done.returncode}, {same} of {total} the same on the machine kind "
            f"that made the stored smoke runs ({_describe(here)}):\n{tail}")
    else:
        assert done.returncode in (0, 3) and differ == 0, (
            f"exit status {done.returncode}, {differ} differ:\n{tail}")
        note = (f"run_all.sh --fresh (smoke): the stored smoke runs were made on "
                f"{' / '.join(map(_describe, kinds))}; this CPU is {_describe(here)}: {same} of "
                f"{total} the same, {cannot} cannot repeat here (exit status {done.returncode}); "
                "passed without a bitwise check")
        print(note, file=sys.stderr)
        warnings.warn(note, stacklevel=1)  # shown in pytest's summary, captured or not


def test_the_reproduction_surface_names_the_checks_this_machine_gets() -> None:
    """``shipcolav.study.reproduce``: the machine kind first, then one line per golden replay,
    bitwise or not as ``golden.expected`` decides, and verify's rule for fp32 runs."""
    from shipcolav.study import golden, reproduce

    lines = reproduce.checks_here()
    assert lines[0] == f"machine kind: {provenance.kind_label(provenance.machine_kind())}"
    for name in golden.REPLAYS:
        (line,) = [x for x in lines if x.startswith(f"golden replay {name}: ")]
        assert ("cannot run here" in line) == (golden.expected(name) is None), line
    (rule,) = [x for x in lines if x.startswith("verify: ")]
    assert ("by distribution" in rule) != verify.fp32_repeats_here(verify.cpu_flags()), rule
    assert reproduce.repeat_obstacle is verify.repeat_obstacle
