"""Generated encounters: a seeded population of situations like Imazu's, each target ship on a
collision course with the own ship, every one checked and kept
(docs/guide/cases.md#generated-encounters).

The frame is Imazu's (``shipcolav.sim.imazu``): the base own ship starts 6 nm south of the origin
heading north at 15 m/s to a waypoint 6 nm north of it. A situation has 1-3 target ships
(``SHIP_COUNTS``). Each target ship is drawn as

* its **encounter type** (``TYPE_WEIGHTS``: head-on, crossing from starboard, crossing from port,
  overtaking, equally likely);
* its **relative bearing** from the own ship's bow and its **speed ratio** to the own ship, each
  uniform in the type's range (``BEARINGS_DEG``, ``SPEED_RATIOS``);
* the **time** it meets the own ship (``MEETING_TIMES_S``) and its **miss distance** across the own
  ship's track at that moment (``MISS_M``, well inside the domain's 1.6 L half-width).

On a collision course the bearing stays constant, so the relative course is not free: it is the one
course on which a ship of that speed closes on the own ship along the line of sight (the
faster-closing of the two where a slower ship has two, the slower-closing for a ship the own ship
overtakes). A ship's draw with no such course, that starts off the chart or inside a ship domain,
of another type than drawn at the start (``colregs.encounter_type``), or that fails to meet the
own ship inside its domain (``case_checks.meets_every_ship``) is drawn again, its type kept (so
the types keep ``TYPE_WEIGHTS``; bearing and speed ratio are then conditioned on a collision
course existing). A situation that is a near-duplicate (``near_duplicate``) of an earlier one, of
one of Imazu's, or with two matching ships of its own is drawn again whole (``attempt`` counts
those draws). Nothing is selected by difficulty: every situation drawn is kept
with its scripted checks (``case_checks.case_row``), recorded in its file's ``[generator]`` table.

Each situation's draws come from its own stream, ``random.Random`` seeded with the string
``"shipcolav-generate:{seed}:{index}:{attempt}"`` (string seeds are hashed with SHA-512, the same
on every platform and Python version), so the same seed always gives the same files, byte for
byte, and one file's situation can be redrawn from its ``[generator]`` table alone. This module
opens no file: ``shipcolav.report.generated_set`` writes the set.
"""

from __future__ import annotations

import json
import math
import random
from dataclasses import dataclass
from typing import Any

from shipcolav.sim import case_checks, colregs, config, encounters, imazu
from shipcolav.sim.colregs import Encounter
from shipcolav.sim.dynamics import BASE_SHIP
from shipcolav.sim.encounters import CaseSpec, OwnShipSpec, TargetShipSpec
from shipcolav.sim.scenarios import Case, TargetShip, in_ship_domain

GENERATOR_VERSION = 1
"""Recorded in every file: what drew it. A change to any draw or constant below is a new version."""

SHIP_COUNTS = (1, 2, 3)
"""Target ships per situation, equally likely: Imazu's one to three."""

TYPE_WEIGHTS: dict[Encounter, float] = {
    Encounter.HEAD_ON: 1.0, Encounter.GIVE_WAY: 1.0, Encounter.STAND_ON: 1.0,
    Encounter.OVERTAKING: 1.0}
"""Each target ship's encounter type: the four of Imazu's situations, equally likely (Imazu's 22
give way in 26 of their 47 ships; a population should not lean on one type)."""

BEARINGS_DEG: dict[Encounter, tuple[float, float]] = {
    Encounter.HEAD_ON: (-3.0, 3.0),
    Encounter.GIVE_WAY: (config.HEAD_ON_HALF_SECTOR_DEG, config.STARBOARD_SECTOR_END_DEG),
    Encounter.STAND_ON: (config.PORT_SECTOR_START_DEG - 360.0, -config.HEAD_ON_HALF_SECTOR_DEG),
    Encounter.OVERTAKING: (-15.0, 15.0)}
"""Relative bearing of the target ship from the own ship's bow [deg, clockwise; negative: to port],
uniform: head-on within half the judge's +-6 deg sector (so that the course, which then lies within
+-6 deg of reciprocal for the speed ratios below, is head-on from both bows); crossing anywhere
between the head-on sector and 22.5 deg abaft the beam, to starboard (give way) or to port (stand
on), the COLREG judge's sectors (``colregs``); a ship to overtake within 15 deg of the bow."""

SPEED_RATIOS: dict[Encounter, tuple[float, float]] = {
    Encounter.HEAD_ON: (0.7, 1.3), Encounter.GIVE_WAY: (0.7, 1.3),
    Encounter.STAND_ON: (0.7, 1.3), Encounter.OVERTAKING: (0.4, 0.8)}
"""Target ship's speed over the own ship's, uniform: +-30 % about Imazu's equal speeds, and
0.4-0.8 for a ship to overtake (Imazu's 0.7 inside). At most 19.5 m/s, below ``MAX_SPEED``."""

MEETING_TIMES_S = (600.0, 900.0)
"""When the target ship meets the own ship [s], uniform: about Imazu's 740.8 s (6 nm at 15 m/s),
each ship its own, so the ships of a situation need not meet at one point."""

MISS_M = (-0.5 * config.DOMAIN_HALF_MINOR, 0.5 * config.DOMAIN_HALF_MINOR)
"""Where the target ship passes the own ship's position at the meeting time [m east of it],
uniform: within half the domain's half-width, so keeping course meets it inside the domain."""

ROUNDING = {"bearing_deg": 1, "speed_ratio": 2, "meeting_time_s": 0, "miss_m": 0}
"""Decimals each drawn value is rounded to before use: the file records what was used."""

MAX_ATTEMPTS = 1000
"""Draws per situation before the generator gives up (never reached with the ranges above)."""

# --- Near-duplicates -------------------------------------------------------------------------

BEARING_TOLERANCE_DEG = 3.0
"""Two target ships match when their bearings at the start differ by at most this, ..."""
COURSE_TOLERANCE_DEG = 3.0
"""... their relative courses by at most this (Imazu's closest distinct courses differ by 5 deg),"""
SPEED_RATIO_TOLERANCE = 0.05
"""... their speed ratios by at most this (0.75 m/s at the own ship's 15 m/s),"""
MEETING_TIME_TOLERANCE_S = 60.0
"""... and their times of closest approach by at most this (one decision, Table 1)."""


@dataclass(frozen=True)
class ShipKey:
    """What ``near_duplicate`` compares of a target ship, read from a case's geometry alone (own
    ship keeping course): bearing at the start and relative course [deg, in [0, 360)], speed ratio,
    time of closest approach [s]."""

    bearing_deg: float
    course_deg: float
    speed_ratio: float
    cpa_time_s: float


def ship_keys(case: Case) -> tuple[ShipKey, ...]:
    """The ``ShipKey`` of every target ship of ``case``."""
    x, y, heading = case.own_start
    speed = case.own_ship.speed
    keys = []
    for ts in case.target_ships:
        rx, ry = ts.x - x, ts.y - y
        vx = ts.speed * math.cos(ts.course) - speed * math.cos(heading)
        vy = ts.speed * math.sin(ts.course) - speed * math.sin(heading)
        closing = vx * vx + vy * vy
        keys.append(ShipKey(
            math.degrees(colregs.relative_bearing(x, y, heading, ts.x, ts.y)),
            math.degrees((ts.course - heading) % colregs.TWO_PI), ts.speed / speed,
            -(rx * vx + ry * vy) / closing if closing > 0.0 else math.inf))
    return tuple(keys)


def _angle(a: float, b: float) -> float:
    return abs((a - b + 180.0) % 360.0 - 180.0)


def ships_match(a: ShipKey, b: ShipKey) -> bool:
    """Whether two target ships match within the stated tolerances."""
    return (_angle(a.bearing_deg, b.bearing_deg) <= BEARING_TOLERANCE_DEG
            and _angle(a.course_deg, b.course_deg) <= COURSE_TOLERANCE_DEG
            and abs(a.speed_ratio - b.speed_ratio) <= SPEED_RATIO_TOLERANCE
            and abs(a.cpa_time_s - b.cpa_time_s) <= MEETING_TIME_TOLERANCE_S)


def near_duplicate(a: tuple[ShipKey, ...], b: tuple[ShipKey, ...]) -> bool:
    """Whether two situations (their ``ship_keys``) are near-duplicates: as many target ships, and
    some one-to-one pairing of them matches ship for ship (``ships_match``)."""
    if len(a) != len(b):
        return False
    remaining = list(b)

    def pair(i: int) -> bool:
        if i == len(a):
            return True
        for j, key in enumerate(remaining):
            if key is not None and ships_match(a[i], key):
                remaining[j] = None
                if pair(i + 1):
                    return True
                remaining[j] = key
        return False

    return pair(0)


# --- Drawing ---------------------------------------------------------------------------------

OWN_START = (-config.IMAZU_DISTANCE, 0.0)
WAYPOINT = (config.IMAZU_DISTANCE, 0.0)
OWN_SPEED = config.SPEED


@dataclass(frozen=True)
class Drawn:
    """One target ship as drawn (the values recorded in the file) and the course it gives."""

    type: Encounter
    bearing_deg: float
    speed_ratio: float
    meeting_time_s: float
    miss_m: float
    relative_course_deg: float


class Redraw(Exception):
    """A draw that the generator refuses (see the module doc); the reason names why."""


def _closing_course(ship_type: Encounter, bearing_deg: float, ratio: float) -> float:
    """The course [deg] on which a ship at ``bearing_deg`` from the bow of the own ship (heading
    000) at ``ratio`` of its speed keeps that bearing and closes on it (see the module doc)."""
    b = math.radians(bearing_deg)
    discriminant = ratio * ratio - math.sin(b) ** 2
    if discriminant < 0.0:
        raise Redraw("no collision course: too slow for its bearing")
    sign = -1.0 if ship_type is Encounter.OVERTAKING else 1.0
    closing = math.cos(b) + sign * math.sqrt(discriminant)  # in units of the own ship's speed
    if closing <= 1e-6:
        raise Redraw("no collision course: the ship cannot close")
    vx, vy = 1.0 - closing * math.cos(b), -closing * math.sin(b)
    return math.degrees(math.atan2(vy, vx)) % 360.0


def _target(name: str, drawn: Drawn) -> TargetShipSpec:
    """The target ship's start: where it is ``meeting_time_s`` before it passes ``miss_m`` east of
    the own ship's position then."""
    speed = round(drawn.speed_ratio * OWN_SPEED, 6)
    course = math.radians(drawn.relative_course_deg)
    t = drawn.meeting_time_s
    meet_x, meet_y = OWN_START[0] + OWN_SPEED * t, OWN_START[1] + drawn.miss_m
    return TargetShipSpec(name, round(meet_x - speed * t * math.cos(course), 1) + 0.0,
                          round(meet_y - speed * t * math.sin(course), 1) + 0.0,
                          drawn.relative_course_deg, speed)


def stream(seed: int, index: int, attempt: int) -> random.Random:
    """The draws of situation ``index`` of ``seed``, at its ``attempt``-th draw."""
    return random.Random(f"shipcolav-generate:{seed}:{index}:{attempt}")


def case_name(seed: int, index: int) -> str:
    return f"generated-s{seed}-{index:03d}"


OWN_SHIP = OwnShipSpec(BASE_SHIP.K, BASE_SHIP.T, OWN_SPEED, OWN_START, 0.0, WAYPOINT)


def _refusal(target: TargetShipSpec, ship_type: Encounter) -> str | None:
    """Why a target ship cannot be kept (module doc), or None."""
    start = (*OWN_START, 0.0)
    course = math.radians(target.course_deg)
    if max(abs(target.x), abs(target.y)) > config.CHART_HALF_SIZE:
        return "it starts off the chart"
    if in_ship_domain(*start, target.x, target.y) or in_ship_domain(target.x, target.y, course,
                                                                    *OWN_START):
        return "it starts inside a ship domain"
    judged = colregs.encounter_type(start, (target.x, target.y, course))
    if judged is not ship_type:
        return f"drawn {ship_type.value}, it starts {judged.value}"
    alone = Case("draw", "", target_ships=(TargetShip(target.name, target.x, target.y,
                                                      target.course_deg, target.speed),))
    if not all(case_checks.meets_every_ship(alone)):
        return "it does not meet the own ship inside its domain"
    return None


def draw_ship(rng: random.Random, name: str) -> tuple[TargetShipSpec, Drawn]:
    """One target ship: its type, then its bearing, speed ratio, meeting time and miss distance,
    drawn again (the type kept) until the ship can be kept (``_refusal``)."""
    types = list(TYPE_WEIGHTS)
    ship_type = rng.choices(types, weights=[TYPE_WEIGHTS[t] for t in types])[0]

    def uniform(low_high: tuple[float, float], key: str) -> float:
        return round(rng.uniform(*low_high), ROUNDING[key]) + 0.0  # + 0.0: no -0.0

    for _ in range(MAX_ATTEMPTS):
        bearing = uniform(BEARINGS_DEG[ship_type], "bearing_deg")
        ratio = uniform(SPEED_RATIOS[ship_type], "speed_ratio")
        meeting = uniform(MEETING_TIMES_S, "meeting_time_s")
        miss = uniform(MISS_M, "miss_m")
        try:
            course = round(_closing_course(ship_type, bearing, ratio), 2)
        except Redraw:
            continue
        drawn = Drawn(ship_type, bearing, ratio, meeting, miss, course)
        target = _target(name, drawn)
        if _refusal(target, ship_type) is None:
            return target, drawn
    raise Redraw(f"no {ship_type.value} ship could be kept in {MAX_ATTEMPTS} draws")


def draw_situation(seed: int, index: int, attempt: int) -> tuple[CaseSpec, tuple[Drawn, ...]]:
    """Situation ``index`` of ``seed`` as its ``attempt``-th draw gives it; ``Redraw`` when two of
    its ships match (duplicates of other situations are ``draw``'s)."""
    rng = stream(seed, index, attempt)
    count = rng.choice(SHIP_COUNTS)
    targets, ships = zip(*(draw_ship(rng, f"target ship {i}") for i in range(1, count + 1)),
                         strict=True)
    kinds = ", ".join(d.type.value for d in ships)
    spec = CaseSpec(case_name(seed, index), OWN_SHIP, tuple(targets),
                    description=f"generated situation {index} of seed {seed}: {kinds}",
                    label=f"s{seed} #{index}",
                    title=f"Generated {index} (seed {seed}): {count} target ship"
                          f"{'s' if count > 1 else ''}")
    keys = ship_keys(spec.build())
    if any(near_duplicate((keys[i],), (keys[j],))
           for i in range(len(keys)) for j in range(i + 1, len(keys))):
        raise Redraw("two target ships of the situation match")
    return spec, tuple(ships)


@dataclass(frozen=True)
class Situation:
    """One generated situation: its case, its draws, its scripted checks (``case_checks.case_row``
    with the drawn types as the intended ones) and the escape's episode (for the figure)."""

    spec: CaseSpec
    seed: int
    index: int
    attempt: int
    ships: tuple[Drawn, ...]
    checks: dict[str, Any]
    escape: case_checks.Played | None

    def to_toml(self) -> str:
        """The case file: the case (``CaseSpec.to_toml``), then its ``[generator]`` table."""
        lines = [self.spec.to_toml().rstrip("\n"), "", "[generator]",
                 f"version = {GENERATOR_VERSION}", f"seed = {self.seed}",
                 f"index = {self.index}", f"attempt = {self.attempt}",
                 "# the draws of each target ship, in the order of [[target_ships]]"]
        for drawn in self.ships:
            lines += ["", "[[generator.ships]]", f"type = {json.dumps(drawn.type.value)}",
                      f"bearing_deg = {drawn.bearing_deg!r}",
                      f"speed_ratio = {drawn.speed_ratio!r}",
                      f"meeting_time_s = {drawn.meeting_time_s!r}", f"miss_m = {drawn.miss_m!r}",
                      f"relative_course_deg = {drawn.relative_course_deg!r}"]
        lines += ["", "[generator.checks]",
                  "# case_checks.case_row; a check without an answer is left out"]
        lines += [f"{key} = {_toml_value(value)}" for key, value in self.checks.items()
                  if value is not None]
        return "\n".join(lines) + "\n"


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    return "[" + ", ".join(_toml_value("none" if v is None else v) for v in value) + "]"


def check(spec: CaseSpec, ships: tuple[Drawn, ...]) -> tuple[dict[str, Any],
                                                             case_checks.Played | None]:
    """The scripted checks of a situation (``case_checks.case_row``), with the drawn types as the
    intended ones and whether the judge agrees."""
    row, escaped = case_checks.case_row(spec.build())
    drawn = [d.type.value for d in ships]
    return {"drawn": drawn, "judged": row["judged"], "types_agree": drawn == row["judged"],
            **{key: value for key, value in row.items() if key != "judged"}}, escaped


IMAZU_KEYS = tuple(ship_keys(case) for case in imazu.CASES.values())
"""Imazu's 22 situations, which a generated one must not repeat."""


def _check_one(drawn: tuple[CaseSpec, tuple[Drawn, ...]]) -> tuple[dict[str, Any],
                                                                   case_checks.Played | None]:
    return check(*drawn)


def draw(n: int, seed: int) -> list[tuple[CaseSpec, tuple[Drawn, ...], int]]:
    """The ``n`` situations of ``seed`` as drawn, before their checks: (case, draws, attempt)."""
    if n < 1:
        raise ValueError(f"n must be at least 1, got {n}")
    if seed < 0:
        raise ValueError(f"seed must be non-negative, got {seed}")
    taken = list(IMAZU_KEYS)
    out = []
    for index in range(1, n + 1):
        for attempt in range(MAX_ATTEMPTS):
            try:
                spec, ships = draw_situation(seed, index, attempt)
            except (Redraw, encounters.CaseError):
                continue
            keys = ship_keys(spec.build())
            if not any(near_duplicate(keys, other) for other in taken):
                break
        else:
            raise RuntimeError(f"situation {index} of seed {seed}: no acceptable draw in "
                               f"{MAX_ATTEMPTS} attempts")
        taken.append(keys)
        out.append((spec, ships, attempt))
    return out


def generate(n: int, seed: int, progress: Any = None, jobs: int = 1) -> list[Situation]:
    """``n`` situations of ``seed`` (module doc), each checked, the checks on ``jobs`` processes
    (the same situations and checks for any ``jobs``); ``progress(i, n)`` after each."""
    drawn = draw(n, seed)
    pairs = [(spec, ships) for spec, ships, _ in drawn]
    if jobs > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        pool = ProcessPoolExecutor(min(jobs, n), mp_context=multiprocessing.get_context("spawn"))
        checked = pool.map(_check_one, pairs)
    else:
        pool, checked = None, map(_check_one, pairs)
    out = []
    try:
        pairs_checked = zip(drawn, checked, strict=True)
        for i, ((spec, ships, attempt), (checks, escaped)) in enumerate(pairs_checked, start=1):
            out.append(Situation(spec, seed, i, attempt, ships, checks, escaped))
            if progress is not None:
                progress(i, n)
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return out
