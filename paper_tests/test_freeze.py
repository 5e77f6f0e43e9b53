"""The freeze (SPEC, "The paper's findings"): simulator, scenarios and hyperparameters were frozen
on the base case before any transfer run. Every stored paper run must still be what the current
code would make: a change to a constant of ``shipcolav.config`` or a DQN setting changes the
configuration hash, and this test then names every stored run it would make stale."""

from __future__ import annotations

import json

import pytest

from shipcolav import grid, paths, results
from shipcolav.dqn import config_hash, prepare_config

FREEZE = paths.PAPER_DATA / "base" / "FREEZE.json"


def _stored_runs() -> list[grid.RunSpec]:
    specs = []
    for result in sorted(paths.PAPER_DATA.glob("runs/*/*/layers=*/seed=*/result.json")):
        seed_dir = result.parent
        specs.append(grid.RunSpec(seed_dir.parents[2].name, seed_dir.parents[1].name,
                                  seed_dir.parent.name.split("=", 1)[1],
                                  int(seed_dir.name.split("=", 1)[1])))
    return specs


def test_the_freeze_is_recorded_beside_the_base_network() -> None:
    freeze = json.loads(FREEZE.read_text(encoding="utf-8"))
    base = json.loads((paths.PAPER_DATA / "base" / results.CONFIG_FILE).read_text())
    assert len(freeze["freeze_commit"]) == 40
    assert freeze["base_config_hash"] == base["config_hash"]


@pytest.mark.skipif(not paths.BASE_CHECKPOINT.exists(), reason="no committed base network")
def test_every_stored_run_is_what_the_current_code_would_make() -> None:
    profile = grid.PROFILES["paper"]
    stale = []
    specs = _stored_runs()
    assert specs, "the paper's base runs are committed, so there must be stored runs"
    for spec in specs:
        cfg = prepare_config(grid.make_config(spec, profile, paths.BASE_CHECKPOINT))
        directory = results.run_dir(paths.PAPER_DATA, spec.case, spec.method, spec.level,
                                    spec.seed)
        reason = results.incomplete_reason(directory, config_hash(cfg))
        if reason is not None:
            stale.append(f"{spec.label}: {reason}")
    assert not stale, "stored runs the current code would not make:\n" + "\n".join(stale)
