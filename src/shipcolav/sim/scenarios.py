"""The base case and target cases 1-4 of §4.1 (Fig. 4), as data.

Geometry follows the Imazu convention (Sawada et al. 2021, Table 4): the own ship starts
IMAZU_DISTANCE (6 nm) south of the meeting point (the origin) heading north, its waypoint lies
6 nm north of the origin, and a target ship starts on a circle so that it reaches its aim point at
the moment the own ship would, keeping course and speed. Target ships never manoeuvre (§4.1).

| case  | own ship      | target ship 1           | target ship 2                               |
|-------|---------------|-------------------------|---------------------------------------------|
| base  | K, T base     | crossing from starboard | -                                           |
| case1 | K=0.05, T=50  | as base                 | -                                           |
| case2 | base          | as base                 | head-on, same speed and DCPA (aims at 0, 0) |
| case3 | base          | as base                 | crossing from port (course 090), closer     |
| case4 | base          | as base                 | crossing from starboard (course 270), closer|

Target ship 1 heads west (course 270) and reaches the origin with the own ship: keeping course
collides. Target ship 2 of cases 3 and 4 are mirror images: each aims at the point where the own
ship would be 250 s into a full turn (Table 1's a1 or a7) towards it, i.e. (-7796, -+1624) m, and
comes within r (2 nm) of the own ship well before target ship 1 does. In case 3 it comes from port:
the own ship has the right of way, yet turning left runs into target ship 2 and keeping course
into target ship 1 -- turn right. In case 4 it comes from starboard: any turn to starboard runs
into it within the first action, and only turning left (against the rule for both target ships)
reaches the waypoint. paper_tests/sim/test_scenarios.py runs scripted policies through every case to
keep these statements true.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from shipcolav.sim import config
from shipcolav.sim.dynamics import BASE_SHIP, CASE1_SHIP, ShipParams

MEETING_TIME = config.IMAZU_DISTANCE / config.SPEED  # s: own ship at the origin if it kept course


@dataclass(frozen=True)
class TargetShip:
    """A target ship that keeps course and speed: start (x north, y east) [m], course [deg]."""

    name: str
    x: float
    y: float
    course_deg: float
    speed: float = config.SPEED

    def __post_init__(self) -> None:
        for attr in ("x", "y", "course_deg", "speed"):
            value = getattr(self, attr)
            if not math.isfinite(value):
                raise ValueError(f"target ship {self.name!r}: {attr} must be finite, got {value!r}")

    @property
    def course(self) -> float:
        return math.radians(self.course_deg)

    @classmethod
    def imazu(
        cls,
        name: str,
        course_deg: float,
        speed: float = config.SPEED,
        aim: tuple[float, float] = (0.0, 0.0),
        arrival: float = MEETING_TIME,
    ) -> TargetShip:
        """A ship on ``course_deg`` that reaches ``aim`` (x, y) after ``arrival`` seconds."""
        c = math.radians(course_deg)
        return cls(name, aim[0] - speed * arrival * math.cos(c),
                   aim[1] - speed * arrival * math.sin(c), course_deg, speed)


@dataclass(frozen=True)
class Case:
    """One scenario: the own ship's dynamics, start and waypoint, and the target ships; its
    ``label`` and ``title`` name it in figures, the viewer and prose (``label`` and ``title``, like
    ``name`` and ``description``, document the case and are left out of the configuration hash:
    ``identity.DOCUMENTATION_FIELDS``)."""

    name: str
    description: str
    own_ship: ShipParams = BASE_SHIP
    own_start: tuple[float, float, float] = (-config.IMAZU_DISTANCE, 0.0, 0.0)  # x, y, heading
    waypoint: tuple[float, float] = (config.IMAZU_DISTANCE, 0.0)
    target_ships: tuple[TargetShip, ...] = field(default_factory=tuple)
    label: str = ""
    """Short name for a panel or a sentence ("Case 1"); empty: the name."""
    title: str = ""
    """Figure and viewer title ("Case 1: lighter own ship"); empty: the label."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "label", self.label or self.name)
        object.__setattr__(self, "title", self.title or self.label)
        for i, v in enumerate((*self.own_start, *self.waypoint)):
            if not math.isfinite(v):
                raise ValueError(f"case {self.name!r}: own start/waypoint value {i} is {v!r}")
        ox, oy, oh = self.own_start
        for ts in self.target_ships:
            if in_ship_domain(ox, oy, oh, ts.x, ts.y) or in_ship_domain(
                ts.x, ts.y, ts.course, ox, oy
            ):
                raise ValueError(
                    f"case {self.name!r}: target ship {ts.name!r} starts inside a ship domain "
                    f"(at {ts.x:.0f}, {ts.y:.0f} m)"
                )


def in_ship_domain(x: float, y: float, heading: float, tx: float, ty: float) -> bool:
    """§4.2.1: whether point (tx, ty) lies inside the minimal domain of a ship at (x, y): an
    ellipse centred on the ship, half axes 4L along the heading and 1.6L across (boundary in)."""
    dx, dy = tx - x, ty - y
    c, s = math.cos(heading), math.sin(heading)
    along, across = dx * c + dy * s, -dx * s + dy * c
    return (along / config.DOMAIN_HALF_MAJOR) ** 2 + (across / config.DOMAIN_HALF_MINOR) ** 2 <= 1.0


_TS1 = TargetShip.imazu("target ship 1", course_deg=270.0)  # from starboard, heading west
# Where a full starboard (a7) turn from the start puts the own ship after 250 s (dynamics.py):
# target ship 2 of case 4 aims there, its mirror image of case 3 at the full port turn's point.
_TURN_POINT, _TURN_TIME = (-7796.0, 1624.0), 250.0

CASES: dict[str, Case] = {
    "base": Case(
        "base",
        "one target ship crossing from starboard: give way, turn right, pass astern",
        target_ships=(_TS1,),
        label="Base case",
    ),
    "case1": Case(
        "case1",
        "base geometry, lighter own ship (K = 0.05, T = 50): same task, more decisions",
        own_ship=CASE1_SHIP,
        target_ships=(_TS1,),
        label="Case 1", title="Case 1: lighter own ship",
    ),
    "case2": Case(
        "case2",
        "base plus target ship 2 head-on, same speed and DCPA: turn right for both",
        target_ships=(_TS1, TargetShip.imazu("target ship 2", course_deg=180.0)),
        label="Case 2", title="Case 2: + head-on ship",
    ),
    "case3": Case(
        "case3",
        "base plus target ship 2 crossing from port, closer: standing on or turning left "
        "collides, turn right",
        target_ships=(
            _TS1,
            TargetShip.imazu("target ship 2", 90.0, aim=(_TURN_POINT[0], -_TURN_POINT[1]),
                             arrival=_TURN_TIME),
        ),
        label="Case 3", title="Case 3: + ship from port",
    ),
    "case4": Case(
        "case4",
        "base plus target ship 2 crossing from starboard, closer: turning right collides, "
        "the learner must break the rule and turn left",
        target_ships=(
            _TS1,
            TargetShip.imazu("target ship 2", 270.0, aim=_TURN_POINT, arrival=_TURN_TIME),
        ),
        label="Case 4", title="Case 4: + ship from starboard",
    ),
}


def get_case(name: str) -> Case:
    """The case called ``name``; a clear error naming it when there is none."""
    try:
        return CASES[name]
    except (KeyError, TypeError):
        raise ValueError(f"unknown case {name!r}; choose one of {', '.join(CASES)}") from None
