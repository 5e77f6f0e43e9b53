"""Imazu's 22 situations: each a Gymnasium environment that passes
``check_env``, each meeting every target ship when keeping course, and data/imazu.md's table
equal to what ``shipcolav.sim.case_checks`` computes.

check_env on all 22 ids takes under 4 s with the imports (measured: 3.7 s). Recomputing the whole
table (every scripted escape of every situation) takes a minute or two:
``test_the_stored_table_is_what_the_code_gives`` is marked slow; a fast test recomputes four rows of
it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env

import shipcolav
from shipcolav.sim import case_checks, config, encounters, imazu, scripted
from shipcolav.sim.colregs import Encounter

REPO = Path(__file__).resolve().parents[2]
STORED = REPO / "data" / "imazu.json"
NAMES = list(imazu.CASES)


def test_there_are_22_situations_with_their_ids() -> None:
    assert NAMES == [f"imazu-{n:02d}" for n in range(1, 23)]
    assert shipcolav.IMAZU_ENV_IDS["imazu-07"] == "shipcolav/Imazu07-v0"
    assert [len(imazu.CASES[n].target_ships) for n in NAMES] == [1] * 4 + [2] * 7 + [3] * 11


@pytest.mark.parametrize("name", NAMES)
def test_each_id_passes_check_env(name: str) -> None:
    env = gymnasium.make(shipcolav.IMAZU_ENV_IDS[name])
    assert env.unwrapped.case is imazu.CASES[name]
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("name", NAMES)
def test_keeping_course_meets_every_target_ship_and_collides(name: str) -> None:
    case = imazu.CASES[name]
    assert all(case_checks.meets_every_ship(case))
    assert case_checks.play(name, scripted.keep_course).outcome == "collision"


@pytest.mark.parametrize("name", NAMES)
def test_the_judge_gives_the_intended_types(name: str) -> None:
    """Imazu's intended type for each target ship against the one the COLREG judge latches when
    the ship first comes within R (own ship keeping course). Every situation agrees: no intended
    type is beyond this judge (a disagreement would be reported in data/imazu.md, not bent)."""
    judged = case_checks.play(name, scripted.keep_course).judged
    assert judged == tuple(e.value for e in imazu.INTENDED[name])


def test_the_table_holds_intended_types_written_apart_from_the_judge() -> None:
    """INTENDED is written per ship, from Imazu's situation, and follows the sides: a ship on a
    course through 180-360 crosses from starboard (or meets head-on at 180), 0-180 from port."""
    for ships in imazu.SITUATIONS:
        for course, intent in ships:
            expected = (Encounter.HEAD_ON if course == 180.0 else Encounter.OVERTAKING
                        if course == 0.0 else Encounter.GIVE_WAY if course > 180.0
                        else Encounter.STAND_ON)
            assert intent is expected, (course, intent)


def test_a_ship_to_overtake_is_slower_and_ahead() -> None:
    ts = imazu.CASES["imazu-03"].target_ships[0]
    assert ts.speed == pytest.approx(0.7 * config.SPEED)
    assert ts.y == 0.0 and math.isclose(ts.x, -0.7 * config.IMAZU_DISTANCE)


def _stored_rows() -> dict[str, dict]:
    return {row["case"]: row for row in json.loads(STORED.read_text(encoding="utf-8"))}


@pytest.mark.data
@pytest.mark.parametrize("name", ["imazu-01", "imazu-07", "imazu-19", "imazu-21"])
def test_stored_rows_are_what_the_code_gives(name: str) -> None:
    assert case_checks.situation_row(name) == _stored_rows()[name]


@pytest.mark.data
@pytest.mark.slow
def test_the_stored_table_is_what_the_code_gives() -> None:
    import importlib.util

    spec = importlib.util.spec_from_file_location("imazu_script", REPO / "replication" /
                                                  "imazu.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    rows = script.rows()
    assert rows == list(_stored_rows().values())
    assert (REPO / "data" / "imazu.md").read_text(encoding="utf-8") == script.table(rows)


def test_an_escape_that_follows_the_rules_breaks_none() -> None:
    """The rule check itself: the head-on situation's starboard escape follows the rules, and the
    same situation escaped to port (against Rule 14) is flagged."""
    name, played = case_checks.escape("imazu-01")
    assert played.outcome == "goal" and not played.violated and "rule-abiding" in name
    port = case_checks.play("imazu-01", scripted.FirstTurnThenLookahead(case_checks.PORT))
    assert port.violated


def test_imazu_cases_are_built_in() -> None:
    assert encounters.builtin_names()[5:] == tuple(NAMES)
    assert encounters.resolve("imazu-12") is imazu.CASES["imazu-12"]


def test_the_registered_study_plans_660_runs_from_the_bf16_base() -> None:
    """docs/record/imazu_study.md: 22 situations x 6 lines x seeds 1-5, bf16, 400 episodes."""
    from shipcolav.study import imazu_study

    plan = imazu_study.planned(imazu_study.PROFILES["registered"])
    assert len(plan) == 660
    assert {c.case for c in plan} == set(NAMES) and {c.seed for c in plan} == {1, 2, 3, 4, 5}
    assert {(c.method, c.level) for c in plan} == set(imazu_study.LINES)
    assert all(c.precision == "bf16" and c.reading == "bf16" and c.episodes == 400
               and c.learning_starts == 300 and c.case_spec is not None for c in plan)
    assert {c.checkpoint for c in plan if c.method != "baseline"} == {str(imazu_study.BASE)}


@pytest.mark.skipif(__import__("shipcolav.agent.bf16", fromlist=["x"]).bf16_unavailable()
                    is not None,
                    reason="the study runs in bf16, which this CPU lacks")
@pytest.mark.data
def test_the_study_runs_a_tiny_profile_and_resumes(tmp_path: Path) -> None:
    """Four two-episode runs into tmp_path, then a second call finds them all done."""
    from shipcolav.study import imazu_study

    profile = imazu_study.PROFILES["tiny"]
    first = imazu_study.run(profile, tmp_path)
    assert sorted(first.values()) == ["trained"] * 4, first
    stored = json.loads((tmp_path / "runs" / "imazu-19" / "finetune" / "layers=3" / "seed=1" /
                         "config.json").read_text(encoding="utf-8"))
    assert stored["config"]["case"] == "imazu-19" and stored["config"]["case_spec"]
    again = imazu_study.run(profile, tmp_path)
    assert set(again.values()) == {"done"} and set(again) == set(first)
