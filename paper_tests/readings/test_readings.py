"""Readings (docs/guide/decisions.md#readings, ``shipcolav.readings``; their reasons,
docs/record/readings.md): documented, keyed by what they change, applied by one method
(``Reading.apply``), and the ``head-on`` reading judged as the paper builds case 2 while every
other case keeps its meaning.
"""

from __future__ import annotations

import dataclasses
import json
import statistics
import subprocess
import sys
from collections import Counter

import numpy as np
import pytest

from _grid_runs import subprocess_env
from _scripts import load_script
from shipcolav import paths, readings
from shipcolav.analysis import load
from shipcolav.runs import identity, stored_paths
from shipcolav.runs.run_config import DQNConfig, config_hash
from shipcolav.sim import scripted
from shipcolav.sim.cases import TARGET_CASES
from shipcolav.sim.env import ShipEnv

readings_doc = load_script("readings_doc")

# --- The registry ------------------------------------------------------------------------------


def test_every_reading_documents_every_change() -> None:
    assert readings.names()[0] == readings.REFERENCE
    fields = {f.name for f in dataclasses.fields(DQNConfig)}
    for reading in readings.READINGS.values():
        assert reading.summary and reading.changes, reading.name
        assert all(len(change) > 20 for change in reading.changes), reading.name
        assert set(reading.dqn) <= fields, reading.name
        json.dumps(reading.definition())  # JSON-ready: it enters the configuration hash
        assert reading.compare_with in readings.names()


def test_the_readings_page_gives_a_reason_for_every_change_in_its_order() -> None:
    """docs/record/readings.md: one numbered reason per change, and the generated parts (the
    table of definitions, the template's projection) are what replication/readings_doc.py
    writes."""
    page = readings_doc.PAGE.read_text(encoding="utf-8")
    for reading in readings.READINGS.values():
        found = readings_doc.reasons(reading.name, page)
        assert len(found) == len(reading.changes), (reading.name, found)
        assert all(len(reason) > 15 for reason in found), reading.name
    for markers, block in ((readings_doc.MARKERS, readings_doc.table()),
                           (readings_doc.PROJECTION_MARKERS, readings_doc.projection())):
        begin, end = markers
        assert page.split(begin, 1)[1].split(end, 1)[0].strip("\n") == block, (
            "docs/record/readings.md is stale: run replication/readings_doc.py")


def test_a_reading_without_its_reasons_is_found() -> None:
    page = readings_doc.PAGE.read_text(encoding="utf-8")
    cut = page.replace("2. [Run in bf16](#run-in-bf16).\n\n## `schedule`", "\n## `schedule`")
    assert cut != page
    assert len(readings_doc.reasons("exploit-early", cut)) == 1
    assert readings_doc.reasons("nope", page) == []


def test_an_unknown_reading_is_refused_in_one_line_naming_the_known_ones() -> None:
    known = ", ".join(readings.names())
    with pytest.raises(ValueError, match=f"unknown reading 'nope'; known: {known}$"):
        readings.get_reading("nope")
    with pytest.raises(ValueError, match="nope"):
        DQNConfig(reading="nope")
    with pytest.raises(ValueError, match="nope"):
        readings.env_kwargs("nope")
    with pytest.raises(ValueError, match="unknown head_on 'nope'; choose sectors or route"):
        ShipEnv("case2", head_on="nope")
    with pytest.raises(ValueError, match="head_on_half_sector_deg goes with head_on='route'"):
        ShipEnv("case2", head_on="route")
    done = subprocess.run([sys.executable, "-m", "shipcolav", "grid", "--reading", "nope"],
                          env=subprocess_env(), capture_output=True, text=True, timeout=120,
                          check=False)
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert [ln for ln in done.stderr.splitlines() if ln.strip()] == [
        f"error: unknown reading 'nope'; known: {', '.join(readings.names())}"]


@pytest.mark.data
def test_a_reading_s_runs_are_keyed_by_what_it_changes(monkeypatch) -> None:
    reference = config_hash(DQNConfig())
    stored = json.loads((paths.PAPER_DATA / "base" / "config.json").read_text())["config_hash"]
    assert reference == stored, "the reference's runs keep their hash"
    assert config_hash(DQNConfig(reading="head-on")) != reference
    early = DQNConfig(reading="exploit-early", **readings.READINGS["exploit-early"].dqn)
    assert config_hash(early) != config_hash(dataclasses.replace(early, reading="reference"))
    template = DQNConfig(reading="template", **readings.READINGS["template"].dqn)
    assert config_hash(template) != config_hash(dataclasses.replace(template, reading="reference"))
    # Editing a reading after its runs exist makes them stale.
    before = config_hash(DQNConfig(reading="head-on"))
    edited = dataclasses.replace(readings.READINGS["head-on"],
                                 simulator={"head_on": "route", "head_on_half_sector_deg": 30.0})
    monkeypatch.setitem(readings.READINGS, "head-on", edited)
    assert config_hash(DQNConfig(reading="head-on")) != before


def test_a_configuration_must_carry_its_reading_s_settings() -> None:
    with pytest.raises(ValueError, match="exploration_fraction"):
        DQNConfig(reading="exploit-early")  # 0.5, the reference's
    early = readings.READINGS["exploit-early"].dqn
    assert DQNConfig(reading="exploit-early", **early).reading == "exploit-early"


def test_a_reading_applies_itself_to_a_run_s_settings() -> None:
    """``Reading.apply``: the reading's DQN settings over a run's, its name set; a setting the
    caller keeps stays as given, for DQNConfig to refuse; the reference changes nothing."""
    early = readings.READINGS["exploit-early"]
    settings = {"episodes": 30, "exploration_fraction": 0.5, "precision": "fp32", "gamma": 0.9}
    applied = early.apply(settings)
    assert applied == {"episodes": 30, "exploration_fraction": 0.1, "precision": "bf16",
                       "gamma": 0.9, "reading": "exploit-early"}
    assert settings["exploration_fraction"] == 0.5  # not changed in place
    assert DQNConfig(**applied).exploration_fraction == 0.1
    kept = early.apply(settings, keep=("exploration_fraction",))
    assert (kept["exploration_fraction"], kept["precision"]) == (0.5, "bf16")
    with pytest.raises(ValueError, match="sets exploration_fraction = 0.1, the configuration "
                                         "has 0.5"):
        DQNConfig(**kept)
    template = readings.READINGS["template"]
    assert template.apply({"episodes": 400})["episodes"] == template.dqn["episodes"]
    assert readings.apply("template", {}) == {**template.dqn, "reading": "template"}
    assert readings.apply(readings.REFERENCE, settings) == {**settings, "reading": "reference"}
    with pytest.raises(ValueError, match="unknown reading 'nope'"):
        readings.apply("nope", settings)


def test_only_the_readings_read_a_reading_s_dqn_settings() -> None:
    """Every other module applies a reading through ``Reading.apply`` (and hands its simulator
    settings over with ``Reading.env_kwargs``)."""
    import ast

    package = paths.REPO_ROOT / "src" / "shipcolav"
    readers = []
    for path in sorted(package.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Attribute) and node.attr in ("dqn", "simulator") and \
                    not ast.unparse(node.value).endswith(("agent", "shipcolav")):
                readers.append(f"{path.relative_to(package)}:{node.lineno}")
    assert {r.split(":")[0] for r in readers} == {"readings/__init__.py"}, readers


def test_a_reading_reuses_only_the_cases_it_neither_retrains_nor_omits() -> None:
    assert readings.READINGS["head-on"].reused_cases() == ("case1", "case3", "case4")
    assert readings.READINGS["exploit-early"].reused_cases() == ()
    template = readings.READINGS["template"]  # the whole learner: nothing reused
    assert (template.cases, template.omitted, template.reused_cases()) == (
        ("case1", "case2", "case3", "case4"), (), ())
    assert "omitted" not in template.definition()  # it changes no run
    planted = readings.Reading("x", "x", (), cases=("case1",), omitted=("case2", "case3"))
    assert planted.reused_cases() == ("case4",)
    with pytest.raises(ValueError, match="registered cases"):
        readings.Reading("x", "x", (), cases=("case1",), registered_cases=("case2",))
    with pytest.raises(ValueError, match="omitted cases"):
        readings.Reading("x", "x", (), cases=("case1",), omitted=("case1",))
    with pytest.raises(ValueError, match=r"sets episodes, so it cannot reuse the reference's "
                                         r"\['case2', 'case3', 'case4'\]"):
        readings.Reading("x", "x", (), dqn={"episodes": 10}, cases=("case1",))


@pytest.mark.data
def test_the_schedule_reading_s_numbers_are_the_reference_data_s() -> None:
    results = [json.loads(p.read_text()) for p in
               sorted(paths.PAPER_DATA.glob("runs/*/*/layers=*/seed=*/result.json"))]
    assert len(results) == 410
    per_episode = statistics.median(r["decisions"] / r["episodes"] for r in results)
    assert round(per_episode, 2) == readings.SCHEDULE_DECISIONS_PER_EPISODE
    assert max(r["decisions"] for r in results) == readings.SCHEDULE_LONGEST_RUN
    dqn = readings.READINGS["schedule"].dqn
    assert dqn["learning_starts"] == dqn["target_sync"] == round(10 * per_episode)
    assert dqn["buffer_size"] >= readings.SCHEDULE_LONGEST_RUN


# --- head-on: case 2 carries its head-on rule; nothing else changes ------------------------------


def _first_judgement(case: str, reading: str, policy) -> str | None:
    """How target ship 2 is judged when it first comes within R along ``policy``'s path."""
    env = ShipEnv(case, **readings.env_kwargs(reading))
    env.reset(seed=0)
    while env.outcome is None:
        for step in env.trace_action(policy(env)):
            judged = step["colregs"][1][0]
            if judged is not None:
                env.close()
                return judged
    env.close()
    return None


@pytest.mark.parametrize("path", ["keep_course", "turn_right"])
def test_case_2_s_paths_of_the_paper_meet_target_ship_2_head_on(path: str) -> None:
    policy = {"keep_course": scripted.keep_course,
              "turn_right": scripted.FirstTurnThenLookahead(6)}[path]
    assert _first_judgement("case2", "head-on", policy) == "head-on"
    if path == "turn_right":  # what the reading corrects: the reference judges it stand-on
        assert _first_judgement("case2", "reference", policy) == "crossing stand-on"


def test_random_episodes_of_case_2_never_meet_target_ship_2_head_on_in_the_reference() -> None:
    """The measurement the reading rests on (its ``why``)."""
    counts = {}
    for reading in ("reference", "head-on"):
        env = ShipEnv("case2", **readings.env_kwargs(reading))
        rng, seen = np.random.default_rng(0), Counter()
        for _ in range(100):
            env.reset(seed=0)
            first, done = None, False
            while not done:
                _, _, terminated, truncated, info = env.step(int(rng.integers(7)))
                first = first or info["colregs"][1][0]
                done = terminated or truncated
            seen[first] += 1
        counts[reading] = seen
    assert counts["reference"] == Counter({"crossing give-way": 53, "crossing stand-on": 47})
    assert counts["head-on"] == Counter({"head-on": 100})


@pytest.mark.data
def test_head_on_changes_no_other_case_and_no_other_ship() -> None:
    """Statically, no target ship of the base case or cases 1, 3, 4 (nor case 2's target ship 1)
    is a head-on ship; and the simulator's fingerprint of those cases is the reference's, so their
    runs are reused, not retrained."""
    import math

    from shipcolav.sim.scenarios import CASES

    half = math.radians(readings.HEAD_ON_ROUTE_HALF_SECTOR_DEG)
    ships = {name: ShipEnv.head_on_ships(case, half) for name, case in CASES.items()}
    assert ships == {"base": frozenset(), "case1": frozenset(), "case2": frozenset({1}),
                     "case3": frozenset(), "case4": frozenset()}
    definition = readings.READINGS["head-on"]
    unchanged = tuple(c for c in CASES if c not in definition.cases)
    assert unchanged == ("base", "case1", "case3", "case4") and definition.base == "reference"
    stored = json.loads((paths.PAPER_DATA / "base" / "FREEZE.json").read_text())
    fingerprint = identity.behaviour_fingerprint("head-on", unchanged)
    assert identity.fingerprint_differences(
        {c: stored["behaviour_fingerprint"][c] for c in unchanged}, fingerprint) == []


# --- The grid and the study of a reading ---------------------------------------------------------


@pytest.mark.data
def test_a_reading_s_grid_trains_only_what_it_changes(tmp_path) -> None:
    out = tmp_path / "head-on"
    done = subprocess.run(
        [sys.executable, "-m", "shipcolav", "grid", "--profile", "smoke", "--reading", "head-on",
         "--out", str(out), "--jobs", "2"],
        env=subprocess_env(), capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    trained = sorted(p.parent.relative_to(out / "runs").as_posix()
                     for p in out.glob("runs/*/*/layers=*/seed=*/result.json"))
    assert len(trained) == 10 and all(t.startswith("case2/") for t in trained), trained
    for name in trained:
        config = json.loads((out / "runs" / name / "config.json").read_text())
        assert config["config"]["reading"] == "head-on"
        if "/baseline/" not in name:
            assert config["config"]["base_config_hash"] == json.loads(
                (paths.PAPER_DATA / "base" / "config.json").read_text())["config_hash"]
    assert not (out / "base").exists(), "head-on keeps the reference's base network"


def test_a_reading_s_study_reuses_the_reference_s_unchanged_cases(tmp_path) -> None:
    from _fake_study import write_study

    reference = write_study(tmp_path / "data", seeds=(0, 1), episodes=3, profile="quick")
    own = write_study(tmp_path / "data" / "readings" / "head-on", seeds=(0, 1), episodes=3,
                      cases=("case2",), profile="quick")
    assert own.exists()
    loaded = load.load_reading("head-on", reference_root=reference)
    assert {case for case, _, _ in loaded.runs} == set(TARGET_CASES)
    assert all(r.path.is_relative_to(own) == (case == "case2")
               for (case, _, _), group in loaded.runs.items() for r in group)


@pytest.mark.slow
def test_base_per_seed_transfers_each_seed_from_its_own_base_run(tmp_path) -> None:
    """Two seeds of the smoke profile: the reference grid, then the base-per-seed reading against
    it; its base runs must repeat the reference's curves, and target seed s start from base s."""
    import hashlib

    from shipcolav.runs import results
    from shipcolav.study import grid, grid_plan

    profile = dataclasses.replace(grid_plan.PROFILES["smoke"], name="smoke2", seeds=2)
    # base-per-seed runs in bf16 against the bf16 reading; its fp32 twin tests the mechanism on
    # any CPU (bf16 needs AMX), against the reference
    fp32_twin = dataclasses.replace(readings.READINGS["base-per-seed"], name="per-seed-fp32",
                                    dqn={}, compare_with=readings.REFERENCE)
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(grid_plan.PROFILES, "smoke2", profile)
        mp.setitem(readings.READINGS, "per-seed-fp32", fp32_twin)
        mp.setattr(grid_plan, "CONFIGURATIONS", (("baseline", "0"), ("finetune", "2")))
        reference, out = tmp_path / "reference", tmp_path / "per-seed"
        grid.run_grid("smoke2", reference, jobs=1, cases=("base",), progress=False,
                      base=grid_plan.base_checkpoint(reference))
        summary = grid.run_grid("smoke2", out, jobs=1, cases=("base", "case1"), progress=False,
                                reading="per-seed-fp32", reference_root=reference)
    assert summary["counts"]["failed"] == 0, summary
    for seed in (0, 1):
        run = results.run_dir(out, "case1", "finetune", "2", seed)
        config = json.loads((run / "config.json").read_text())["config"]
        expected = stored_paths.relative_path(grid_plan.per_seed_base(out, seed), out)
        assert config["checkpoint"] == expected
        base_model = grid_plan.per_seed_base(out, seed).read_bytes()
        assert hashlib.sha256(base_model).hexdigest() == json.loads(
            (grid_plan.per_seed_base(out, seed).parent / "result.json").read_text())["model_sha256"]
    # a base run that differs from the reference's is refused before any transfer
    victim = results.run_dir(reference, "base", "baseline", "0", 1) / "curve.csv"
    victim.write_text(victim.read_text() + "\n")
    with pytest.raises(RuntimeError, match=r"seeds \[1\]"):
        grid.check_base_curves(profile, out, reference)


@pytest.mark.data
def test_base_per_seed_repeats_the_bf16_reading_s_base_runs() -> None:
    """It runs in bf16, so its retrained base runs are checked against the bf16 reading's."""
    from shipcolav.study import grid, grid_plan

    reading = readings.READINGS["base-per-seed"]
    assert (reading.dqn["precision"], reading.compare_with) == ("bf16", "bf16")
    profile = grid_plan.PROFILES["paper"]
    assert grid.compared_root(reading, profile) == paths.reading_data("bf16")
    assert grid.compared_root(readings.READINGS["head-on"], profile) == paths.PAPER_DATA
    stored = paths.PAPER_DATA / "readings" / "bf16" / "runs" / "base" / "baseline" / "layers=0"
    assert len(list(stored.glob("seed=*/curve.csv"))) == profile.seeds  # what it must repeat


@pytest.mark.data
def test_base_per_seed_s_runs_without_a_transfer_repeat_the_bf16_reading_s() -> None:
    """base-per-seed changes only where a transfer starts, so its base runs and its baselines
    (fresh networks) must be the bf16 reading's runs again, curve.csv byte for byte: evidence that
    bf16 training repeats bit for bit across sessions, and that the reading changes nothing else."""
    ours = paths.PAPER_DATA / "readings" / "base-per-seed" / "runs"
    theirs = paths.PAPER_DATA / "readings" / "bf16" / "runs"
    curves = sorted(ours.glob("*/baseline/layers=0/seed=*/curve.csv"))
    if not curves:
        pytest.skip("no base-per-seed run is stored yet")
    differ = [str(c.relative_to(ours)) for c in curves
              if c.read_bytes() != (theirs / c.relative_to(ours)).read_bytes()]
    assert not differ, f"base-per-seed runs that differ from the bf16 reading's: {differ}"
