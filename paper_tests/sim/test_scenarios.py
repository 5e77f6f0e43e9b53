"""The base case and target cases 1-4 of §4.1 (Fig. 4), and the minimal ship domain of §4.2.1.

These tests are what keep the scenarios honest. The paper describes each case by the behaviour it
calls for (docs/guide/decisions.md#cases): in the base case the own ship must give way to a ship
crossing from starboard, turn right and pass astern; case 1 is the same task with a lighter ship;
case 2 adds a head-on ship (turn right for both); case 3 adds a ship from port, close, that standing
on does not avoid (turn right); case 4 adds a close ship from starboard that a right turn runs into
(the learner must break the rule and turn left). The geometry is ours (Imazu convention, Sawada et
al. 2021), so each statement is checked here by running scripted policies that read the true state
through the real environment:

* ``keep_course``: Table 1's a4 at every decision;
* ``FirstTurnThenLookahead(a)``: action ``a`` first ("turn early"), then at each decision the
  action that, previewed on the simulator two decisions deep, ends nearest the waypoint without a
  collision ("then go to the waypoint").

Observed outcomes and returns (``FirstTurnThenLookahead`` = FTTL):

| case  | keep course       | FTTL(6) right 25 | FTTL(0) left 25  |
|-------|-------------------|------------------|------------------|
| base  | collision, -921.4 | goal, 1249.5     | goal, 1230.5     |
| case1 | collision, -921.4 | goal, 1204.3     | goal, 1261.7     |
| case2 | collision, -967.1 | goal, 1249.5     | goal, 1240.5     |
| case3 | collision, -921.4 | goal, 1249.5     | collision, -968.8|
| case4 | collision, -951.4 | collision, -958.8| goal, 1185.5     |
"""

from __future__ import annotations

import dataclasses
import math
import re

import pytest

from shipcolav.sim import config
from shipcolav.sim.cases import CASE_NAMES
from shipcolav.sim.dynamics import BASE_SHIP, CASE1_SHIP, ShipState, Steering, straight_line
from shipcolav.sim.scenarios import CASES, MEETING_TIME, Case, TargetShip, get_case, in_ship_domain
from shipcolav.sim.scripted import FirstTurnThenLookahead, keep_course, rollout

NM = 1852.0


# --- the cases as data ----------------------------------------------------------------------------
def test_the_five_cases_are_frozen_entries_of_one_registry() -> None:
    """§4.1 / docs/guide/decisions.md#cases: the five cases are entries of one dict, named as the
    package names them, each a frozen Case; get_case returns the same object."""
    assert tuple(CASES) == CASE_NAMES == ("base", "case1", "case2", "case3", "case4")
    for name, case in CASES.items():
        assert isinstance(case, Case) and case.name == name
        assert get_case(name) is case
        with pytest.raises(dataclasses.FrozenInstanceError):
            case.name = "other"  # type: ignore[misc]


@pytest.mark.parametrize("name", ["case5", "Base", "", None, 3])
def test_unknown_case_is_refused_by_name(name: object) -> None:
    """docs/guide/decisions.md#cases: a case that does not exist is a ValueError that names it."""
    with pytest.raises(ValueError, match=re.escape(repr(name))):
        get_case(name)  # type: ignore[arg-type]


def test_imazu_start_and_waypoint() -> None:
    """§4.1 (Imazu convention, docs/guide/decisions.md#cases): the own ship starts 6 nm = 11112 m
    south of the meeting point heading north, its waypoint 6 nm north of it; keeping course it would
    reach the meeting point after 11112 / 15 = 740.8 s (MEETING_TIME)."""
    assert MEETING_TIME == pytest.approx(740.8)
    for case in CASES.values():
        assert case.own_start == (-6 * NM, 0.0, 0.0)
        assert case.waypoint == (6 * NM, 0.0)


def test_case1_differs_from_base_only_in_the_own_ship() -> None:
    """§4.1: "The own-ship dynamics are changed in case 1; the DCPA and applicable COLREG remain
    the same as the base case since the target-ship setting is unchanged ... the moment of inertia
    is 50; the rudder gain is 0.05"."""
    base, case1 = CASES["base"], CASES["case1"]
    assert (case1.own_ship.K, case1.own_ship.T) == (0.05, 50.0)
    assert case1.own_ship == CASE1_SHIP and base.own_ship == BASE_SHIP
    assert dataclasses.replace(case1, name=base.name, description=base.description,
                               label=base.label, title=base.title,
                               own_ship=base.own_ship) == base


def test_target_ships_per_case() -> None:
    """§4.1, Fig. 4: the base case and case 1 have one target ship, crossing from starboard
    (heading west); cases 2-4 keep it and add target ship 2: head-on (heading south) in case 2,
    from port (heading east) in case 3, from starboard (heading west) in case 4. Every target ship
    keeps the own ship's speed of 15 m/s ("Target-ship 2 shares the same velocity as target-ship
    1")."""
    ts1 = CASES["base"].target_ships[0]
    assert len(CASES["base"].target_ships) == len(CASES["case1"].target_ships) == 1
    assert ts1.course_deg == 270.0
    courses = {"case2": 180.0, "case3": 90.0, "case4": 270.0}
    for name, course in courses.items():
        first, second = CASES[name].target_ships
        assert first == ts1
        assert second.course_deg == course
    for case in CASES.values():
        assert all(ts.speed == config.SPEED for ts in case.target_ships)


def test_imazu_target_ships_reach_the_meeting_point_with_the_own_ship() -> None:
    """§4.1 (Imazu convention, docs/guide/decisions.md#cases): target ship 1 (all cases) and target
    ship 2 of case 2 start on a 6 nm circle and reach the meeting point at MEETING_TIME, when the
    own ship would, keeping course: same DCPA (0) for both ships of case 2."""
    aimed = [CASES["base"].target_ships[0], CASES["case2"].target_ships[1]]
    for ts in aimed:
        assert math.hypot(ts.x, ts.y) == pytest.approx(6 * NM)
        assert straight_line(ts.x, ts.y, ts.course, ts.speed, MEETING_TIME) == pytest.approx(
            (0.0, 0.0), abs=1e-6)
    own_at_meeting = straight_line(*CASES["base"].own_start[:2], 0.0, config.SPEED, MEETING_TIME)
    assert own_at_meeting == pytest.approx((0.0, 0.0), abs=1e-6)


def test_close_target_ships_aim_where_a_full_turn_puts_the_own_ship() -> None:
    """§4.1 cases 3 and 4 (ours: scenarios.py): target ship 2 comes from port (case 3) or
    starboard (case 4) and aims at the point the own ship reaches 250 s into a full 25 deg turn
    towards it, (-7796, -+1624) m. Checked against the dynamics: Steering from the start for 250 s
    lands within 1 m of that point, and target ship 2 is there at 250 s."""
    for case_name, change_deg, sign in (("case4", 25.0, 1.0), ("case3", -25.0, -1.0)):
        state = ShipState(*CASES[case_name].own_start)
        steering = Steering(BASE_SHIP, state, math.radians(change_deg))
        for _ in range(50):
            steering.advance(5.0)
        assert math.hypot(state.x + 7796.0, state.y - sign * 1624.0) < 1.0
        ts2 = CASES[case_name].target_ships[1]
        assert straight_line(ts2.x, ts2.y, ts2.course, ts2.speed, 250.0) == pytest.approx(
            (-7796.0, sign * 1624.0), abs=1e-6)


def test_close_target_ships_are_within_R_from_the_start() -> None:
    """§4.1: in cases 3 and 4 target ship 2 is "closer" and "in the mandatory collision avoidance
    zone" when it matters: it starts at 6315 m (between r = 3704 m and R = 9260 m) and comes
    within r after 140 s if the own ship keeps course (closest 1470 m at 290 s, outside the domain),
    long before target ship 1 does (which starts 15.7 km away)."""
    own = CASES["case3"].own_start
    for name in ("case3", "case4"):
        ts1, ts2 = CASES[name].target_ships
        assert math.hypot(ts2.x - own[0], ts2.y - own[1]) == pytest.approx(6315.4, abs=1.0)
        assert math.hypot(ts1.x - own[0], ts1.y - own[1]) == pytest.approx(15715.0, abs=1.0)
        x2, y2 = straight_line(ts2.x, ts2.y, ts2.course, ts2.speed, 140.0)
        ox, oy = straight_line(own[0], own[1], 0.0, config.SPEED, 140.0)
        assert math.hypot(x2 - ox, y2 - oy) < config.COLREG_r


# --- the minimal ship domain, §4.2.1 --------------------------------------------------------------
@pytest.mark.parametrize(
    ("heading_deg", "point", "inside"),
    [
        # heading north: 1200 m along x, 480 m along y
        (0.0, (1200.0, 0.0), True), (0.0, (1201.0, 0.0), False),
        (0.0, (-1200.0, 0.0), True), (0.0, (-1201.0, 0.0), False),
        (0.0, (0.0, 480.0), True), (0.0, (0.0, 481.0), False),
        (0.0, (0.0, -480.0), True), (0.0, (0.0, -481.0), False),
        (0.0, (0.0, 1199.0), False),  # 1199 m abeam is far outside the 480 m half axis
        # heading east: the long axis turns with the ship
        (90.0, (0.0, 1200.0), True), (90.0, (0.0, 1201.0), False),
        (90.0, (480.0, 0.0), True), (90.0, (481.0, 0.0), False),
        (90.0, (1199.0, 0.0), False),
        # heading 030: along (cos 30, sin 30), across (-sin 30, cos 30)
        (30.0, (1199.0 * math.cos(math.radians(30)), 1199.0 * math.sin(math.radians(30))), True),
        (30.0, (1201.0 * math.cos(math.radians(30)), 1201.0 * math.sin(math.radians(30))), False),
        (30.0, (-479.0 * math.sin(math.radians(30)), 479.0 * math.cos(math.radians(30))), True),
        (30.0, (-481.0 * math.sin(math.radians(30)), 481.0 * math.cos(math.radians(30))), False),
        # an off-axis point: (along, across) = (1000, 300): (1000/1200)^2 + (300/480)^2 = 1.085
        (0.0, (1000.0, 300.0), False), (0.0, (1000.0, 250.0), True),  # 0.694 + 0.271 = 0.966
    ],
)
def test_in_ship_domain_edges(heading_deg: float, point: tuple[float, float],
                              inside: bool) -> None:
    """§4.2.1: the minimal domain is an ellipse with "the major axis along the own-ship's moving
    direction", half axes 4L = 1200 m and 1.6L = 480 m (L = 300 m); the boundary counts as in.
    Ship at (0, 0); points on each axis and 1 m outside, for three headings."""
    assert (config.DOMAIN_HALF_MAJOR, config.DOMAIN_HALF_MINOR) == (1200.0, 480.0)
    assert in_ship_domain(0.0, 0.0, math.radians(heading_deg), *point) is inside


def test_in_ship_domain_moves_with_the_ship() -> None:
    """§4.2.1: the domain is centred on the ship: 1100 m ahead of a ship at (5000, -3000) heading
    south is (3900, -3000), inside; 1100 m abeam of it is outside."""
    south = math.pi
    assert in_ship_domain(5000.0, -3000.0, south, 3900.0, -3000.0)
    assert not in_ship_domain(5000.0, -3000.0, south, 5000.0, -4100.0)


def test_case_refuses_a_target_ship_starting_inside_the_domain() -> None:
    """§4.2.1: a target ship inside the minimal domain is a collision, so a case that starts with
    one is not a scenario: the ValueError names the ship."""
    own_x = -6 * NM
    with pytest.raises(ValueError, match="'intruder'"):
        Case("bad", "target ship 500 m ahead", target_ships=(
            TargetShip("intruder", own_x + 500.0, 0.0, 180.0),))
    with pytest.raises(ValueError, match="'abeam'"):
        Case("bad", "target ship 400 m abeam", target_ships=(
            TargetShip("abeam", own_x, 400.0, 0.0),))
    Case("ok", "target ship 600 m abeam", target_ships=(TargetShip("clear", own_x, 600.0, 0.0),))


def test_target_ship_refuses_non_finite_values() -> None:
    """§4.1: a target ship's start and course are numbers; the error names the ship and field."""
    with pytest.raises(ValueError, match="'ts'.*course_deg.*nan"):
        TargetShip("ts", 0.0, 0.0, math.nan)


# --- scripted policies through every case ---------------------------------------------------------
_ROLLOUTS: dict[tuple[str, str], dict] = {}


def run(case: str, policy_name: str) -> dict:
    """One scripted episode, cached (the environment is deterministic)."""
    key = (case, policy_name)
    if key not in _ROLLOUTS:
        policy = keep_course if policy_name == "keep" else FirstTurnThenLookahead(
            int(policy_name.removeprefix("first")))
        _ROLLOUTS[key] = rollout(case, policy)
    return _ROLLOUTS[key]


@pytest.mark.parametrize("case", CASE_NAMES)
def test_keeping_course_collides_in_every_case(case: str) -> None:
    """§4.1: keeping course collides in the base case ("turn right, pass astern": target ship 1
    reaches the meeting point with the own ship) and therefore in every case, which all keep
    target ship 1. Observed: collision after 12 decisions (36 steps, 720 s) in every case; returns
    -921.4 (base, case 1, case 3), -967.1 (case 2), -951.4 (case 4)."""
    result = run(case, "keep")
    assert result["outcome"] == "collision"
    assert result["decisions"] == 12 and result["sim_steps"] == 36


@pytest.mark.parametrize("case", ["base", "case1", "case2", "case3"])
def test_turning_right_early_reaches_the_goal(case: str) -> None:
    """§4.1: base "turn right, pass astern, reach the waypoint"; case 1 "same task"; case 2 "turn
    right for both"; case 3 "the learning agent should learn to avoid collisions by turning
    right": a 25 deg starboard turn first, then steering for the waypoint, reaches the goal with a
    return above 1000 (observed 1204-1250)."""
    result = run(case, "first6")
    assert result["outcome"] == "goal"
    assert result["return"] > 1000.0


@pytest.mark.parametrize("first", [4, 5, 6])
def test_case4_every_starboard_turn_collides(first: int) -> None:
    """§4.1, case 4: "target-ship 2 is too close to the own-ship; if the own-ship turns right, a
    collision will happen between the own-ship and target-ship 2": a 15, 20 or 25 deg starboard
    turn first collides within that first action."""
    result = run("case4", f"first{first}")
    assert result["outcome"] == "collision"
    assert result["decisions"] == 1


def test_case4_turning_left_reaches_the_goal() -> None:
    """§4.1, case 4: "the own-ship will learn to take mandatory collision avoidance actions against
    the COLREG to avoid collisions ... the largest reward for reaching the waypoint will be gained
    at the last step": a 25 deg port turn first reaches the goal, with COLREG penalties on the way
    (observed return 1185.5, R_colregs -50)."""
    result = run("case4", "first0")
    assert result["outcome"] == "goal"
    assert result["terms"]["colregs"] < 0.0
    assert result["return"] > 1000.0


@pytest.mark.parametrize("first", [0, 1, 2])
def test_case3_port_turns_collide(first: int) -> None:
    """§4.1, case 3: target ship 2 comes from port, "already in the mandatory collision avoidance
    zone": a 25, 20 or 15 deg port turn first runs into it within that first action, so turning
    left is not an option (and keeping course collides with target ship 1, above)."""
    result = run("case3", f"first{first}")
    assert result["outcome"] == "collision"
    assert result["decisions"] == 1


def test_case3_right_beats_left_and_case4_left_beats_right() -> None:
    """§4.1: each case's geometry makes its described behaviour the better one
    (docs/guide/decisions.md#cases): in case 3 the starboard-first episode returns more than the
    port-first one (which collides), in case 4 the other way round."""
    assert run("case3", "first6")["return"] > run("case3", "first0")["return"]
    assert run("case4", "first0")["return"] > run("case4", "first6")["return"]


def test_scripted_goal_episodes_take_about_the_straight_run_time() -> None:
    """§3.2.2 / §4.1: a turn-early goal episode takes 72-79 simulation steps (1440-1580 s of
    simulated time, against 1482 s for the 12 nm straight run less the 1 nm goal radius: 1358 s)
    in only 4-6 decisions, because each 25 deg action lasts 17-25 steps (test_dynamics)."""
    for case in ("base", "case1", "case2", "case3"):
        result = run(case, "first6")
        assert 3 <= result["decisions"] <= 12
        assert 60 <= result["sim_steps"] <= 90
