"""The grid survives being killed, and one configuration and seed give one result however it runs.

- Kill and resume (docs/guide/decisions.md#profiles-and-budget: resumable after any interruption):
the
  smoke grid is started as a subprocess and its whole process group SIGKILLed again and again (at
  random moments, while a file is being written, and just after a run has started), then resumed; at
  the end every run is complete, no ``*.tmp`` is left, no partial file ever sat under a real name,
  and every result equals an uninterrupted run's.
- Determinism across execution modes: ``dqn.train`` in this process, the grid with one job (in
  this process) and with two (loky worker processes) give the same curve.csv, model.pt tensors and
  greedy.json, for a baseline and for transfers from the same base network.

Both use profiles that take gradient steps (``smoke`` learns from the 5th decision on), so an
interrupted run is compared with an uninterrupted one after real learning. Bit-identity holds on
one machine and torch build with one thread per run; other CPU models, torch versions or thread
counts may round differently, which no test here can see.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest

from _grid_runs import differences, expected_dirs, grid_argv, state_dict, subprocess_env
from shipcolav.agent.checkpoint import prepare_config
from shipcolav.agent.dqn import train
from shipcolav.agent.network import layer_parameters
from shipcolav.agent.transfer import build_network
from shipcolav.runs import results
from shipcolav.study import grid, grid_plan

KILL_SEED = 20240607  # the kill moments are random, and the same every time the test runs
MIN_KILLS = 5
MAX_KILLS = 14  # bounds the test when a targeted kill keeps missing its moment
POLL_S = 0.002


def _group_alive(pgid: int) -> bool:
    """Whether any process of group ``pgid`` is still running (zombies count as gone)."""
    proc = Path("/proc")
    if not proc.is_dir():  # not Linux: ask the kernel for the group as a whole
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return False
        return True
    for stat in proc.glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            return True
    return False


def _kill_group(process: subprocess.Popen) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait(timeout=30)
    deadline = time.monotonic() + 30
    while _group_alive(process.pid):
        assert time.monotonic() < deadline, "a worker of the killed grid survived SIGKILL"
        time.sleep(0.05)


def _tmp_files(root: Path) -> list[Path]:
    return sorted(root.rglob("*.tmp"))


def _new_run_started(root: Path, seen: set[Path]) -> bool:
    """A run directory holding config.json but no result.json that was not there before."""
    for config in (root / "runs").glob("*/*/*/*/" + results.CONFIG_FILE):
        directory = config.parent
        if directory not in seen and not (directory / results.RESULT_FILE).exists():
            return True
    return False


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*") if p.is_file() and p.suffix != ".tmp"}


def _wait_for(process: subprocess.Popen, moment: str, root: Path, rng: random.Random) -> bool:
    """Wait until ``moment`` arrives; False if the grid ended first.

    random: after a random number (1-12) of files have been written since the start, plus a
    random fraction of a second (a moment set by the grid's progress, not by the machine's
    speed); tmp: a ``*.tmp`` file newer than the last kill exists (a write in progress);
    started: a run directory has config.json but no result.json (a run in progress); publish:
    the base network's folder has appeared (mid-copy, or just after it).
    """
    seen = {c.parent for c in (root / "runs").glob("*/*/*/*/" + results.CONFIG_FILE)}
    old_tmp = set(_tmp_files(root))  # left by an earlier kill
    old_files = _files(root)
    new_files = rng.randint(1, 12)
    base = grid_plan.base_checkpoint(root).parent
    while process.poll() is None:
        if moment == "publish" and base.is_dir():  # mid-copy if it has no result.json yet
            return True
        if moment == "random" and len(_files(root) - old_files) >= new_files:
            time.sleep(rng.uniform(0.0, 0.3))
            return process.poll() is None
        if moment == "tmp" and set(_tmp_files(root)) - old_tmp:
            return True
        if moment == "started" and _new_run_started(root, seen):
            return True
        time.sleep(POLL_S if moment != "random" else 0.01)
    return False


def _check_nothing_partial(root: Path) -> list[str]:
    """Every file under its real name is whole: JSON parses, curves read, and every run holding
    result.json passes ``results.load_run`` (its files agree, model.pt is the one recorded)."""
    problems = []
    for path in root.rglob("*.json"):
        try:
            json.loads(path.read_text())
        except ValueError as exc:
            problems.append(f"{path}: {exc}")
    for path in root.rglob(results.CURVE_FILE):
        try:
            results.read_curve(path)
        except results.IncompleteRunError as exc:
            problems.append(str(exc))
    for marker in root.rglob(results.RESULT_FILE):
        try:
            results.load_run(marker.parent)
        except results.IncompleteRunError as exc:
            problems.append(str(exc))
    return problems


@pytest.mark.slow
def test_the_grid_resumes_after_repeated_sigkill_and_matches_an_uninterrupted_run(tmp_path):
    env = subprocess_env()
    reference, killed = tmp_path / "reference", tmp_path / "killed"
    done = subprocess.run(grid_argv(reference), env=env, capture_output=True, text=True,
                          timeout=900, check=False)
    assert done.returncode == 0, done.stderr[-3000:]

    rng = random.Random(KILL_SEED)
    # The targeted moments first, then random ones; targeted ones are retried until they land.
    plan = ["started", "publish", "tmp", "random", "tmp", "random", "started", "random"]
    kills: list[dict] = []
    log = tmp_path / "grid.log"
    while plan and len(kills) < MAX_KILLS:
        moment = plan.pop(0)
        old_tmp = set(_tmp_files(killed))
        with open(log, "ab") as stderr:
            process = subprocess.Popen(grid_argv(killed), env=env, stdout=subprocess.DEVNULL,
                                       stderr=stderr, start_new_session=True)
            try:
                arrived = _wait_for(process, moment, killed, rng)
            finally:
                _kill_group(process)
        if not arrived:  # the grid finished first: nothing left to interrupt
            assert process.returncode == 0, log.read_text()[-3000:]
            break
        tmp_left = sorted(set(_tmp_files(killed)) - old_tmp)
        unfinished = [d for d in expected_dirs(killed)
                      if d.is_dir() and not (d / results.RESULT_FILE).exists()]
        base = grid_plan.base_checkpoint(killed).parent
        kills.append({"moment": moment, "tmp": tmp_left, "unfinished": unfinished,
                      "base_half_published": base.is_dir()
                      and not (base / results.RESULT_FILE).exists()})
        if moment == "tmp" and not tmp_left:  # renamed before the signal came: try again
            plan.insert(0, "tmp")
        assert not _check_nothing_partial(killed), _check_nothing_partial(killed)

    print("kills:", *(f"{k['moment']}: tmp {[t.name for t in k['tmp']]}, "
                      f"{len(k['unfinished'])} run(s) half done, base half published: "
                      f"{k['base_half_published']}" for k in kills), sep="\n  ")
    assert len(kills) >= MIN_KILLS, kills
    assert any(k["moment"] == "tmp" and k["tmp"] for k in kills), "no kill landed mid-write"
    assert any(k["unfinished"] for k in kills), "no kill left a run half done"

    done = subprocess.run(grid_argv(killed), env=env, capture_output=True, text=True,
                          timeout=900, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    summary = json.loads((killed / "grid.json").read_text())
    assert summary["counts"]["failed"] == 0
    # What the last kill left half done was found, reported and redone.
    rerun = {r["run"] for r in summary["runs"] if "rerun" in r}
    for directory in kills[-1]["unfinished"]:
        assert str(directory.relative_to(killed / "runs")) in rerun, (directory, rerun)

    dirs = expected_dirs(killed)
    for directory in dirs:  # complete and consistent (or raises naming it), and it trained
        run = results.load_run(directory)
        assert sum(run.curve["decisions"]) > run.config["learning_starts"], directory
    assert not _tmp_files(killed)
    assert not _check_nothing_partial(killed)
    assert differences(killed, reference, [*dirs, killed / "base"]) == []


# --- Determinism across execution modes -----------------------------------------------------------

# Every run takes gradient steps (learning from the 9th decision on); the transfer runs start from
# the base run's trained layers, and feature extraction must keep them through its own steps.
DETERMINISM = grid_plan.Profile("determinism", seeds=1, episodes=4, base_episodes=12,
                           learning_starts=8,
                           description="test only: three configurations, gradient steps included")
DETERMINISM_CONFIGURATIONS = (("baseline", "0"), ("finetune", "2"), ("feature_extraction", "3"))


@pytest.fixture
def small_grid(monkeypatch):
    """The grid restricted to DETERMINISM's profile and configurations (worker processes get the
    specs and the profile as arguments, so the restriction reaches them)."""
    monkeypatch.setitem(grid_plan.PROFILES, DETERMINISM.name, DETERMINISM)
    monkeypatch.setattr(grid_plan, "CONFIGURATIONS", DETERMINISM_CONFIGURATIONS)
    return DETERMINISM


@pytest.mark.slow
def test_one_configuration_and_seed_give_one_result_alone_or_in_the_grid(tmp_path, small_grid):
    cases = ("base", "case1")
    for jobs in (1, 2):
        out = tmp_path / f"jobs{jobs}"
        summary = grid.run_grid(small_grid.name, out, jobs=jobs, cases=cases, progress=False,
                                base=grid_plan.base_checkpoint(out))
        assert summary["counts"] == {"done": 4, "skipped": 0, "failed": 0}, summary

    alone = tmp_path / "alone"
    base_spec = grid_plan.base_runs(small_grid)[0]
    specs = [base_spec, *grid_plan.expected_runs(small_grid, ("case1",))]
    for spec in specs:
        base = grid_plan.base_checkpoint(alone)
        cfg = prepare_config(grid_plan.make_config(spec, small_grid, base))
        directory = train(cfg, alone, progress=False)
        grid.write_greedy(directory, spec.case)
        if spec == base_spec:
            grid.publish_base(small_grid, alone)

    dirs = [results.run_dir(alone, s.case, s.method, s.level, s.seed) for s in specs]
    for directory in dirs:  # every run took gradient steps
        run = results.load_run(directory)
        assert sum(run.curve["decisions"]) > run.config["learning_starts"] + 5, directory
    for jobs in (1, 2):
        assert differences(alone, tmp_path / f"jobs{jobs}", dirs) == [], jobs
    # Feature extraction kept the trained base network's first three layers, bit for bit.
    base_sd, fe_sd = state_dict(alone / "base"), state_dict(dirs[-1])
    frozen = layer_parameters(build_network("baseline", None, None, None, 0), "3")
    assert {k for k in base_sd if base_sd[k].equal(fe_sd[k])} == set(frozen)


@pytest.mark.slow  # the rerun that trains again retrains a run
def test_a_rerun_that_only_skips_keeps_the_record_of_the_grid_that_trained(tmp_path,
                                                                          smoke_base_grid):
    """grid.json is the record of the invocation that made the runs (its wall time and counts,
    which the report quotes): rerunning the finished grid skips every run and leaves the file
    byte for byte; a rerun that trains again (a run removed) writes its own. The finished grid is
    conftest's smoke base grid (the same runs ``grid --profile smoke --cases base`` trains)."""
    from shipcolav import cli

    out = tmp_path / "out"
    shutil.copytree(smoke_base_grid, out)
    argv = ["grid", "--profile", "smoke", "--out", str(out), "--jobs", "1", "--cases", "base"]
    first = (out / results.GRID_FILE).read_bytes()
    assert json.loads(first)["counts"]["done"] > 0
    assert cli.main(argv) == 0
    assert (out / results.GRID_FILE).read_bytes() == first
    (results.run_dir(out, "base", "baseline", "0", 0) / results.RESULT_FILE).unlink()
    assert cli.main(argv) == 0
    again = json.loads((out / results.GRID_FILE).read_text())
    assert again["counts"]["done"] == 1
