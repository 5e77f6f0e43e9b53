"""Every constant of the model, named once, with its unit and where it comes from.

Wang & Jin (2024), "Enhancing Efficiency in Collision Avoidance: A Study on Transfer Reinforcement
Learning in Autonomous Ships' Navigation", ASME JCISE, DOI 10.1115/1.4065831.

Constants the paper gives cite their equation or section. Values the paper leaves open are marked
``our choice`` with the reason. ``CONSTANTS`` lists all of them in order; the table of
docs/guide/constants.md is generated from it (``python -m shipcolav constants``) and a test keeps
the two in agreement.

Conventions (as at sea): x points north, y points east (Eq. 8-9 with heading measured clockwise
from north), headings and bearings are clockwise from north, a positive heading change turns the
ship to starboard (right). Internally everything is SI (m, s, rad); degree-valued constants carry
``_DEG`` in their name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Constant:
    """One named constant: value, unit, source (equation, section or "our choice") and why."""

    name: str
    value: Any
    unit: str
    source: str
    note: str

    @property
    def ours(self) -> bool:
        return self.source.startswith("our choice")


CONSTANTS: list[Constant] = []


def _const(name: str, value: Any, unit: str, source: str, note: str) -> Any:
    CONSTANTS.append(Constant(name, value, unit, source, note))
    return value


NM = _const("NM", 1852.0, "m", "definition", "one nautical mile")

# --- Ship dynamics, §3.1 and §4.1 (Eq. 1-11) ------------------------------------------------------
K_BASE = _const("K_BASE", 0.1555, "1/s", "§3.1, Eq. 6", "rudder gain K of the base ship")
T_BASE = _const("T_BASE", 73.77, "s", "§3.1, Eq. 6", "time constant (inertia) T of the base ship")
K_CASE1 = _const("K_CASE1", 0.05, "1/s", "§4.1", "rudder gain of the lighter case-1 ship")
T_CASE1 = _const("T_CASE1", 50.0, "s", "§4.1", "time constant of the lighter case-1 ship")
SPEED = _const("SPEED", 15.0, "m/s", "§3.1, Eq. 10", "constant speed x5 of every ship (x5' = 0)")
PHI1_DEG = _const(
    "PHI1_DEG", 10.0, "deg", "§3.1, Eq. 11", "heading error above which the offset applies"
)
PHI2_DEG = _const("PHI2_DEG", 70.0, "deg", "§3.1, Eq. 11", "offset course added above PHI1")
RUDDER_GAIN = _const(
    "RUDDER_GAIN", 0.3, "deg rudder / deg error", "our choice (Eq. 11's k)",
    "u1 = k * e with e = commanded - current heading: this sign makes the closed loop "
    "T*psi'' + psi' + K*k*psi = 0 stable. k = 0.3 keeps the rudder under 0.3*(25+70) = 28.5 deg "
    "(inside a usual 35 deg limit, so no saturation is modelled) and makes the case-1 ship finish "
    "every action in fewer simulation steps than the base ship (§4.1; checked in paper_tests); "
    "k = 0.2 fails that for the 15 deg action",
)
COMPLETION_HEADING_DEG = _const(
    "COMPLETION_HEADING_DEG", 1.0, "deg", "§3.2.2", "an action is complete when |e| is below this"
)
COMPLETION_YAW_RATE_DEG_S = _const(
    "COMPLETION_YAW_RATE_DEG_S", 0.05, "deg/s", "our choice (§3.1 'x1 decays to nearly 0')",
    "and the yaw rate is below this; a heading-only test would end a base-ship turn mid-overshoot "
    "and the case-1 ship would no longer finish sooner",
)
MIN_ACTION_DURATION = _const(
    "MIN_ACTION_DURATION", 60.0, "s", "our choice",
    "keep course (0 deg) is complete at once on a steady ship; without a floor the 1,482 s "
    "straight run would take ~75 decisions (one 20 s step each). 60 s (900 m) makes it ~25 "
    "decisions and caps an episode at TIME_LIMIT / 60 s = 60",
)
SIM_DT = _const(
    "SIM_DT", 20.0, "s", "our choice",
    "one simulation (reward) step. Dynamics are integrated exactly (matrix exponential) so the "
    "step only sets how often Eq. 12 is summed: at 20 s an episode (at most TIME_LIMIT / SIM_DT "
    "= 180 steps) sums to at most 2.5*180 = 450 of R_dev, below R_goal = 1000 (§4.3: shaping "
    "must not dominate); "
    "collision and goal are also checked at each of the integrator's sub-steps "
    "(dynamics.SUBSTEPS per step)",
)

# --- Actions, Table 1 -----------------------------------------------------------------------------
ACTIONS_DEG = _const(
    "ACTIONS_DEG", (-25.0, -20.0, -15.0, 0.0, 15.0, 20.0, 25.0), "deg", "Table 1",
    "commanded heading change of actions a1..a7 from the current heading; + = starboard",
)
KEEP_COURSE_ACTION = _const("KEEP_COURSE_ACTION", 3, "index", "Table 1", "a4: 0 deg")

# --- Ship domains, §4.2 ---------------------------------------------------------------------------
SHIP_LENGTH = _const("SHIP_LENGTH", 300.0, "m", "§4.2.1", "own-ship length L")
DOMAIN_HALF_MAJOR = _const("DOMAIN_HALF_MAJOR", 4 * 300.0, "m", "§4.2.1", "4L, along the heading")
DOMAIN_HALF_MINOR = _const("DOMAIN_HALF_MINOR", 1.6 * 300.0, "m", "§4.2.1", "1.6L, across")
COLREG_R = _const("COLREG_R", 5 * 1852.0, "m", "§4.2.2", "R = 5 nm: collision-risk boundary")
COLREG_r = _const("COLREG_r", 2 * 1852.0, "m", "§4.2.2", "r = 2 nm: mandatory avoidance zone")
BUMPER_LENGTH = _const("BUMPER_LENGTH", 6.4 * 300.0, "m", "§4.2.3", "6.4L, along the heading")
BUMPER_WIDTH = _const("BUMPER_WIDTH", 1.6 * 300.0, "m", "§4.2.3", "1.6L, across")
BUMPER_AHEAD_FRACTION = _const(
    "BUMPER_AHEAD_FRACTION", 0.75, "-", "our choice",
    "share of the bumper's length ahead of the ship's centre (bumpers extend mostly forward, "
    "Shen et al. 2019), so its orientation shows where a ship is heading",
)

# --- Encounter sectors, §2.1 and Fig. 1 (relative bearing of the target from the own bow) ---------
HEAD_ON_HALF_SECTOR_DEG = _const(
    "HEAD_ON_HALF_SECTOR_DEG", 6.0, "deg", "our choice (COLREG Rule 14, "
    "decisions.md#encounter-sectors)",
    "head-on when each ship sees the other within +-6 deg of its bow",
)
STARBOARD_SECTOR_END_DEG = _const(
    "STARBOARD_SECTOR_END_DEG", 112.5, "deg", "COLREG Rule 22/13 (22.5 deg abaft the beam)",
    "starboard crossing (give way) from 6 to 112.5 deg",
)
PORT_SECTOR_START_DEG = _const(
    "PORT_SECTOR_START_DEG", 247.5, "deg", "COLREG Rule 22/13",
    "overtaking sector 112.5-247.5 deg; port crossing (stand on) 247.5-354 deg",
)

# --- Reward, §4.3 (Eq. 12-17) ---------------------------------------------------------------------
R_GOAL = _const("R_GOAL", 1000.0, "-", "Eq. 12", "waypoint reached; episode ends")
R_COL = _const("R_COL", -1000.0, "-", "Eq. 12", "collision; episode ends")
R_COLREG_FOLLOW = _const(
    "R_COLREG_FOLLOW", 2.0, "-", "§4.3 text (Eq. 14 prints it as -5)",
    "per step and target ship in the COLREG zone when the own ship follows the rule",
)
R_COLREG_VIOLATE = _const(
    "R_COLREG_VIOLATE", -5.0, "-", "§4.3 text (Eq. 14 prints it as +2)",
    "per step and target ship in the COLREG zone when the own ship turns left or keeps course",
)
K1_DIST = _const("K1_DIST", 0.5, "-", "Eq. 16", "k1 of R_dist = k1 * (prev_dist - curr_dist)")
K2_DEV = _const("K2_DEV", 2.5, "-", "Eq. 17", "k2 of R_dev = k2 * exp(-|dev|)")
DIST_UNIT = _const(
    "DIST_UNIT", 100.0, "m", "our choice (Eq. 16's unit)",
    "distances in R_dist are counted in 100 m: a whole 12 nm run sums to 0.5*222 = 111, small "
    "beside R_goal yet not vanishing beside R_dev (2.5 per step)",
)

# --- Episodes and geometry, §4.1 (Imazu convention) -----------------------------------------------
IMAZU_DISTANCE = _const(
    "IMAZU_DISTANCE", 6 * 1852.0, "m", "Sawada et al. 2021, Table 4",
    "own ship starts 6 nm south of the meeting point; the waypoint lies 6 nm north of it",
)
GOAL_RADIUS = _const(
    "GOAL_RADIUS", 1.0 * 1852.0, "m", "our choice",
    "waypoint acceptance radius. One 25 deg action lasts ~500 s (7.5 km) under Eq. 11, so a ship "
    "that avoided correctly can re-aim only coarsely; 0.5 nm made correct scripted avoidance miss",
)
TIME_LIMIT = _const(
    "TIME_LIMIT", 3600.0, "s", "our choice",
    "about 2.4x the 1,482 s straight run: room for any avoidance, episode truncated after",
)
CHART_HALF_SIZE = _const(
    "CHART_HALF_SIZE", 12 * 1852.0, "m", "our choice",
    "the chart is the square +-12 nm around the meeting point; leaving it ends the episode",
)

# --- Rendering, §4 and Fig. 5 ---------------------------------------------------------------------
OBS_SIZE = _const(
    "OBS_SIZE", 84, "px", "decisions.md#observation (conv stack ends at 1x1x200)",
    "network input side",
)
WINDOW_SIZE = _const("WINDOW_SIZE", 600, "px", "our choice", "full gameplay window for render()")
VIEW_HALF_WIDTH = _const(
    "VIEW_HALF_WIDTH", 5.5 * 1852.0, "m", "our choice (decisions.md#observation: "
    "whole circle R in view)",
    "half the window's side in metres: the 5 nm circle R plus a 0.5 nm margin",
)
COLOUR_SEA = _const("COLOUR_SEA", (0, 70, 110), "RGB", "our choice (Fig. 5)", "sea background")
COLOUR_WAYPOINT_LINE = _const(
    "COLOUR_WAYPOINT_LINE", (255, 255, 255), "RGB", "§4.2 (Fig. 5)", "white line"
)
COLOUR_TARGET = _const("COLOUR_TARGET", (0, 255, 0), "RGB", "§4.2 (Fig. 5)", "green target ships")
COLOUR_DOMAIN = _const(
    "COLOUR_DOMAIN", (0, 0, 255), "RGB", "§4.2.1 (Fig. 1)", "blue minimal domain"
)
COLOUR_R = _const("COLOUR_R", (255, 0, 0), "RGB", "§4.2.2", "red circle R")
COLOUR_r = _const("COLOUR_r", (0, 0, 0), "RGB", "§4.2.2", "black circle r")
COLOUR_BUMPER = _const("COLOUR_BUMPER", (255, 200, 0), "RGB", "our choice (§4.2.3)", "bumpers")
COLOUR_OWN = _const(
    "COLOUR_OWN", (170, 170, 170), "RGB", "our choice", "own-ship polygon, grey (not the line)"
)

# Minimum drawn sizes: at 84 px one pixel is ~240 m, a 300 m ship ~1 px (shipcolav.sim.render).
MIN_SHIP_LENGTH_PX = _const(
    "MIN_SHIP_LENGTH_PX", 4.0, "px", "our choice (rendering)",
    "px: a 300 m ship spans ~1.2 px at 84; 4 (5 pixels) keeps a pointed bow",
)
MIN_SHIP_BEAM_PX = _const(
    "MIN_SHIP_BEAM_PX", 2.0, "px", "our choice (rendering)",
    "px: 3 pixels wide, so the hull keeps a centre column at any heading",
)
MIN_BUMPER_LENGTH_PX = _const(
    "MIN_BUMPER_LENGTH_PX", 6.0, "px", "our choice (rendering)",
    "px: the bumper must reach past the ship polygon to stay visible",
)
MIN_BUMPER_WIDTH_PX = _const(
    "MIN_BUMPER_WIDTH_PX", 2.0, "px", "our choice (rendering)",
    "px: 3 pixels, an outline with a middle; the true 480 m is 1.98 px",
)
MIN_DOMAIN_HALF_MAJOR_PX = _const(
    "MIN_DOMAIN_HALF_MAJOR_PX", 3, "px", "our choice (rendering)",
    "px: the ellipse stays outside the own-ship polygon ahead and astern",
)
MIN_DOMAIN_HALF_MINOR_PX = _const(
    "MIN_DOMAIN_HALF_MINOR_PX", 2, "px", "our choice (rendering)",
    "px: ... and beside it (the hull is 3 pixels wide)",
)
MIN_WAYPOINT_MARKER_PX = _const(
    "MIN_WAYPOINT_MARKER_PX", 1, "px", "our choice (rendering)",
    "px: marker radius, a 3 x 3 pixel dot at least",
)
WAYPOINT_MARKER_RADIUS = _const(
    "WAYPOINT_MARKER_RADIUS", 150.0, "m", "our choice (rendering)",
    "m: waypoint marker radius at full size (4 px at 600)",
)
SHIP_BEAM_FRACTION = _const(
    "SHIP_BEAM_FRACTION", 0.25, "-", "our choice (rendering)",
    "beam / length of the drawn polygon: a real L/6 hull is 1.5 px at 600",
)
LINE_WIDTH_DIVISOR = _const(
    "LINE_WIDTH_DIVISOR", 250, "-", "our choice (rendering)",
    "outline width = max(1, size // 250): 1 px at 84, 2 px at 600",
)

def deg(x: float) -> float:
    """Degrees to radians (named for reading: ``deg(25)``)."""
    return math.radians(x)


def constants_table() -> str:
    """The Markdown table of every constant, as shown in docs/guide/constants.md."""
    lines = ["| name | value | unit | source | note |", "|---|---|---|---|---|"]
    for c in CONSTANTS:
        lines.append(f"| `{c.name}` | {c.value} | {c.unit} | {c.source} | {c.note} |")
    return "\n".join(lines)
