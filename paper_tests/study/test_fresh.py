"""``bash run_all.sh --fresh DIR --profile smoke`` end to end: the smoke grid retrained from scratch
into DIR and every run compared with the committed one in data/smoke (``verify --against``).

Bit for bit where this CPU is of the machine kind that made the committed smoke runs (their
config.json's "machine": ``provenance.machine_kind``): exit status 0 and ``N of N the same``.
On a CPU of another kind (or under the AVX2 emulation) the kernels differ, the 41 tiny runs
carry no statistics, and verify reports them as "cannot repeat here" (exit status 3) or the
same (0); the test then passes and says so in one line naming both kinds. A run that differs on
the kind that made it fails.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import pytest

from shipcolav import paths
from shipcolav.runs import provenance, results
from shipcolav.study import grid_plan

REPO = paths.REPO_ROOT
STORED = paths.profile_data("smoke")
PROFILE = grid_plan.get_profile("smoke")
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
    return sorted(p.parent for p in (STORED / "runs").glob(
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
    from shipcolav import cli
    from shipcolav.design import readings
    from shipcolav.study import fresh, verify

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
    names = {run.relative_to(STORED).as_posix() for run in _stored_runs()}
    expected = {f"runs/{spec.label}" for spec in
                [*grid_plan.base_runs(PROFILE), *grid_plan.expected_runs(PROFILE)]}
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
    assert stored, f"no smoke runs are stored under {STORED}: bash run_all.sh --profile smoke"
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
    names = {run.relative_to(STORED).as_posix() for run in stored}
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
