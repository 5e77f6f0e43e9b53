"""The compound reward of §4.3, Eq. 12-17, one pure function per term, per simulation step.

R_tot = R_goal + R_col + R_colregs + R_dist + R_dev (Eq. 12). The reward of an action, r_a, is the
sum of R_tot over every simulation step the action lasts (§3.2.2, Fig. 2).

Eq. 14 prints "follows: -5, violates: 2"; the paper's own text (§4.3) says "if the agent turns
right, following the COLREG rules, a small reward will be given, R_colregs = 2. If the action
violates the COLREG rules, like turning left or keeping the current direction, a -5 penalty will be
assigned". We follow the text (docs/guide/decisions.md#reward); paper_tests/sim/test_reward.py says
so.
"""

from __future__ import annotations

import math

from shipcolav.sim import config
from shipcolav.sim.colregs import Encounter, Zone, follows_rule

TERMS = ("goal", "col", "colregs", "dist", "dev")  # the five terms of Eq. 12, in order


def goal_reward(reached: bool) -> float:
    """Eq. 12: R_goal = +1000 on reaching the waypoint (the episode ends), else 0."""
    return config.R_GOAL if reached else 0.0


def collision_reward(collided: bool) -> float:
    """Eq. 12: R_col = -1000 on a collision (the episode ends), else 0."""
    return config.R_COL if collided else 0.0


def colregs_reward(encounter: Encounter, zone: Zone, heading_change: float) -> float:
    """Eq. 13-15 for one target ship: 0 outside R (13) and inside r (15); inside the COLREG zone
    +2 when the action follows the rule, -5 when it violates it, 0 when standing on (14, §4.3)."""
    if zone is not Zone.COLREG:
        return 0.0
    follows = follows_rule(encounter, heading_change)
    if follows is None:
        return 0.0
    return config.R_COLREG_FOLLOW if follows else config.R_COLREG_VIOLATE


def distance_reward(prev_dist: float, curr_dist: float) -> float:
    """Eq. 16: R_dist = k1 (prev_dist - curr_dist), distances in DIST_UNIT (100 m)."""
    return config.K1_DIST * (prev_dist - curr_dist) / config.DIST_UNIT


def deviation_reward(dev: float) -> float:
    """Eq. 17: R_dev = k2 exp(-|dev|), dev [rad] between heading and the bearing to the waypoint."""
    return config.K2_DEV * math.exp(-abs(dev))


def deviation(x: float, y: float, heading: float, wx: float, wy: float) -> float:
    """Signed angle [rad] in [-pi, pi) from the heading to the bearing of the waypoint."""
    return (math.atan2(wy - y, wx - x) - heading + math.pi) % (2 * math.pi) - math.pi
