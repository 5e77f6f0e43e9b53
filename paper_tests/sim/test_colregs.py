"""COLREG situations, §2.1 (Fig. 1) and §4.2.2: encounter types, zones, and what follows the rule.

Sectors (docs/guide/decisions.md#encounter-sectors; the paper's Fig. 1 draws them without numbers),
by the relative bearing beta of the target from the own bow and beta_t of the own ship from the
target's bow, clockwise:

* head-on: each within +-6 deg of the other's bow (COLREG Rule 14);
* crossing give-way: target on the starboard side, beta up to 112.5 deg (Rule 15);
* overtaken: target in the stern sector, 112.5 <= beta <= 247.5 (the own ship stands on);
* crossing stand-on: target on the port side, beta from 247.5 deg (Rule 17);
* overtaking: own ship abaft the target's beam (112.5 <= beta_t <= 247.5), target not astern
  (Rule 13: the overtaking ship keeps clear).

Ships are placed by hand at 5 km, 0.1 deg either side of each edge. Own ship at the origin heading
north (x north, y east, headings clockwise from north, as at sea).
"""

from __future__ import annotations

import math

import pytest

from shipcolav.sim import config
from shipcolav.sim.colregs import (
    Encounter,
    Zone,
    colreg_zone,
    encounter_type,
    follows_rule,
    range_opening,
    relative_bearing,
)
from shipcolav.sim.env import ShipEnv

OWN = (0.0, 0.0, 0.0)
D = 5000.0  # m, between the ships
EPS = 0.1  # deg either side of an edge


def place(beta_deg: float, beta_t_deg: float) -> tuple[float, float, float]:
    """A target ship at D m and relative bearing ``beta_deg`` from the own bow, heading so that
    the own ship lies at relative bearing ``beta_t_deg`` from the target's bow (the bearing from
    the target to the own ship is beta + 180, so the target heads beta + 180 - beta_t)."""
    b = math.radians(beta_deg)
    return (D * math.cos(b), D * math.sin(b), math.radians(beta_deg + 180.0 - beta_t_deg))


def test_place_gives_the_bearings_asked_for() -> None:
    """§2.1: the helper above puts the target where the relative bearings say."""
    for beta, beta_t in [(10.0, 300.0), (200.0, 45.0), (359.0, 1.0)]:
        target = place(beta, beta_t)
        assert math.degrees(relative_bearing(*OWN, *target[:2])) == pytest.approx(beta)
        assert math.degrees(relative_bearing(*target, *OWN[:2])) == pytest.approx(beta_t)


def test_relative_bearing_hand_values() -> None:
    """§2.1: relative bearing is clockwise from the bow in [0, 360): a point north-east of a ship
    heading north is at 45 deg; of a ship heading east, at 315 deg; due west of a ship heading
    north, at 270 deg."""
    assert math.degrees(relative_bearing(0, 0, 0, 1000, 1000)) == pytest.approx(45.0)
    assert math.degrees(relative_bearing(0, 0, math.pi / 2, 1000, 1000)) == pytest.approx(315.0)
    assert math.degrees(relative_bearing(0, 0, 0, 0, -1000)) == pytest.approx(270.0)


def test_hand_placed_classic_encounters() -> None:
    """Fig. 1 (a): the five situations with ships placed by hand. Own ship at the origin heading
    north; target at (5000, 5000) heading west: crossing from starboard, give way; at
    (5000, -5000) heading east: from port, stand on; dead ahead at 9000 m heading south: head-on;
    3000 m astern heading north: it overtakes us (we stand on); 3000 m ahead heading north (we are
    faster): we overtake."""
    w, e, s, n = (math.radians(a) for a in (270, 90, 180, 0))
    assert encounter_type(OWN, (5000.0, 5000.0, w)) is Encounter.GIVE_WAY
    assert encounter_type(OWN, (5000.0, -5000.0, e)) is Encounter.STAND_ON
    assert encounter_type(OWN, (9000.0, 0.0, s)) is Encounter.HEAD_ON
    assert encounter_type(OWN, (-3000.0, 100.0, n)) is Encounter.OVERTAKEN
    assert encounter_type(OWN, (3000.0, 0.0, n)) is Encounter.OVERTAKING


@pytest.mark.parametrize(
    ("beta", "beta_t", "expected"),
    [
        # head-on: both bearings within +-6 deg (mutual)
        (6.0 - EPS, 0.0, Encounter.HEAD_ON),
        (6.0 + EPS, 0.0, Encounter.GIVE_WAY),
        (360.0 - 6.0 + EPS, 0.0, Encounter.HEAD_ON),
        (360.0 - 6.0 - EPS, 0.0, Encounter.STAND_ON),
        (0.0, 6.0 - EPS, Encounter.HEAD_ON),
        (0.0, 6.0 + EPS, Encounter.GIVE_WAY),  # target dead ahead, not mutual: starboard side
        (0.0, 360.0 - 6.0 + EPS, Encounter.HEAD_ON),
        (0.0, 360.0 - 6.0 - EPS, Encounter.GIVE_WAY),
        (3.0, 3.0, Encounter.HEAD_ON),
        (3.0, 357.0, Encounter.HEAD_ON),
    ],
)
def test_head_on_sector_edges(beta: float, beta_t: float, expected: Encounter) -> None:
    """§2.1, Fig. 1 (a): head-on only when each ship sees the other within +-6 deg of its bow
    (HEAD_ON_HALF_SECTOR_DEG, COLREG Rule 14). Just outside, a target on the starboard bow is a
    starboard crossing (give way) and one on the port bow a port crossing (stand on); a target
    exactly dead ahead that does not see us ahead counts as starboard (the cautious side)."""
    assert config.HEAD_ON_HALF_SECTOR_DEG == 6.0
    assert encounter_type(OWN, place(beta, beta_t)) is expected


@pytest.mark.parametrize(
    ("beta", "beta_t", "expected"),
    [
        # starboard crossing ends at 112.5 deg (22.5 deg abaft the starboard beam)
        (112.5 - EPS, 300.0, Encounter.GIVE_WAY),
        (112.5 + EPS, 300.0, Encounter.OVERTAKEN),
        (90.0, 270.0, Encounter.GIVE_WAY),  # classic: target on the beam, own on its port beam
        (45.0, 315.0, Encounter.GIVE_WAY),
        # port crossing starts at 247.5 deg
        (247.5 - EPS, 60.0, Encounter.OVERTAKEN),
        (247.5 + EPS, 60.0, Encounter.STAND_ON),
        (315.0, 45.0, Encounter.STAND_ON),
        # the stern sector 112.5-247.5: overtaken whatever the target's heading
        (180.0, 0.0, Encounter.OVERTAKEN),
        (180.0, 180.0, Encounter.OVERTAKEN),
        (150.0, 90.0, Encounter.OVERTAKEN),
    ],
)
def test_crossing_and_stern_sector_edges(beta: float, beta_t: float, expected: Encounter) -> None:
    """§2.1, Fig. 1 (a): starboard crossing (give way) for beta up to 112.5 deg, the stern sector
    (overtaken, stand on) from 112.5 to 247.5 deg, port crossing (stand on) from 247.5 deg
    (STARBOARD_SECTOR_END_DEG, PORT_SECTOR_START_DEG: 22.5 deg abaft the beam, Rule 22/13)."""
    assert (config.STARBOARD_SECTOR_END_DEG, config.PORT_SECTOR_START_DEG) == (112.5, 247.5)
    assert encounter_type(OWN, place(beta, beta_t)) is expected


@pytest.mark.parametrize(
    ("beta", "beta_t", "expected"),
    [
        (10.0, 112.5 - EPS, Encounter.GIVE_WAY),
        (10.0, 112.5 + EPS, Encounter.OVERTAKING),
        (10.0, 247.5 - EPS, Encounter.OVERTAKING),
        (10.0, 247.5 + EPS, Encounter.GIVE_WAY),
        (350.0, 247.5 + EPS, Encounter.STAND_ON),
        (350.0, 247.5 - EPS, Encounter.OVERTAKING),
        (350.0, 112.5 - EPS, Encounter.STAND_ON),
        (0.0, 180.0, Encounter.OVERTAKING),  # dead astern of a ship on our course
        (60.0, 200.0, Encounter.OVERTAKING),
    ],
)
def test_overtaking_holds_abaft_the_target_s_beam_and_crossing_just_outside_it(
        beta: float, beta_t: float, expected: Encounter) -> None:
    """§2.1, Fig. 1 (a) and COLREG Rule 13: the own ship is overtaking (and keeps clear) when it
    is abaft the target's beam, 112.5 <= beta_t <= 247.5, with the target not in its own stern
    sector; just outside that sector of the target the encounter is a crossing again, on the side
    where the target lies."""
    assert encounter_type(OWN, place(beta, beta_t)) is expected


def test_encounter_does_not_depend_on_where_the_pair_is() -> None:
    """§2.1: the encounter is geometry between the two ships only: rotating and translating the
    whole picture (here by 137 deg about the origin, then 10 km east) leaves every type as it
    was."""
    rot, dx, dy = math.radians(137.0), 0.0, 10_000.0

    def move(p: tuple[float, float, float]) -> tuple[float, float, float]:
        c, s = math.cos(rot), math.sin(rot)
        return (c * p[0] - s * p[1] + dx, s * p[0] + c * p[1] + dy, p[2] + rot)

    for beta, beta_t in [(3.0, 3.0), (45.0, 315.0), (150.0, 90.0), (315.0, 45.0), (10.0, 180.0)]:
        target = place(beta, beta_t)
        assert encounter_type(move(OWN), move(target)) is encounter_type(OWN, target)


# --- zones, §4.2.2 --------------------------------------------------------------------------------
R, r = 5 * 1852.0, 2 * 1852.0  # m: 9260 and 3704


@pytest.mark.parametrize(
    ("distance", "zone"),
    [
        (R + 1.0, Zone.SAFE),
        (R, Zone.COLREG),
        (R - 1.0, Zone.COLREG),
        (r + 1.0, Zone.COLREG),
        (r, Zone.MANDATORY),
        (r - 1.0, Zone.MANDATORY),
        (0.0, Zone.MANDATORY),
        (50_000.0, Zone.SAFE),
    ],
)
def test_colreg_zone_boundaries_count_R_as_the_colreg_zone_and_r_as_mandatory(
        distance: float, zone: Zone) -> None:
    """§4.2.2: "When target_dist is larger than R [5 nm = 9260 m], the target-ship is in the safe
    zone ... When r < target_dist < R, the target-ship enters the collision avoidance zone ... When
    target_dist < r [2 nm = 3704 m], ... the mandatory collision avoidance zone". The paper leaves
    the two boundaries open; here R itself counts as the COLREG zone and r as mandatory."""
    assert (config.COLREG_R, config.COLREG_r) == (R, r)
    assert colreg_zone(distance) is zone


# --- following the rule, §4.3 ---------------------------------------------------------------------
CHANGES = [math.radians(a) for a in config.ACTIONS_DEG]


@pytest.mark.parametrize("encounter", [Encounter.GIVE_WAY, Encounter.HEAD_ON,
                                       Encounter.OVERTAKING])
def test_giving_way_follows_only_when_turning_right(encounter: Encounter) -> None:
    """§4.3: when the own ship gives way (crossing give-way, head-on; overtaking, Rule 13) "if the
    agent turns right, following the COLREG rules ... If the action violates the COLREG rules,
    like turning left or keeping the current direction": True exactly for a positive (starboard)
    heading change, False for 0 and for port turns."""
    assert encounter.gives_way
    for change in CHANGES:
        assert follows_rule(encounter, change) is (change > 0)
    assert follows_rule(encounter, 1e-6) is True
    assert follows_rule(encounter, 0.0) is False
    assert follows_rule(encounter, -1e-6) is False


@pytest.mark.parametrize("encounter", [Encounter.STAND_ON, Encounter.OVERTAKEN, Encounter.CLEAR])
def test_standing_on_is_not_restricted(encounter: Encounter) -> None:
    """§4.3: "if the own-ship owns the road right, the 'stand-on' scenario, for example, the
    maneuver of own-ship will not be restricted": no rule applies (None) whatever the action; the
    same once the ships are past and clear."""
    assert not encounter.gives_way
    for change in CHANGES:
        assert follows_rule(encounter, change) is None


# --- past the closest point of approach ----------------------------------------------------------
V = config.SPEED  # 15 m/s


def test_range_opening_for_closing_and_opening_pairs() -> None:
    """§4.2.2 (our reading: the encounter ends once the range opens). Own ship at the origin
    heading north at 15 m/s. Relative position p, relative velocity w; opening iff p . w > 0:
    head-on at 5000 m ahead, heading south: p = (5000, 0), w = (-30, 0), p.w < 0: closing;
    ahead and faster (20 m/s north): w = (5, 0), p.w = 25000 > 0: opening;
    a crossing ship 1000 m west heading west, past the crossing: w = (-15, -15), p = (0, -1000),
    p.w = 15000 > 0: opening; the same ship 1000 m east heading west (still to cross): p.w < 0;
    same course, same speed: w = 0, not opening."""
    s, n, w = math.radians(180), 0.0, math.radians(270)
    assert range_opening(OWN, V, (5000.0, 0.0, s), V) is False
    assert range_opening(OWN, V, (5000.0, 0.0, n), 20.0) is True
    assert range_opening(OWN, V, (0.0, -1000.0, w), V) is True
    assert range_opening(OWN, V, (0.0, 1000.0, w), V) is False
    assert range_opening(OWN, V, (5000.0, 0.0, n), V) is False
    assert range_opening(OWN, V, (-3000.0, 0.0, s), V) is True  # astern, heading away


def test_range_opening_along_a_straight_crossing() -> None:
    """§3.2 (target ships keep course and speed): a give-way crossing like the base case's, own
    ship from the origin heading north, target from (6000, 6000) heading west, both at 15 m/s:
    p(t) = (6000 - 15 t, 6000 - 15 t), closest (and colliding) at t = 400 s. The range closes
    until then and opens after, switching once."""
    own_x0, tgt = 0.0, (6000.0, 6000.0)
    flags = []
    for t in range(0, 1200, 10):
        own = (own_x0 + V * t, 0.0, 0.0)
        target = (tgt[0], tgt[1] - V * t, math.radians(270))
        flags.append(range_opening(own, V, target, V))
    switches = sum(a != b for a, b in zip(flags, flags[1:], strict=False))
    assert flags[0] is False and flags[-1] is True and switches == 1
    # CPA: p(t) = (6000 - 15 t, 6000 - 15 t): closest at t = 400 s
    assert flags[39] is False and flags[41] is True


# --- The encounter is latched when the target ship enters R ---------------------------------------


def test_an_encounter_is_judged_once_when_the_target_enters_r_and_kept():
    """§4.2.2: the rule that applies is fixed when the target ship comes within R; turning away
    afterwards (which moves the target to the other bow) must not re-judge it, or a give-way ship
    could escape its duty by turning to port."""
    target = (8000.0, 2000.0, 1.5 * math.pi)  # 8 km north, 2 km east, heading west
    at_entry = (0.0, 0.0, 0.0)  # heading north: target 14 deg on the starboard bow
    after_turn = (0.0, 0.0, math.radians(60.0))  # turned to port of it: target now on the port bow
    assert encounter_type(at_entry, target) is Encounter.GIVE_WAY
    assert encounter_type(after_turn, target) is Encounter.STAND_ON  # a fresh judgement differs
    env = ShipEnv("base")
    env.reset(seed=0)
    env._latched = [None]
    assert env._encounter(0, at_entry, target, Zone.COLREG) is Encounter.GIVE_WAY
    assert env._encounter(0, after_turn, target, Zone.COLREG) is Encounter.GIVE_WAY
    assert env._encounter(0, after_turn, target, Zone.MANDATORY) is Encounter.GIVE_WAY
    # Leaving R forgets it; the next entry judges afresh.
    assert env._encounter(0, after_turn, target, Zone.SAFE) is Encounter.CLEAR
    assert env._encounter(0, after_turn, target, Zone.COLREG) is Encounter.STAND_ON
    env.close()
