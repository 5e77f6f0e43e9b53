"""Every boundary refuses bad input in one line, exits non-zero and writes nothing; bad data on disk
is detected, reported and redone by the grid, and never read as data by the study or its scripts.

Boundaries: the command line (``python -m shipcolav grid|train|evaluate``, run as subprocesses,
all at once), the library (``DQNConfig``, ``grid.run_grid``), checkpoints (missing, truncated,
foreign, stale), result directories (truncated curve.csv, invalid result.json, another
configuration hash), the output directory (under a file, read-only) and a full disk.
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from _fake_study import write_run, write_study
from _grid_runs import subprocess_env
from shipcolav import cli, paths
from shipcolav.agent.checkpoint import write_checkpoint
from shipcolav.agent.transfer import build_network
from shipcolav.analysis import load
from shipcolav.runs import atomic, results
from shipcolav.runs.run_config import DQNConfig, config_hash
from shipcolav.study import grid

REPLICATION = Path(__file__).resolve().parents[2] / "replication"
STALE_HASH = "0123456789ab"


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory) -> dict[str, Path]:
    """A good base checkpoint and its broken variants: missing, truncated, foreign, stale."""
    root = tmp_path_factory.mktemp("checkpoints")
    cfg = DQNConfig(episodes=3)
    net = build_network("baseline", None, None, None, seed=0)
    good = root / "good.pt"
    write_checkpoint(good, net.state_dict(), cfg.to_dict(), config_hash(cfg))
    truncated = root / "truncated.pt"
    truncated.write_bytes(good.read_bytes()[:2000])
    foreign = root / "foreign.pt"  # a torch file, but not ours: a bare state dict
    torch.save(net.state_dict(), foreign)
    text = root / "notes.pt"
    text.write_text("not a checkpoint at all\n")
    stale = root / "stale.pt"  # records a hash its own configuration does not give
    write_checkpoint(stale, net.state_dict(), cfg.to_dict(), STALE_HASH)
    a_file = root / "a_file"
    a_file.write_text("")
    return {"good": good, "missing": root / "absent.pt", "truncated": truncated,
            "foreign": foreign, "text": text, "stale": stale, "file": a_file}


# (command, flags, text the one error line must name); {name} is a path of ``checkpoints``.
BAD_COMMAND_LINES = [
    ("grid", ["--profile", "bogus"], "bogus"),
    ("grid", ["--backend", "spark"], "spark"),
    ("grid", ["--cases", "base", "case9"], "case9"),
    ("grid", ["--jobs", "0"], "got 0"),
    ("grid", ["--jobs", "-2"], "got -2"),
    ("grid", ["--jobs", "two"], "'two'"),
    ("grid", ["--scheduler", "tcp://127.0.0.1:1"], "--scheduler needs --backend dask"),
    ("grid", ["--base", "{missing}"], "does not exist"),
    ("grid", ["--base", "{truncated}"], "truncated"),
    ("grid", ["--base", "{foreign}"], "not a shipcolav checkpoint"),
    ("grid", ["--base", "{text}"], "not a shipcolav checkpoint"),
    ("grid", ["--base", "{stale}"], STALE_HASH),
    ("grid", ["--out", "{file}/sub", "--cases", "base"], "a_file"),
    ("grid", ["--out", "{file}", "--cases", "base"], "a_file is a file"),
    ("train", ["--case", "case9"], "case9"),
    ("train", ["--method", "bogus"], "bogus"),
    ("train", ["--method", "baseline", "--layers", "2"], "--layers 2"),
    ("train", ["--method", "feature-extraction", "--layers", "4+2fc", "--from-checkpoint",
               "{good}"], "4+2fc"),
    ("train", ["--method", "finetune", "--layers", "5", "--from-checkpoint", "{good}"], "'5'"),
    ("train", ["--episodes", "0"], "'0'"),
    ("train", ["--episodes", "-4"], "'-4'"),
    ("train", ["--seed", "-1"], "'-1'"),
    ("train", ["--method", "finetune", "--layers", "2", "--from-checkpoint", "{foreign}"],
     "not a shipcolav checkpoint"),
    ("train", ["--method", "finetune", "--layers", "2", "--from-checkpoint", "{stale}"],
     STALE_HASH),
    ("train", ["--out", "{file}/sub"], "a_file is not a directory"),
    ("evaluate", ["--model", "{text}", "--case", "base", "--episodes", "1"],
     "not a shipcolav checkpoint"),
]


def _argv(command: str, flags: list[str], checkpoints: dict[str, Path], out: Path) -> list[str]:
    flags = [f.format(**checkpoints) for f in flags]
    defaults = {"grid": ["--profile", "smoke", "--out", str(out), "--jobs", "1"],
                "train": ["--out", str(out), "--episodes", "2"],
                "evaluate": ["--out", str(out / "e.json")]}[command]
    # Later flags win with argparse: the case's own --out, --jobs or --profile replaces the default.
    return [command, *defaults, *flags]


def _one_line_refusal(code: int, stderr: str, named: str, out: Path) -> list[str]:
    """What is wrong with a refusal: exit status 2, one error line naming ``named``, no
    traceback, nothing written. Empty when it is right."""
    lines = [line for line in stderr.splitlines() if "error:" in line]
    return [problem for problem, bad in (
        (f"exit status {code}", code != 2),
        ("a traceback", "Traceback" in stderr),
        (f"error lines {lines} do not name {named!r} once",
         len(lines) != 1 or named not in lines[0]),
        (f"{out} was written", out.exists()),
    ) if bad]


IDS = [f"{c}{''.join(f[:2])}" for c, f, _ in BAD_COMMAND_LINES]


@pytest.mark.parametrize("command, flags, named", BAD_COMMAND_LINES, ids=IDS)
def test_a_bad_command_line_fails_in_one_line_and_writes_nothing(tmp_path, capsys, checkpoints,
                                                                 command, flags, named):
    out = tmp_path / "out"
    try:
        code = cli.main(_argv(command, flags, checkpoints, out))
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    assert _one_line_refusal(code, capsys.readouterr().err, named, out) == []


@pytest.mark.slow
def test_every_bad_command_line_fails_the_same_as_python_m_shipcolav(tmp_path, checkpoints):
    """The same refusals through the real entry point, all started at once (each one is mostly
    interpreter and torch start-up)."""
    started = []
    for i, (command, flags, named) in enumerate(BAD_COMMAND_LINES):
        out = tmp_path / f"out{i}"
        argv = [sys.executable, "-m", "shipcolav", *_argv(command, flags, checkpoints, out)]
        process = subprocess.Popen(argv, env=subprocess_env(), stdout=subprocess.DEVNULL,
                                   stderr=subprocess.PIPE, text=True)
        started.append((IDS[i], process, named, out))
    problems = {}
    for name, process, named, out in started:
        _, stderr = process.communicate(timeout=600)
        found = _one_line_refusal(process.returncode, stderr, named, out)
        if found:
            problems[name] = (found, stderr[-500:])
    assert problems == {}


@contextlib.contextmanager
def _read_only_directory(path: Path):
    """``path`` as a directory nobody can write into, root included: ``chmod 500`` for a normal
    user; for root (who ignores permission bits) the immutable attribute (``chattr +i``), or else
    a read-only tmpfs mounted there. Fails, naming what was tried, when none works."""
    path.mkdir()
    if os.geteuid() != 0:
        path.chmod(0o500)
        try:
            yield path
        finally:
            path.chmod(0o700)
        return
    tried = []
    for lock, unlock in ((["chattr", "+i", str(path)], ["chattr", "-i", str(path)]),
                         (["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(path)],
                          ["umount", str(path)])):
        try:
            done = subprocess.run(lock, capture_output=True, text=True, timeout=30, check=False)
        except FileNotFoundError as exc:
            tried.append(f"{lock[0]}: {exc}")
            continue
        if done.returncode == 0:
            try:
                yield path
            finally:
                subprocess.run(unlock, capture_output=True, timeout=30, check=False)
            return
        tried.append(f"{' '.join(lock[:2])}: {done.stderr.strip()}")
    pytest.fail("cannot make a directory read-only for root here: " + "; ".join(tried))


def test_a_read_only_output_directory_is_refused_in_one_line(tmp_path):
    with _read_only_directory(tmp_path / "read_only") as read_only:
        probe = read_only / "probe"
        with pytest.raises(OSError):
            probe.mkdir()  # the mechanism works: nothing can be created there
        for command, extra in (("grid", ["--profile", "smoke", "--cases", "base"]),
                               ("train", ["--episodes", "2"])):
            for out in (read_only, read_only / "sub"):
                done = subprocess.run([sys.executable, "-m", "shipcolav", command, "--out",
                                       str(out), *extra], env=subprocess_env(),
                                      capture_output=True, text=True, timeout=300, check=False)
                assert done.returncode == 2, (command, out, done.stderr)
                assert "Traceback" not in done.stderr
                lines = [line for line in done.stderr.splitlines() if "error:" in line]
                assert len(lines) == 1 and str(read_only) in lines[0], done.stderr
        assert list(read_only.iterdir()) == []


# --- The library's own boundaries -----------------------------------------------------------------


@pytest.mark.parametrize("fields, named", [
    ({"case": "case9"}, "case9"),
    ({"method": "transfer"}, "transfer"),
    ({"method": "finetune", "level": "6", "checkpoint": "x.pt"}, "'6'"),
    ({"method": "feature_extraction", "level": "4+2fc", "checkpoint": "x.pt"}, "4+2fc"),
    ({"method": "baseline", "level": "2"}, "'2'"),
    ({"method": "baseline", "checkpoint": "x.pt"}, "x.pt"),
    ({"method": "finetune", "level": "2"}, "needs a base checkpoint"),
    ({"episodes": 0}, "episodes"),
    ({"episodes": -5}, "-5"),
    ({"episodes": 2.5}, "2.5"),
    ({"seed": -1}, "-1"),
    ({"seed": 1.5}, "1.5"),
])
def test_a_bad_configuration_is_refused_naming_the_value(fields, named):
    with pytest.raises(ValueError, match=named.replace("+", r"\+")):
        DQNConfig(**fields)


@pytest.mark.parametrize("kwargs, named", [
    ({"profile_name": "bogus"}, "bogus"),
    ({"backend": "spark"}, "spark"),
    ({"cases": ("case9",)}, "case9"),
    ({"jobs": 0}, "got 0"),
    ({"jobs": -1}, "got -1"),
    ({"backend": "loky", "scheduler": "tcp://127.0.0.1:1"}, "--scheduler"),
])
def test_run_grid_refuses_bad_arguments_before_writing(tmp_path, kwargs, named):
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=named):
        grid.run_grid(**{"profile_name": "smoke", "out": out, "progress": False, **kwargs})
    assert not out.exists()


def test_the_grid_checks_an_external_base_before_training_anything(tmp_path, checkpoints):
    for name in ("missing", "truncated", "foreign", "stale"):
        out = tmp_path / name
        with pytest.raises(ValueError, match=str(checkpoints[name])):
            grid.run_grid("smoke", out, jobs=1, progress=False, base=checkpoints[name],
                          cases=("base", "case1"))
        assert not out.exists(), name
    assert grid.check_base(checkpoints["good"]) == config_hash(DQNConfig(episodes=3))


# --- Bad data on disk: the grid redoes it, the study refuses it -----------------------------------


def _truncate(path: Path, n: int = 3) -> None:
    """Cut the last n bytes, as a write stopped short (``...,0.05\\n`` -> ``...,0.0``)."""
    path.write_bytes(path.read_bytes()[:-n])


def _set_hash(directory: Path, value: str) -> None:
    for name in (results.CONFIG_FILE, results.RESULT_FILE):
        data = json.loads((directory / name).read_text())
        data["config_hash"] = value
        atomic.write_json(directory / name, data)


DAMAGE = {
    "truncated_curve": lambda d: _truncate(d / results.CURVE_FILE),
    "curve_cut_at_a_row": lambda d: (d / results.CURVE_FILE).write_text(
        "".join((d / results.CURVE_FILE).read_text().splitlines(keepends=True)[:-1])),
    "garbage_cell": lambda d: (d / results.CURVE_FILE).write_text(
        (d / results.CURVE_FILE).read_text().replace(",", ",x", 9)),
    "invalid_result_json": lambda d: _truncate(d / results.RESULT_FILE, 20),
    "result_json_not_an_object": lambda d: (d / results.RESULT_FILE).write_text("[1, 2]\n"),
    "config_hash_mismatch": lambda d: _set_hash(d, "feedfacecafe"),
    "result_hash_mismatch": lambda d: atomic.write_json(d / results.RESULT_FILE, {
        **json.loads((d / results.RESULT_FILE).read_text()), "config_hash": "feedfacecafe"}),
    "truncated_model": lambda d: _truncate(d / results.MODEL_FILE, 1000),
    "killed_before_result": lambda d: (d / results.RESULT_FILE).unlink(),
}


@pytest.fixture(scope="module")
def pristine_base_run(tmp_path_factory) -> Path:
    """A smoke-profile base run trained by the grid (in this process, one job)."""
    out = tmp_path_factory.mktemp("pristine")
    summary = grid.run_grid("smoke", out, jobs=1, cases=("base",), progress=False)
    assert summary["counts"]["done"] == 1
    return out


@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_the_grid_reports_and_redoes_a_damaged_run(tmp_path, pristine_base_run, damage):
    out = tmp_path / "out"
    shutil.copytree(pristine_base_run, out)
    directory = results.run_dir(out, "base", "baseline", "0", 0)
    curve = (directory / results.CURVE_FILE).read_bytes()
    expected = results.load_run(directory).config_hash
    DAMAGE[damage](directory)
    assert str(directory) in results.incomplete_reason(directory, expected)

    summary = grid.run_grid("smoke", out, jobs=1, cases=("base",), progress=False)
    (report,) = summary["runs"]
    assert report["status"] == "done" and report["rerun"].startswith(
        "runs/base/baseline/layers=0/seed=0"), report  # named from the results root
    assert (directory / results.CURVE_FILE).read_bytes() == curve
    results.load_run(directory)


def test_a_damaged_greedy_rollout_is_redrawn_without_retraining(tmp_path, pristine_base_run):
    out = tmp_path / "out"
    shutil.copytree(pristine_base_run, out)
    greedy = results.run_dir(out, "base", "baseline", "0", 0) / results.GREEDY_FILE
    whole = json.loads(greedy.read_text())
    _truncate(greedy, 40)
    summary = grid.run_grid("smoke", out, jobs=1, cases=("base",), progress=False)
    assert summary["runs"][0]["status"] == "skipped"
    assert json.loads(greedy.read_text()) == whole


@pytest.mark.parametrize("damage", ["truncated_curve", "curve_cut_at_a_row", "garbage_cell",
                                    "invalid_result_json", "result_json_not_an_object",
                                    "result_hash_mismatch", "killed_before_result"])
def test_the_study_never_reads_a_damaged_run_as_data(tmp_path, damage):
    data = write_study(tmp_path / "data", seeds=(0, 1), episodes=4, cases=("case1",),
                       profile="quick")
    victim = results.run_dir(data, "case1", "finetune", "3", 1)
    DAMAGE[damage](victim)
    with pytest.raises(load.StudyDataError, match=str(victim)):
        load.load_study(data, cases=("case1",))


# --- Figures and claims refuse bad data (SHIPCOLAV_DATA / SHIPCOLAV_FIGURES) ----------------------


def _bad_study(root: Path) -> tuple[Path, list[Path]]:
    """A quick-profile study with three bad runs: one seed short of episodes, one seed missing,
    one seed made by another configuration hash."""
    data = write_study(root, seeds=(0, 1, 2), episodes=4, profile="quick")
    short = write_run(data, "case1", "finetune", "2", 1, [1.0, 2.0, 3.0])
    missing = results.run_dir(data, "case2", "baseline", "0", 2)
    shutil.rmtree(missing)
    foreign = write_run(data, "case2", "feature_extraction", "4", 0, [0.0] * 4,
                        config_hash="feedfacecafe")
    return data, [short, missing, foreign]


def test_the_study_names_every_bad_run_and_averages_none(tmp_path):
    data, bad = _bad_study(tmp_path / "data")
    with pytest.raises(load.StudyDataError) as refused:
        load.load_study(data, cases=("case1", "case2"))
    message = str(refused.value)
    assert "nothing was averaged" in message
    assert all(str(path) in message for path in bad), message
    assert "3 episodes" in message and "missing" in message and "feedfacecafe" in message


@pytest.mark.parametrize("script, flags, named", [
    ("fig7", [], (0, 1, 2)),
    ("claims", ["--strict"], (0, 1, 2)),
    # By default the claims report treats a missing run as "pending" (grid still training), but
    # a short or foreign run is still refused.
    ("claims", [], (0, 2)),
])
def test_figure_and_claims_scripts_refuse_bad_data_by_name(tmp_path, script, flags, named):
    data, bad = _bad_study(tmp_path / "data")
    env = {**subprocess_env(), "SHIPCOLAV_DATA": str(data),
           "SHIPCOLAV_FIGURES": str(tmp_path / "figures"), "MPLBACKEND": "Agg"}
    before = sorted(tmp_path.rglob("*"))
    done = subprocess.run([sys.executable, str(REPLICATION / f"{script}.py"), *flags], env=env,
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 1, done.stdout + done.stderr
    assert "Traceback" not in done.stderr, done.stderr
    assert all(str(bad[i]) in done.stderr for i in named), done.stderr
    assert sorted(tmp_path.rglob("*")) == before  # no figure, no claims.csv, no REPORT.md


# --- A full disk ----------------------------------------------------------------------------------


class _FullDisk(io.BufferedIOBase):
    """A file that takes half of what is written, then fails as a full disk does."""

    def __init__(self, raw):
        self.raw = raw

    def write(self, data):
        self.raw.write(bytes(data)[: len(data) // 2])
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    def fileno(self):
        return self.raw.fileno()

    def __exit__(self, *exc):
        self.raw.close()


def _fail(where: str, monkeypatch) -> None:
    def enospc(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    if where == "write":
        monkeypatch.setattr(atomic, "open", lambda path, mode: _FullDisk(open(path, mode)),
                            raising=False)
    else:
        monkeypatch.setattr(os, where, enospc)


@pytest.mark.parametrize("where", ["write", "fsync", "replace"])
def test_a_full_disk_leaves_no_file_under_its_real_name(tmp_path, monkeypatch, where):
    old = tmp_path / "result.json"
    old.write_text('{"episodes": 1}\n')
    new = tmp_path / "curve.csv"
    _fail(where, monkeypatch)
    for path in (old, new):
        with pytest.raises(OSError) as failed:
            atomic.atomic_write_bytes(path, b"x" * 100_000)
        assert failed.value.errno == errno.ENOSPC
    monkeypatch.undo()
    assert old.read_text() == '{"episodes": 1}\n'  # the old file, whole
    assert not new.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.json"]  # no .tmp left


def test_a_full_disk_fails_the_run_and_the_resumed_grid_redoes_it(tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    write_bytes = atomic.atomic_write_bytes

    def no_room_for_models(path, data):
        if Path(path).name == results.MODEL_FILE:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        write_bytes(path, data)

    monkeypatch.setattr(atomic, "atomic_write_bytes", no_room_for_models)
    argv = ["--profile", "smoke", "--out", str(out), "--jobs", "1", "--cases", "base"]
    assert cli.main(["grid", *argv]) == 1
    err = capsys.readouterr().err
    assert "FAILED base/baseline/layers=0/seed=0" in err and "No space left" in err
    directory = results.run_dir(out, "base", "baseline", "0", 0)
    assert not (directory / results.RESULT_FILE).exists()
    assert not list(out.rglob("*.tmp"))

    monkeypatch.undo()
    assert cli.main(["grid", *argv]) == 0
    assert "rerun base/baseline/layers=0/seed=0" in capsys.readouterr().err
    results.load_run(directory)
    assert paths.DATA != out  # nothing of this reached the repository's data/
