"""The library refuses bad input by name; bad data on disk is detected, reported and redone by the
grid, and never read as data by the study or its scripts (the command line's refusals are
cli/test_cli.py's).

Boundaries: the library (``DQNConfig``, ``grid.run_grid``), checkpoints (missing, truncated,
foreign, stale), result directories (truncated curve.csv, invalid result.json, another
configuration hash), the figure and claims scripts, and a full disk.
"""

from __future__ import annotations

import errno
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from _checkpoints import GOOD_CONFIG, broken_checkpoints
from _fake_study import write_run, write_study
from _grid_runs import subprocess_env
from shipcolav import cli, paths
from shipcolav.analysis import load
from shipcolav.runs import atomic, results
from shipcolav.runs.run_config import DQNConfig, config_hash
from shipcolav.study import grid

REPLICATION = Path(__file__).resolve().parents[2] / "replication"


@pytest.fixture(scope="module")
def checkpoints(tmp_path_factory) -> dict[str, Path]:
    """A good base checkpoint and its broken variants: missing, truncated, foreign, stale."""
    return broken_checkpoints(tmp_path_factory.mktemp("checkpoints"))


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
    assert grid.check_base(checkpoints["good"]) == config_hash(GOOD_CONFIG)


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
def pristine_base_run(smoke_base_grid) -> Path:
    """A smoke-profile base run trained by the grid (conftest's, shared; each test copies it)."""
    assert json.loads((smoke_base_grid / results.GRID_FILE).read_text())["counts"]["done"] == 1
    return smoke_base_grid


MODEL_DAMAGE = "truncated_model"
"""The damage to the network, which data/smoke does not commit."""


@pytest.mark.parametrize("damage", [pytest.param(d, marks=pytest.mark.slow) if d == MODEL_DAMAGE
                                    else d for d in sorted(DAMAGE)])
def test_every_damage_is_found_and_named_by_the_completeness_check(tmp_path, request, damage):
    """On a copy of the committed smoke base run (data/smoke): finding damage needs no retraining,
    and any CPU reads the stored run as complete. A damaged network, on the trained smoke grid's
    run (which has one)."""
    out = tmp_path / "out"
    root = (request.getfixturevalue("pristine_base_run") if damage == MODEL_DAMAGE
            else paths.PAPER_DATA / "smoke")
    directory = results.run_dir(out, "base", "baseline", "0", 0)
    shutil.copytree(results.run_dir(root, "base", "baseline", "0", 0), directory)
    expected = results.load_run(directory).config_hash
    assert results.incomplete_reason(directory, expected) is None
    DAMAGE[damage](directory)
    assert str(directory) in results.incomplete_reason(directory, expected)


@pytest.mark.slow  # each redo retrains the run; the completeness check above finds each damage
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


@pytest.mark.slow  # on the trained smoke base grid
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
    # The claims script's refusals run in process in the fast tier (data/test_claims.py); here
    # through the script's own command line, with the slow tests.
    pytest.param("claims", ["--strict"], (0, 1, 2), marks=pytest.mark.slow),
    # By default the claims report treats a missing run as "pending" (grid still training), but
    # a short or foreign run is still refused.
    pytest.param("claims", [], (0, 2), marks=pytest.mark.slow),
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


@pytest.mark.slow  # the resumed grid retrains the run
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
