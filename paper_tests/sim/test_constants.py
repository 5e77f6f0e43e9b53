"""Every constant the paper gives has the paper's value; every value it leaves open says why.

Wang & Jin (2024): §3.1 (Eq. 6-11), Table 1, §3.2.2, §4.1, §4.2.1-4.2.3, §4.3 (Eq. 12-17).
The table of constants in docs/guide/constants.md is ``shipcolav.sim.config.constants_table()``,
word for word.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from shipcolav.sim import config

NM = 1852.0  # m
L = 300.0  # m, own-ship length (§4.2.1)

# name -> (value the paper gives, where)
PAPER_VALUES: dict[str, tuple[object, str]] = {
    "K_BASE": (0.1555, "§3.1: rudder gain 'set as 0.1555'"),
    "T_BASE": (73.77, "§3.1: inertia 'which is 73.77'"),
    "K_CASE1": (0.05, "§4.1: 'the rudder gain is 0.05'"),
    "T_CASE1": (50.0, "§4.1: 'the moment of inertia is 50'"),
    "SPEED": (15.0, "§3.1: 'a constant number of 15 m/s'"),
    "PHI1_DEG": (10.0, "§3.1: 'Threshold phi_1 ... is set at 10 deg'"),
    "PHI2_DEG": (70.0, "§3.1: 'phi_2 is set to 70 deg'"),
    "COMPLETION_HEADING_DEG": (1.0, "§3.2.2: 'a certain threshold, 1 degree in this study'"),
    "ACTIONS_DEG": ((-25.0, -20.0, -15.0, 0.0, 15.0, 20.0, 25.0), "Table 1"),
    "KEEP_COURSE_ACTION": (3, "Table 1: a4 = 0 deg"),
    "SHIP_LENGTH": (L, "§4.2.1: 'the own-ship length is set to be 300 m'"),
    "DOMAIN_HALF_MAJOR": (4 * L, "§4.2.1: 4L = 1200 m"),
    "DOMAIN_HALF_MINOR": (1.6 * L, "§4.2.1: 1.6L = 480 m"),
    "COLREG_R": (5 * NM, "§4.2.2: R = 5 nm"),
    "COLREG_r": (2 * NM, "§4.2.2: r = 2 nm"),
    "BUMPER_LENGTH": (6.4 * L, "§4.2.3: longer axis 6.4 times the length"),
    "BUMPER_WIDTH": (1.6 * L, "§4.2.3: shorter axis 1.6 times the length"),
    "R_GOAL": (1000.0, "§4.3, Eq. 12: R_goal = 1000"),
    "R_COL": (-1000.0, "§4.3, Eq. 12: R_col = -1000"),
    "R_COLREG_FOLLOW": (2.0, "§4.3 text (see test_colregs_reward_follows_the_text)"),
    "R_COLREG_VIOLATE": (-5.0, "§4.3 text (see test_colregs_reward_follows_the_text)"),
    "K1_DIST": (0.5, "§4.3, Eq. 16: k1 = 0.5"),
    "K2_DEV": (2.5, "§4.3, Eq. 17: k2 = 2.5"),
}

# The paper names these colours (§4.2, Fig. 5; §4.2.1; §4.2.2) but not their RGB values.
PAPER_COLOURS = {
    "COLOUR_WAYPOINT_LINE": "white",
    "COLOUR_TARGET": "green",
    "COLOUR_DOMAIN": "blue",
    "COLOUR_R": "red",
    "COLOUR_r": "black",
}

BY_NAME = {c.name: c for c in config.CONSTANTS}


def _cites_paper(source: str) -> bool:
    return source.startswith(("§", "Eq.", "Table", "Fig."))


def _colour_name(rgb: tuple[int, int, int]) -> str:
    if min(rgb) >= 200:
        return "white"
    if max(rgb) <= 60:
        return "black"
    return {0: "red", 1: "green", 2: "blue"}[max(range(3), key=lambda i: rgb[i])]


@pytest.mark.parametrize("name", sorted(PAPER_VALUES))
def test_paper_constant_has_the_papers_value(name: str) -> None:
    expected, where = PAPER_VALUES[name]
    assert name in BY_NAME, f"{name} missing from config.CONSTANTS ({where})"
    value = getattr(config, name)
    if isinstance(expected, tuple):
        assert tuple(value) == pytest.approx(expected), where
    else:
        assert value == pytest.approx(expected), where
    assert not BY_NAME[name].ours, f"{name} comes from the paper ({where}), not our choice"


@pytest.mark.parametrize("name", sorted(PAPER_COLOURS))
def test_paper_colour_is_the_named_colour(name: str) -> None:
    assert _colour_name(getattr(config, name)) == PAPER_COLOURS[name]


def test_every_constant_citing_the_paper_is_checked_here() -> None:
    """A new constant whose source is the paper must get its value checked above."""
    unchecked = [
        c.name
        for c in config.CONSTANTS
        if _cites_paper(c.source) and c.name not in PAPER_VALUES and c.name not in PAPER_COLOURS
    ]
    assert not unchecked, f"add the paper's value for {unchecked} to PAPER_VALUES"


def test_derived_lengths_follow_from_the_ship_length() -> None:
    """§4.2.1 and §4.2.3 give the domain and the bumper as multiples of L."""
    length = config.SHIP_LENGTH
    assert config.DOMAIN_HALF_MAJOR == pytest.approx(4 * length)
    assert config.DOMAIN_HALF_MINOR == pytest.approx(1.6 * length)
    assert config.BUMPER_LENGTH == pytest.approx(6.4 * length)
    assert config.BUMPER_WIDTH == pytest.approx(1.6 * length)
    assert config.COLREG_R == pytest.approx(5 * config.NM)
    assert config.COLREG_r == pytest.approx(2 * config.NM)
    assert config.COLREG_r < config.COLREG_R


def test_colregs_reward_follows_the_text() -> None:
    """R_colregs is +2 for following the rule and -5 for violating it: §4.3's text, not Eq. 14.

    Eq. 14 prints "if the own ship follows COLREGs: R_colregs = -5; if the own ship violates
    COLREGs: R_colregs = 2". The paragraph that explains it says the opposite: "if the agent turns
    right, following the COLREG rules, a small reward will be given, R_colregs = 2. If the action
    violates the COLREG rules, like turning left or keeping the current direction, a -5 penalty
    will be assigned with R_colregs." Only the text's way round makes sense: a reward for breaking
    the rule would teach the agent to break it, and §4.1's case 4 calls breaking it a "temporary
    sacrifice". The equation's values are swapped; we follow the text
    (docs/guide/decisions.md#reward).
    """
    assert config.R_COLREG_FOLLOW == 2.0
    assert config.R_COLREG_VIOLATE == -5.0
    assert config.R_COLREG_FOLLOW > 0 > config.R_COLREG_VIOLATE


def test_every_constant_is_registered_once_with_its_module_value() -> None:
    names = [c.name for c in config.CONSTANTS]
    assert len(names) == len(set(names)), "a constant is registered twice"
    for c in config.CONSTANTS:
        assert getattr(config, c.name) == c.value, c.name
        assert c.unit.strip(), f"{c.name} has no unit"
        assert c.source.strip(), f"{c.name} has no source"


def test_every_choice_of_ours_says_why() -> None:
    ours = [c for c in config.CONSTANTS if c.ours]
    assert ours, "the paper leaves values open (k of Eq. 11, the step size...): mark them"
    missing = [c.name for c in ours if not c.note.strip()]
    assert not missing, f"our choices without a reason: {missing}"


DOCS = Path(__file__).resolve().parents[2] / "docs" / "guide"


def test_the_constants_table_of_the_docs_is_generated_from_config() -> None:
    text = (DOCS / "constants.md").read_text(encoding="utf-8")
    found = re.search(r"<!-- constants:start -->\n(.*?)\n<!-- constants:end -->", text, re.S)
    assert found, ("docs/guide/constants.md lacks the <!-- constants:start --> / "
                   "<!-- constants:end -->")
    assert found.group(1).strip() == config.constants_table().strip(), (
        "docs/guide/constants.md's table is stale: paste the output of "
        "`python -m shipcolav constants` between the markers"
    )


def test_the_departures_quote_the_simulator_as_it_is() -> None:
    """The numbers of docs/guide/departures.md ("Where this replication departs") are the
    simulator's: the gain, the completion thresholds, and a 25 deg starboard turn of the base ship
    (peak heading, duration in simulation steps of SIM_DT, distance covered)."""
    import math

    from shipcolav.sim.env import ShipEnv

    readme = " ".join((DOCS / "departures.md").read_text(encoding="utf-8").split())
    env = ShipEnv("base")
    env.reset(seed=0)
    trace = env.trace_action(len(config.ACTIONS_DEG) - 1)
    env.close()
    peak = max(math.degrees(t["heading"]) for t in trace)
    duration = trace[-1]["time"]
    quoted = {
        f"k = {config.RUDDER_GAIN:g} with u1 = k": "Eq. 11's gain",
        f"peaks at {peak:.0f} deg and takes about {duration:.0f} s ({len(trace)} steps of "
        f"{config.SIM_DT:.0f} s)": "the 25 deg turn",
        f"covers about {config.SPEED * duration / 1000:.1f} km": "one decision's distance",
        f"Heading within {config.COMPLETION_HEADING_DEG:g} deg (§3.2.2) and yaw rate below "
        f"{config.COMPLETION_YAW_RATE_DEG_S:g} deg/s": "the completion test",
        f"after at least {config.MIN_ACTION_DURATION:.0f} s": "the minimum action length",
    }
    missing = [f"{what}: {text!r}" for text, what in quoted.items() if text not in readme]
    assert not missing, ("docs/guide/departures.md quotes other numbers than the simulator has:\n"
                         + "\n".join(missing))
