"""The freeze (docs/guide/decisions.md#findings-and-the-freeze): simulator, scenarios and
hyperparameters were frozen on the base case before any transfer run. Every stored paper run must
still be what the current code would make:

* its identity: a change to any declared simulator constant (``identity.IDENTITY_CONSTANTS``: the
  paper's constants, ``SUBSTEPS``, ``MAX_PIECE``, the case geometry, the frame's colours; see
  ``test_identity.py``) or a DQN setting
  changes the configuration hash, and this test then names every stored run it would make stale;
* its behaviour: scripted and seeded random episodes in every case give the returns, outcomes,
  actions and frames recorded in FREEZE.json (``identity.behaviour_fingerprint``), so a changed
  line of simulator code is caught even where no constant moved.

The learner's behaviour is pinned by the golden replay (``test_golden.py``)."""

from __future__ import annotations

import json

import pytest

from shipcolav import paths
from shipcolav.agent.checkpoint import prepare_config
from shipcolav.runs import identity, results
from shipcolav.runs.run_config import config_hash
from shipcolav.study import grid_plan, reproduce

pytestmark = pytest.mark.data  # every test here reads the committed runs

FREEZE = reproduce.FREEZE


def _stored_runs() -> list[grid_plan.RunSpec]:
    specs = []
    for result in sorted(paths.PAPER_DATA.glob("runs/*/*/layers=*/seed=*/result.json")):
        seed_dir = result.parent
        specs.append(grid_plan.RunSpec(seed_dir.parents[2].name, seed_dir.parents[1].name,
                                  seed_dir.parent.name.split("=", 1)[1],
                                  int(seed_dir.name.split("=", 1)[1])))
    return specs


def _freeze() -> dict:
    if not FREEZE.is_file():
        pytest.fail(f"{FREEZE} is missing: the freeze is committed beside the base network")
    return json.loads(FREEZE.read_text(encoding="utf-8"))


def test_the_freeze_is_recorded_beside_the_base_network() -> None:
    freeze = _freeze()
    base = json.loads((paths.PAPER_DATA / "base" / results.CONFIG_FILE).read_text())
    assert len(freeze["freeze_commit"]) == 40
    assert freeze["base_config_hash"] == base["config_hash"]
    assert freeze["hash_version"] == identity.HASH_VERSION


def test_the_simulator_behaves_as_at_the_freeze() -> None:
    _freeze()
    differences = reproduce.freeze_differences()
    assert not differences, (
        "the simulator no longer does what it did when the stored runs were made:\n  "
        + "\n  ".join(differences[:20]))


def test_every_stored_run_is_what_the_current_code_would_make() -> None:
    if not paths.BASE_CHECKPOINT.exists():
        pytest.fail(f"{paths.BASE_CHECKPOINT} is missing: the base network is committed")
    profile = grid_plan.PROFILES["paper"]
    stale = []
    specs = _stored_runs()
    assert specs, "the paper's base runs are committed, so there must be stored runs"
    for spec in specs:
        cfg = prepare_config(grid_plan.make_config(spec, profile, paths.BASE_CHECKPOINT))
        directory = results.run_dir(paths.PAPER_DATA, spec.case, spec.method, spec.level,
                                    spec.seed)
        reason = results.incomplete_reason(directory, config_hash(cfg))
        if reason is not None:
            stale.append(f"{spec.label}: {reason}")
    assert not stale, "stored runs the current code would not make:\n" + "\n".join(stale)
