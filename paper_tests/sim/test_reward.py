"""The compound reward of §4.3, Eq. 12-17, term by term, and as the environment sums it.

R_tot = R_goal + R_col + R_colregs + R_dist + R_dev (Eq. 12), per simulation step; the reward of
an action r_a is the sum over the steps it lasts (§3.2.2, Fig. 2). Hand numbers use
k1 = 0.5, k2 = 2.5 (Eq. 16-17), distances in R_dist counted in DIST_UNIT = 100 m (our choice),
R = 5 nm = 9260 m and r = 2 nm = 3704 m (§4.2.2).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from shipcolav.sim import config
from shipcolav.sim.cases import CASE_NAMES
from shipcolav.sim.colregs import Encounter, Zone, colreg_zone
from shipcolav.sim.env import ShipEnv
from shipcolav.sim.reward import (
    TERMS,
    collision_reward,
    colregs_reward,
    deviation,
    deviation_reward,
    distance_reward,
    goal_reward,
)
from shipcolav.sim.scenarios import Case, TargetShip
from shipcolav.sim.scripted import FirstTurnThenLookahead, keep_course

RIGHT, LEFT, KEEP = math.radians(15.0), math.radians(-15.0), 0.0
GIVING_WAY = (Encounter.GIVE_WAY, Encounter.HEAD_ON, Encounter.OVERTAKING)
STANDING_ON = (Encounter.STAND_ON, Encounter.OVERTAKEN, Encounter.CLEAR)


# --- Eq. 12: the episodic terms -------------------------------------------------------------------
def test_goal_and_collision_terms() -> None:
    """Eq. 12 / §4.3: "R_goal = 1000 and R_col = -1000 will be given if the agent reaches the
    waypoint or collides with target-ships ... Otherwise, a 0 value will be assigned"."""
    assert goal_reward(True) == 1000.0 and goal_reward(False) == 0.0
    assert collision_reward(True) == -1000.0 and collision_reward(False) == 0.0


def test_the_five_terms_of_eq12() -> None:
    """Eq. 12 has five terms; the environment reports each under these names, in this order."""
    assert TERMS == ("goal", "col", "colregs", "dist", "dev")


# --- Eq. 13-15: the COLREG term -------------------------------------------------------------------
def test_colregs_reward_follows_the_text() -> None:
    """§4.3: "if the agent turns right, following the COLREG rules, a small reward will be given,
    R_colregs = 2. If the action violates the COLREG rules, like turning left or keeping the
    current direction, a -5 penalty will be assigned with R_colregs."

    Eq. 14 prints the two values the other way round ("if the own ship follows COLREGs: R_colregs =
    -5; if the own ship violates COLREGs: R_colregs = 2"), which would reward breaking the rule and
    contradict the paragraph that explains it. We follow the text (docs/guide/decisions.md#reward):
    +2 for following, -5 for violating."""
    assert (config.R_COLREG_FOLLOW, config.R_COLREG_VIOLATE) == (2.0, -5.0)
    assert colregs_reward(Encounter.GIVE_WAY, Zone.COLREG, RIGHT) == 2.0
    assert colregs_reward(Encounter.GIVE_WAY, Zone.COLREG, LEFT) == -5.0
    assert colregs_reward(Encounter.GIVE_WAY, Zone.COLREG, KEEP) == -5.0


@pytest.mark.parametrize("encounter", GIVING_WAY)
@pytest.mark.parametrize("change_deg", config.ACTIONS_DEG)
def test_colregs_reward_when_giving_way(encounter: Encounter, change_deg: float) -> None:
    """Eq. 14 (values of the §4.3 text): in the COLREG zone, when giving way (crossing give-way,
    head-on, overtaking), +2 for a starboard turn (15, 20, 25 deg), -5 for keeping course or a
    port turn."""
    expected = 2.0 if change_deg > 0 else -5.0
    assert colregs_reward(encounter, Zone.COLREG, math.radians(change_deg)) == expected


@pytest.mark.parametrize("encounter", STANDING_ON)
@pytest.mark.parametrize("change_deg", config.ACTIONS_DEG)
def test_colregs_reward_when_standing_on(encounter: Encounter, change_deg: float) -> None:
    """§4.3: "if the own-ship owns the road right, the 'stand-on' scenario ... the maneuver of
    own-ship will not be restricted": 0 whatever the action (also once past and clear)."""
    assert colregs_reward(encounter, Zone.COLREG, math.radians(change_deg)) == 0.0


@pytest.mark.parametrize("encounter", list(Encounter))
@pytest.mark.parametrize("change_deg", config.ACTIONS_DEG)
def test_colregs_reward_is_zero_beyond_R_and_inside_r(encounter: Encounter,
                                                       change_deg: float) -> None:
    """Eq. 13 (target_dist > R: 0) and Eq. 15 (target_dist < r: 0, "the own-ship can take any
    action to avoid collisions, even violating COLREG rules"), checked 1 m either side of R and r:
    only 9259 m and 3705 m are in the COLREG zone."""
    change = math.radians(change_deg)
    for d in (config.COLREG_R + 1.0, config.COLREG_r - 1.0, 0.0, 30_000.0):
        assert colregs_reward(encounter, colreg_zone(d), change) == 0.0
    inside = colregs_reward(encounter, colreg_zone(config.COLREG_R - 1.0), change)
    assert inside == colregs_reward(encounter, colreg_zone(config.COLREG_r + 1.0), change)
    assert inside == colregs_reward(encounter, Zone.COLREG, change)


def test_colregs_reward_summed_over_several_target_ships() -> None:
    """§4.3: "If multiple target-ships appear, R_colregs of each target-ship will be summed up".
    Keeping course with a give-way ship and a head-on ship in the COLREG zone, a stand-on ship in
    it and a give-way ship beyond R: -5 - 5 + 0 + 0 = -10 per step; turning right: 2 + 2 = 4."""
    ships = [(Encounter.GIVE_WAY, Zone.COLREG), (Encounter.HEAD_ON, Zone.COLREG),
             (Encounter.STAND_ON, Zone.COLREG), (Encounter.GIVE_WAY, Zone.SAFE)]
    assert sum(colregs_reward(e, z, KEEP) for e, z in ships) == -10.0
    assert sum(colregs_reward(e, z, RIGHT) for e, z in ships) == 4.0


THREE_SHIPS = Case(
    "three ships", "two give-way ships and one stand-on ship in the COLREG zone",
    own_start=(0.0, 0.0, 0.0), waypoint=(15000.0, 0.0),
    target_ships=(
        TargetShip("give-way A", 4000.0, 4000.0, 270.0),  # 5657 m on the starboard bow
        TargetShip("give-way B", 2000.0, 6000.0, 225.0),  # 6325 m, 71.6 deg to starboard
        TargetShip("stand-on C", 4000.0, -4000.0, 90.0),  # 5657 m on the port bow
    ),
)


def test_env_sums_colregs_over_target_ships_and_steps() -> None:
    """§4.3 and §3.2.2 (Fig. 2), worked by hand through the environment. Own ship at the origin
    heading north for a waypoint 15 km north; two give-way ships and one stand-on ship, all
    between r and R and closing. Keep course lasts MIN_ACTION_DURATION = 60 s = 3 steps (the ships
    stay in the zone: after 60 s ship A is at 4384 m > r). Per step R_colregs = -5 - 5 + 0, so
    -30; R_dist = 0.5 * 900 m / 100 m = 4.5 (telescoping over the steps); R_dev = 2.5 * 3 = 7.5
    (heading at the waypoint); r_a = -30 + 4.5 + 7.5 = -18."""
    env = ShipEnv(THREE_SHIPS)
    env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(config.KEEP_COURSE_ACTION)
    assert info["sim_steps"] == 3
    assert [e for e, _ in info["colregs"]] == ["crossing give-way", "crossing give-way",
                                                "crossing stand-on"]
    terms = info["reward_terms"]
    assert terms == pytest.approx({"goal": 0.0, "col": 0.0, "colregs": -30.0, "dist": 4.5,
                                   "dev": 7.5})
    assert reward == pytest.approx(-18.0)
    assert not terminated and not truncated
    env.close()


# --- Eq. 16: distance -----------------------------------------------------------------------------
def test_distance_reward_hand_values() -> None:
    """Eq. 16: R_dist = k1 (prev_dist - curr_dist), k1 = 0.5, distances in 100 m. One SIM_DT = 20 s
    step at 15 m/s straight at the waypoint closes 300 m: 0.5 * 300 / 100 = 1.5; opening by 300 m
    gives -1.5; no change 0."""
    assert distance_reward(22224.0, 21924.0) == pytest.approx(1.5)
    assert distance_reward(21924.0, 22224.0) == pytest.approx(-1.5)
    assert distance_reward(1000.0, 900.0) == pytest.approx(0.5)
    assert distance_reward(5000.0, 5000.0) == 0.0


def test_distance_reward_positive_when_closing() -> None:
    """§4.3: "If the distance is shortened at the current step compared to the last step, R_dist
    is positive. Otherwise, R_dist is negative"; linear in the distance gained ("Linear
    shaping")."""
    rng = np.random.default_rng(0)
    for prev, curr in rng.uniform(0, 30_000, size=(50, 2)):
        r = distance_reward(prev, curr)
        assert (r > 0) == (curr < prev)
        assert r == pytest.approx(0.5 * (prev - curr) / 100.0)


# --- Eq. 17: deviation ----------------------------------------------------------------------------
def test_deviation_reward_hand_values() -> None:
    """Eq. 17: R_dev = k2 exp(-|dev|), k2 = 2.5, dev in radians: 2.5 at dev = 0 (the maximum,
    heading straight at the waypoint), 2.5/e = 0.919699 at 1 rad, 2.5 e^-pi = 2.5 * 0.0432139 =
    0.108035 heading away."""
    assert deviation_reward(0.0) == 2.5
    assert deviation_reward(1.0) == pytest.approx(2.5 / math.e) == pytest.approx(0.919699, abs=1e-6)
    assert deviation_reward(math.pi) == pytest.approx(0.108035, abs=1e-6)


def test_deviation_reward_symmetric_and_falling() -> None:
    """Eq. 17 / §4.3: "If the angle is 0, the agent moves directly toward the waypoint, R_dev is
    maximum"; exponential, so symmetric in dev and strictly falling with |dev| either side."""
    devs = np.linspace(0.0, math.pi, 50)
    values = [deviation_reward(d) for d in devs]
    assert all(a > b for a, b in zip(values, values[1:], strict=False))
    for d in devs:
        assert deviation_reward(-d) == deviation_reward(d)
        assert deviation_reward(d) <= 2.5


def test_deviation_angle_hand_values() -> None:
    """§4.3: dev is "the angle between the heading direction of the own-ship and the direction of
    the straight line connecting the own-ship and the goal": ship at the origin heading north,
    waypoint north-east: +45 deg (starboard); north-west: -45 deg; heading east, waypoint north:
    -90 deg; waypoint dead astern: 180 deg (as -pi)."""
    assert math.degrees(deviation(0, 0, 0, 1000, 1000)) == pytest.approx(45.0)
    assert math.degrees(deviation(0, 0, 0, 1000, -1000)) == pytest.approx(-45.0)
    assert math.degrees(deviation(0, 0, math.pi / 2, 1000, 0)) == pytest.approx(-90.0)
    assert abs(math.degrees(deviation(0, 0, 0, -1000, 0))) == pytest.approx(180.0)


# --- the environment's sums -----------------------------------------------------------------------
def _episode(case: str, policy, max_decisions: int = 200) -> list[tuple[float, bool, bool, dict]]:
    env = ShipEnv(case)
    env.reset(seed=0)
    steps = []
    for _ in range(max_decisions):
        _, reward, terminated, truncated, info = env.step(policy(env))
        steps.append((reward, terminated, truncated, info))
        if terminated or truncated:
            break
    env.close()
    return steps


def test_collision_episode_ends_with_minus_1000() -> None:
    """Eq. 12: keeping course in the base case runs into target ship 1 (§4.1); the last step
    carries reward_terms["col"] == -1000 and terminates, and no earlier step has a goal or
    collision term."""
    steps = _episode("base", keep_course)
    *before, (_, terminated, truncated, info) = steps
    assert info["outcome"] == "collision" and terminated and not truncated
    assert info["reward_terms"]["col"] == -1000.0 and info["reward_terms"]["goal"] == 0.0
    for _, term, trunc, inf in before:
        assert not term and not trunc
        assert inf["reward_terms"]["col"] == inf["reward_terms"]["goal"] == 0.0


def test_goal_episode_ends_with_plus_1000() -> None:
    """Eq. 12: turning right early and then steering for the waypoint reaches it in the base case;
    the last step carries reward_terms["goal"] == +1000 and terminates."""
    steps = _episode("base", FirstTurnThenLookahead(6))
    *before, (_, terminated, truncated, info) = steps
    assert info["outcome"] == "goal" and terminated and not truncated
    assert info["reward_terms"]["goal"] == 1000.0 and info["reward_terms"]["col"] == 0.0
    assert all(inf["reward_terms"]["goal"] == 0.0 for *_, inf in before)


def _random_policy(seed: int):
    rng = np.random.default_rng(seed)
    return lambda env: int(rng.integers(7))


@pytest.mark.parametrize(
    ("case", "policy"),
    [("base", keep_course), ("base", FirstTurnThenLookahead(6)),
     ("case4", FirstTurnThenLookahead(0)), ("case2", _random_policy(1)),
     ("case1", _random_policy(2))],
    ids=["base-keep", "base-right", "case4-left", "case2-random", "case1-random"],
)
def test_reward_is_the_sum_of_the_terms_every_step(case: str, policy) -> None:
    """Eq. 12 summed over an action (§3.2.2): every step's reward equals the sum of its five
    reward_terms."""
    for reward, _, _, info in _episode(case, policy):
        assert set(info["reward_terms"]) == set(TERMS)
        assert reward == pytest.approx(sum(info["reward_terms"].values()), rel=1e-12, abs=1e-9)


# --- scale: shaping must not dominate -------------------------------------------------------------
SCRIPTED = {
    "base": FirstTurnThenLookahead(6),
    "case1": FirstTurnThenLookahead(6),
    "case2": FirstTurnThenLookahead(6),
    "case3": FirstTurnThenLookahead(6),
    "case4": FirstTurnThenLookahead(0),  # starboard turns collide in case 4
}


@pytest.mark.parametrize("case", CASE_NAMES)
def test_shaping_stays_well_below_the_episodic_terms(case: str) -> None:
    """§4.3: k1 and k2 make "the shaping components not dominate over episodic and COLREG-related
    components" (docs/guide/decisions.md#reward-scale: summed shaping well below 1000). Over a whole
    scripted episode in every case (avoid as the case requires, then the waypoint; and keeping
    course) R_dist + R_dev sums to under 500. Observed: about 236-241 for the avoiding episodes, 144
    for keep course."""
    for policy in (SCRIPTED[case], keep_course):
        steps = _episode(case, policy)
        shaping = sum(i["reward_terms"]["dist"] + i["reward_terms"]["dev"] for *_, i in steps)
        assert 0.0 < shaping < 500.0


def test_shaping_bound_over_any_episode() -> None:
    """§4.3 scale, worked by hand from the constants: R_dist telescopes to
    0.5 (d_start - d_end) / 100 m <= 0.5 * 22224 / 100 = 111.1 over any episode, and R_dev <= 2.5
    per step over at most TIME_LIMIT / SIM_DT = 3600 / 20 = 180 steps, 450: no episode can sum
    more than 561 of shaping, below R_goal = 1000 (though not "well below" in the worst case;
    real episodes stay near 240, see above)."""
    start_distance = 2 * config.IMAZU_DISTANCE
    bound = (config.K1_DIST * start_distance / config.DIST_UNIT
             + config.K2_DEV * config.TIME_LIMIT / config.SIM_DT)
    assert bound == pytest.approx(561.12)
    assert bound < config.R_GOAL
