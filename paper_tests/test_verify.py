"""Check us, do not trust us: ``python -m shipcolav verify`` and the stored paths.

The stored runs: no committed JSON under data/ names an absolute path, every config.json still
gives its stored configuration hash, and ``shipcolav.runs.repath`` turns the absolute form back into
exactly the committed bytes, idempotently. The check itself: on a smoke grid trained here (three
runs of two episodes, seconds), unchanged runs are ``same``, a planted byte in a curve is found
with its episode, a bf16 run on a CPU without bf16 kernels cannot repeat, and bad input is one
error line with exit status 2.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import pytest

from shipcolav import cli, paths
from shipcolav.runs import atomic, identity, provenance, repath, results, stored_paths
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


@pytest.mark.data
def test_no_committed_json_under_data_names_an_absolute_path() -> None:
    files = _committed("*.json")
    assert len(files) > 2000, "the stored runs are missing"
    found = [(f, p) for f in files
             for p in repath.absolute_paths(json.loads(f.read_text(encoding="utf-8")))]
    assert not found, (f"{len(found)} absolute paths, first {found[:3]}: "
                       "python -m shipcolav.runs.repath")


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


REPATHED = ("runs/case1/finetune/layers=3/seed=0",
            "readings/head-on/runs/case2/finetune/layers=2/seed=1",
            "readings/base-per-seed/runs/case3/finetune/layers=1/seed=3")


@pytest.mark.data
def test_repath_gives_back_the_committed_files_and_changes_nothing_twice(tmp_path) -> None:
    data = tmp_path / "data"
    for name in ("base/model.pt", "runs/base/baseline/layers=0/seed=0/curve.csv",
                 "readings/base-per-seed/runs/base/baseline/layers=0/seed=3/result.json",
                 "readings/schedule/base/model.pt", "readings/schedule/grid.json",
                 *(f"{run}/{f}" for run in REPATHED for f in ("config.json", "curve.csv"))):
        (data / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(DATA / name, data / name)
    grid_file = data / "readings/schedule/grid.json"
    # plant the old form: the absolute paths of another worktree, no sha256
    for run in REPATHED:
        path = data / run / "config.json"
        stored = json.loads(path.read_text())
        root = stored_paths.results_root_of(path.parent)
        absolute = "/old/wt9/" + stored_paths.resolve_path(stored["config"]["checkpoint"], root
                                                      ).relative_to(tmp_path).as_posix()
        stored["config"]["checkpoint"] = absolute
        del stored[results.CHECKPOINT_SHA256]
        atomic.write_json(path, stored)
    old = json.loads(grid_file.read_text())
    old["base_checkpoint"] = "/old/wt9/data/readings/schedule/base/model.pt"
    del old["base_checkpoint_sha256"]
    for report in old["runs"]:
        if "rerun" in report:
            report["rerun"] = "/old/wt9/data/readings/schedule/" + report["rerun"]
    atomic.write_json(grid_file, old)
    curves = {p: p.read_bytes() for p in data.rglob("curve.csv")}

    files, fields = repath.repath(data)
    assert len(files) == 4 and fields == 3 + 1 + sum("rerun" in r for r in old["runs"])
    for name in (*(f"{run}/config.json" for run in REPATHED), "readings/schedule/grid.json"):
        assert (data / name).read_bytes() == (DATA / name).read_bytes(), name
    assert repath.repath(data) == ([], 0)  # idempotent
    assert all(p.read_bytes() == curve for p, curve in curves.items())


@pytest.mark.data
def test_repath_refuses_a_path_that_names_nothing(tmp_path) -> None:
    run = tmp_path / "data" / REPATHED[0]
    run.mkdir(parents=True)
    stored = json.loads((DATA / REPATHED[0] / "config.json").read_text())
    stored["config"]["checkpoint"] = "/old/wt9/data/base/missing.pt"
    atomic.write_json(run / "config.json", stored)
    with pytest.raises(repath.RepathError, match="missing.pt names nothing"):
        repath.repath(tmp_path / "data")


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


def test_the_smoke_grid_names_its_base_relative_to_its_root(stored) -> None:
    config = json.loads((stored / RUNS[2] / "config.json").read_text())
    assert config["config"]["checkpoint"] == "base/model.pt"
    assert config[results.CHECKPOINT_SHA256] == results.file_sha256(stored / "base/model.pt")
    assert json.loads((stored / "grid.json").read_text())["base_checkpoint"] == "base/model.pt"


def test_unchanged_runs_are_the_same(stored, capsys) -> None:
    status, lines = _verify(capsys, "--data", stored, "--all")
    assert status == 0, lines
    assert [f"{run}: same" for run in RUNS] == lines[1:4]
    assert lines[-1].startswith("3 of 3 the same; 0 differ; 0 cannot repeat here")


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


def test_a_changed_greedy_episode_is_found(stored, tmp_path, capsys) -> None:
    data = _copy(stored, tmp_path, RUNS[1])
    greedy = data / RUNS[1] / "greedy.json"
    greedy.write_text(greedy.read_text().replace('"return": ', '"return": 1'))
    status, lines = _verify(capsys, "--data", data)
    assert status == 1 and f"{RUNS[1]}: differs (greedy.json)" in lines, lines


def test_a_transfer_whose_base_network_is_not_stored_retrains_it(stored, tmp_path,
                                                                capsys) -> None:
    data = _copy(stored, tmp_path, RUNS[2], "base")
    (data / "base/model.pt").unlink()  # as the per-seed reading's base runs are committed
    status, lines = _verify(capsys, "--data", data)
    assert status == 0 and f"{RUNS[2]}: same" in lines, lines


def test_a_bf16_run_on_a_cpu_without_bf16_kernels_cannot_repeat(stored, tmp_path, capsys,
                                                                monkeypatch) -> None:
    data = _copy(stored, tmp_path, RUNS[1])
    config = data / RUNS[1] / "config.json"
    record = json.loads(config.read_text())
    record["config"]["precision"] = "bf16"
    del record["cpu"]  # as every run stored before verify existed: no CPU recorded
    atomic.write_json(config, record)
    monkeypatch.setattr(verify, "cpu_flags", lambda: {"avx2", "avx512f"})
    status, lines = _verify(capsys, "--data", data)
    assert status == 3, lines
    assert (f"{RUNS[1]}: cannot repeat here: bf16 run made on the project's AMX-BF16 Xeon (not "
            "recorded) needs AMX-BF16; this CPU has neither AMX-BF16 nor AVX512-BF16") in lines
    assert lines[-1].startswith("0 of 1 the same; 0 differ; 1 cannot repeat here")
    assert "AVX512-BF16 only" in verify.repeat_obstacle(record, {"avx512_bf16"})
    recorded = {**record, "cpu": {"model": "some EPYC", "flags": ["avx512_bf16"]}}
    assert verify.repeat_obstacle(recorded, {"avx512_bf16"}) is None
    assert "AVX512-BF16" in verify.repeat_obstacle(recorded, set())
    older = {**record, "versions": {**record["versions"], "torch": "0.1"}}
    assert verify.repeat_obstacle(older, {"amx_bf16"}).startswith("trained with torch 0.1")
    fp32 = {**record, "config": {**record["config"], "precision": "fp32"}}
    assert verify.repeat_obstacle(fp32, set()) is None
    assert "fp32 kernels sum otherwise" in verify.repeat_obstacle(fp32, set(), fp32_repeats=False)
    here = {**fp32, "cpu": provenance.cpu_info()}
    assert verify.repeat_obstacle(here, set(), fp32_repeats=False) is None


def test_a_fresh_grid_compared_against_the_stored_one(stored, tmp_path, capsys) -> None:
    fresh = tmp_path / "fresh"
    _smoke_grid(fresh)  # what run_all.sh --fresh does, on the smoke grid of the fixture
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
