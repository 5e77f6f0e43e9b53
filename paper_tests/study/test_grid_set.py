"""``grid --set FIELD=VALUE``: a grid of other ``DQNConfig`` settings, explored without registering
a reading, trains into a scratch ``--out`` only. Its runs record the setting and carry a hash of
their own (never one of the stored study's), and it is refused in one ``error:`` line, exit status
2 and nothing written, without an ``--out``, with an ``--out`` inside data/, and for a field or a
value ``train`` would refuse."""

from __future__ import annotations

import dataclasses
import json

import pytest

from shipcolav import cli, paths
from shipcolav.runs import results
from shipcolav.runs.run_config import config_hash
from shipcolav.study import grid_command, grid_plan

BASE_RUN = grid_plan.RunSpec("base", "baseline", "0", 0)


@pytest.mark.slow  # trains the smoke base runs
def test_a_set_learning_rate_trains_runs_of_their_own_into_the_scratch_root(tmp_path,
                                                                           capsys) -> None:
    out = tmp_path / "explore"
    status = cli.main(["grid", "--profile", "smoke", "--set", "learning_rate=0.001", "--out",
                       str(out), "--cases", "base", "--jobs", "1"])
    assert status == 0, capsys.readouterr().err
    stored = json.loads((results.run_dir(out, *dataclasses.astuple(BASE_RUN))
                         / results.CONFIG_FILE).read_text(encoding="utf-8"))
    assert stored["config"]["learning_rate"] == 0.001
    smoke = grid_plan.PROFILES["smoke"]
    smoke_hash = config_hash(grid_plan.make_config(BASE_RUN, smoke,
                                                   grid_plan.base_checkpoint(out)))
    assert stored["config_hash"] != smoke_hash  # not the smoke grid's run
    made = results.run_dir(paths.profile_data("smoke"), *dataclasses.astuple(BASE_RUN))
    if (made / results.CONFIG_FILE).is_file():  # a smoke grid made here: not its run either
        assert stored["config_hash"] != json.loads(
            (made / results.CONFIG_FILE).read_text(encoding="utf-8"))["config_hash"]
    grid = json.loads((out / results.GRID_FILE).read_text(encoding="utf-8"))
    assert grid["profile"]["settings"] == [["learning_rate", 0.001]]


def test_a_grid_without_set_records_its_profile_as_before() -> None:
    record = grid_plan.profile_record(grid_plan.PROFILES["smoke"])
    assert "settings" not in record and record["name"] == "smoke"


@pytest.mark.parametrize(("argv", "words"), [
    (["--set", "learning_rate=0.001"], "needs --out DIR"),
    (["--set", "learning_rate=0.001", "--out", "DATA/scratch"], "is inside"),
    (["--set", "learning_rate=0.001", "--out", "DATA"], "is inside"),
    (["--set", "learnin_rate=0.001", "--out", "TMP"], "no field 'learnin_rate'"),
    (["--set", "learning_rate=fast", "--out", "TMP"], "learning_rate=fast: learning_rate takes"),
    (["--set", "learning_rate=-1", "--out", "TMP"], "learning_rate must be positive"),
    (["--set", "loss=l1", "--out", "TMP"], "loss is one of huber, mse"),
    (["--set", "double_dqn=maybe", "--out", "TMP"], "double_dqn takes true or false"),
    (["--set", "seed=3", "--out", "TMP"], "the grid sets seed itself"),
    (["--set", "gamma=0.9", "gamma=0.8", "--out", "TMP"], "gamma: given twice"),
    (["--set", "learning_rate", "--out", "TMP"], "'learning_rate' is not FIELD=VALUE"),
])
def test_a_refused_set_is_one_error_line_and_writes_nothing(tmp_path, monkeypatch, capsys,
                                                             argv, words) -> None:
    def must_not_run(*_args, **_kwargs):
        raise AssertionError("the grid ran")

    monkeypatch.setattr(grid_command, "run_grid", must_not_run)
    scratch = tmp_path / "out"
    argv = [str(paths.PAPER_DATA) + a[4:] if a.startswith("DATA") else
            str(scratch) if a == "TMP" else a for a in argv]
    assert cli.main(["grid", "--profile", "smoke", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --set") and words in err[0], err
    assert not scratch.exists() and not (paths.PAPER_DATA / "scratch").exists()
