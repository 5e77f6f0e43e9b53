"""COLREG situation of each target ship: encounter type, zone, whether an action follows the rule.

Encounter types (§2.1, Fig. 1), from the relative bearing beta of the target seen from the own
bow and the relative bearing beta_t of the own ship seen from the target's bow (which encodes the
relative course), all clockwise in [0, 360) deg:

* head-on: each ship sees the other within +-HEAD_ON_HALF_SECTOR_DEG of its bow (Rule 14);
* overtaking: the own ship is abaft the target's beam (beta_t in [112.5, 247.5]) and the target is
  ahead of the own beam -- the own ship overtakes and must keep clear (Rule 13);
* overtaken: the target is in the own ship's stern sector (beta in [112.5, 247.5]) -- stand on;
* crossing give-way: target on the starboard side, beta in (0, 112.5) (Rule 15; beta = 0 exactly
  counts as starboard, the cautious side);
* crossing stand-on: target on the port side, beta in (247.5, 360) (Rule 17).

Zones (§4.2.2): safe for d > R, COLREG zone for r < d <= R, mandatory zone for d <= r.
The situation is judged once, when the target ship first comes within R, and kept while it stays
within R (as at sea: a give-way ship stays give-way while the encounter lasts, even when its own
turn puts the target on its port bow). Once the range opens (past the closest point of approach)
the encounter is CLEAR and no rule applies; without that, a target ship moving away astern would
count as "being overtaken" and penalise the own ship for returning to its waypoint.

Following the rule (§4.3): when giving way (crossing give-way, head-on, overtaking) the own ship
must turn right; turning left or keeping course violates. When standing on no rule restricts it.
"""

from __future__ import annotations

import enum
import math

from shipcolav.sim import config

TWO_PI = 2 * math.pi
_HEAD_ON = math.radians(config.HEAD_ON_HALF_SECTOR_DEG)
_STBD_END = math.radians(config.STARBOARD_SECTOR_END_DEG)
_PORT_START = math.radians(config.PORT_SECTOR_START_DEG)


class Encounter(enum.Enum):
    HEAD_ON = "head-on"
    GIVE_WAY = "crossing give-way"
    STAND_ON = "crossing stand-on"
    OVERTAKING = "overtaking"
    OVERTAKEN = "overtaken"
    CLEAR = "past and clear"  # range opening: past the closest point of approach, no rule

    @property
    def gives_way(self) -> bool:
        """Whether the own ship must give way, hence turn right, in this encounter."""
        return self in (Encounter.HEAD_ON, Encounter.GIVE_WAY, Encounter.OVERTAKING)


class Zone(enum.Enum):
    SAFE = "safe"  # d > R: any direction (Eq. 13)
    COLREG = "colreg"  # r < d <= R: COLREG applies (Eq. 14)
    MANDATORY = "mandatory"  # d <= r: any action, even against the rule (Eq. 15)


def relative_bearing(x: float, y: float, heading: float, tx: float, ty: float) -> float:
    """Bearing of point (tx, ty) seen from a ship at (x, y) with ``heading``, from its bow,
    clockwise, in [0, 2 pi)."""
    return (math.atan2(ty - y, tx - x) - heading) % TWO_PI


def _within_bow(beta: float, half: float) -> bool:
    return beta <= half or beta >= TWO_PI - half


def encounter_type(
    own: tuple[float, float, float], target: tuple[float, float, float]
) -> Encounter:
    """Encounter type of ``target`` for ``own``; both are (x_north, y_east, heading)."""
    beta = relative_bearing(*own, target[0], target[1])
    beta_t = relative_bearing(*target, own[0], own[1])
    if _within_bow(beta, _HEAD_ON) and _within_bow(beta_t, _HEAD_ON):
        return Encounter.HEAD_ON
    own_abaft_target_beam = _STBD_END <= beta_t <= _PORT_START
    target_astern = _STBD_END <= beta <= _PORT_START
    if own_abaft_target_beam and not target_astern:
        return Encounter.OVERTAKING
    if target_astern:
        return Encounter.OVERTAKEN
    return Encounter.GIVE_WAY if beta < _STBD_END else Encounter.STAND_ON


def reciprocal(course_a: float, course_b: float, tolerance: float) -> bool:
    """Whether two courses [rad] are opposite within ``tolerance`` [rad]."""
    return abs((course_a - course_b) % TWO_PI - math.pi) <= tolerance


def head_on_against_route(own: tuple[float, float, float], target: tuple[float, float, float],
                          waypoint: tuple[float, float], half_sector: float) -> bool:
    """The ``head-on`` reading's test (``shipcolav.readings``): ``target`` bears within
    ``half_sector`` [rad] of the own ship's course to ``waypoint`` and steers a course reciprocal
    to it within the same tolerance. The own ship's heading does not enter: a ship that turned
    before the target came within R still meets it head-on on its route."""
    course = math.atan2(waypoint[1] - own[1], waypoint[0] - own[0])
    beta = relative_bearing(own[0], own[1], course, target[0], target[1])
    return _within_bow(beta, half_sector) and reciprocal(target[2], course, half_sector)


def range_opening(own: tuple[float, float, float], own_speed: float,
                  target: tuple[float, float, float], target_speed: float) -> bool:
    """Whether the distance between the two ships is increasing (past their closest approach)."""
    rvx = target_speed * math.cos(target[2]) - own_speed * math.cos(own[2])
    rvy = target_speed * math.sin(target[2]) - own_speed * math.sin(own[2])
    return (target[0] - own[0]) * rvx + (target[1] - own[1]) * rvy > 0


def colreg_zone(distance: float) -> Zone:
    """§4.2.2: zone of a target ship at ``distance`` metres from the own ship."""
    if distance > config.COLREG_R:
        return Zone.SAFE
    if distance > config.COLREG_r:
        return Zone.COLREG
    return Zone.MANDATORY


def follows_rule(encounter: Encounter, heading_change: float) -> bool | None:
    """Whether an action with commanded ``heading_change`` (+ = starboard) follows the rule;
    ``None`` when the own ship stands on and no rule restricts it (§4.3)."""
    if not encounter.gives_way:
        return None
    return heading_change > 0
