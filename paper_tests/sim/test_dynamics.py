"""Ship dynamics, §3.1 (Eq. 1-11), and action completion, §3.2.2 (Fig. 2) and §4.1.

The own ship follows the first-order Nomoto model (Eq. 6-10) under the rudder law of Eq. 11,
integrated exactly by ``shipcolav.sim.dynamics.Steering``. These tests check

* Eq. 11 and Eq. 6-10 as pure functions, with numbers worked by hand;
* the exact integrator against an independent numerical solution (scipy's DOP853 applied to
  ``nomoto_rhs`` and ``rudder_command``, which ``Steering`` itself never calls) and against the
  closed-form second-order response in the linear regime;
* that every Table 1 action settles on its commanded course and stays there;
* the consequence §4.1 requires: the lighter case-1 ship (K = 0.05, T = 50) completes a turn in
  fewer simulation steps than the base ship (K = 0.1555, T = 73.77), and why that needs the
  yaw-rate condition of the completion criterion;
* that invalid parameters and states are refused with an error naming the value.

Hand numbers below use the package's choice k = RUDDER_GAIN = 0.3 (Eq. 11's k, not given by the
paper) and SIM_DT = 20 s, MIN_ACTION_DURATION = 60 s (see ``shipcolav.sim.config``).
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from shipcolav.sim import config
from shipcolav.sim.dynamics import (
    BASE_SHIP,
    CASE1_SHIP,
    COMPLETION_HEADING,
    SUBSTEPS,
    ShipParams,
    ShipState,
    Steering,
    nomoto_rhs,
    rudder_command,
    straight_line,
)
from shipcolav.sim.env import ShipEnv
from shipcolav.sim.scenarios import Case

TURNS_DEG = [a for a in config.ACTIONS_DEG if a != 0.0]  # Table 1 without a4 (keep course)
SHIPS = {"base": BASE_SHIP, "case1": CASE1_SHIP}


def deg(x: float) -> float:
    return math.radians(x)


# --- helpers ------------------------------------------------------------------------------------
def heading_only(steering: Steering) -> bool:
    """The completion test §3.2.2 states literally: remaining heading difference under 1 deg."""
    return abs(steering.error) < COMPLETION_HEADING


def completion_steps(ship: ShipParams, change_deg: float, completed=Steering.completed) -> int:
    """Simulation steps (SIM_DT each) until an action from rest is complete, counted as the
    environment counts them: SUBSTEPS sub-steps per step, the test made at the end of a step and
    only once MIN_ACTION_DURATION has elapsed."""
    steering = Steering(ship, ShipState(0.0, 0.0, 0.0, 0.0), deg(change_deg))
    h = config.SIM_DT / SUBSTEPS
    elapsed, steps = 0.0, 0
    while steps < 1000:
        for _ in range(SUBSTEPS):
            steering.advance(h)
            elapsed += h
        steps += 1
        if elapsed >= config.MIN_ACTION_DURATION and completed(steering):
            return steps
    raise AssertionError(f"{change_deg} deg action never completed")


# --- Eq. 11: the rudder law ----------------------------------------------------------------------
K_GAIN = 0.3  # Eq. 11's k (our choice, config.RUDDER_GAIN)


def test_rudder_gain_is_the_value_worked_by_hand() -> None:
    """Eq. 11: the hand numbers in this file are worked with k = 0.3 (config.RUDDER_GAIN)."""
    assert config.RUDDER_GAIN == K_GAIN


@pytest.mark.parametrize(
    ("error_deg", "rudder_deg"),
    [
        (0.0, 0.0),
        (5.0, 1.5),  # linear: 0.3 * 5
        (-5.0, -1.5),
        (10.0, 3.0),  # |e| <= phi1 = 10 deg is still linear: 0.3 * 10
        (-10.0, -3.0),
        (10.01, 24.003),  # above phi1: 0.3 * (10.01 + 70)
        (25.0, 28.5),  # 0.3 * (25 + 70)
        (-25.0, -28.5),  # 0.3 * (-25 - 70)
    ],
)
def test_rudder_command_eq11_hand_values(error_deg: float, rudder_deg: float) -> None:
    """Eq. 11: u1 = k e for |e| <= phi1 = 10 deg, u1 = k (e + sign(e) phi2), phi2 = 70 deg, above;
    e is the heading still to turn, in radians in and out."""
    assert rudder_command(deg(error_deg)) == pytest.approx(deg(rudder_deg), rel=1e-12, abs=1e-15)


def test_rudder_command_is_linear_below_phi1_and_boosted_above() -> None:
    """Eq. 11: below phi1 the law is the straight line k e; above it, the same line shifted by
    k phi2 in the direction of the turn ("starting with the original command heading course plus
    an offset course phi2 in the same direction", §3.1). It is odd in e."""
    for e in np.linspace(-10.0, 10.0, 41):
        assert rudder_command(deg(e)) == pytest.approx(K_GAIN * deg(e), abs=1e-15)
    for e in np.linspace(10.5, 180.0, 40):
        assert rudder_command(deg(e)) == pytest.approx(K_GAIN * deg(e + 70.0))
        assert rudder_command(deg(-e)) == pytest.approx(-rudder_command(deg(e)))
    # the jump at phi1: from k*10 = 3 deg to k*80 = 24 deg
    assert rudder_command(deg(10.0 + 1e-9)) - rudder_command(deg(10.0)) == pytest.approx(deg(21.0))


def test_rudder_command_uses_the_given_k() -> None:
    """Eq. 11 with another k: u1 = 0.2 * (25 + 70) deg = 19 deg."""
    assert rudder_command(deg(25.0), k=0.2) == pytest.approx(deg(19.0))


# --- Eq. 6-10: the Nomoto right-hand side --------------------------------------------------------
def test_nomoto_rhs_eq6_to_10_at_a_hand_state() -> None:
    """Eq. 6-10 at x = (x1, x2, x3, x4, x5) = (0.01 rad/s, 0.3 rad, 100 m, 200 m, 15 m/s), u1 =
    0.05 rad, base ship (K = 0.1555, T = 73.77):
    x1' = -0.01/73.77 + 0.1555/73.77 * 0.05 = -0.002225/73.77 = -3.016131e-5 rad/s^2,
    x2' = x1 = 0.01, x3' = 15 cos 0.3 = 14.330047 m/s (north), x4' = 15 sin 0.3 = 4.432803 m/s
    (east), x5' = 0 (constant speed, §3.1)."""
    d = nomoto_rhs([0.01, 0.3, 100.0, 200.0, 15.0], 0.05, BASE_SHIP)
    assert d[0] == pytest.approx(-3.016131e-5, rel=1e-6)
    assert d[1] == 0.01
    assert d[2] == pytest.approx(14.330047, rel=1e-7)
    assert d[3] == pytest.approx(4.432803, rel=1e-7)
    assert d[4] == 0.0


def test_nomoto_rhs_heading_convention() -> None:
    """Eq. 8-9 with heading clockwise from north: heading 0 moves north (+x), 90 deg east (+y);
    Eq. 6 at rest with rudder u1 gives x1' = K u1 / T (case-1 ship: 0.05 * 0.1 / 50 = 1e-4)."""
    north = nomoto_rhs([0.0, 0.0, 0.0, 0.0, 15.0], 0.0, BASE_SHIP)
    assert north == pytest.approx([0.0, 0.0, 15.0, 0.0, 0.0])
    east = nomoto_rhs([0.0, math.pi / 2, 0.0, 0.0, 15.0], 0.0, BASE_SHIP)
    assert east == pytest.approx([0.0, 0.0, 0.0, 15.0, 0.0], abs=1e-12)
    assert nomoto_rhs([0.0, 0.0, 0.0, 0.0, 15.0], 0.1, CASE1_SHIP)[0] == pytest.approx(1e-4)


def test_straight_line_target_ship() -> None:
    """§3.2: target ships keep course and speed: 100 s at 15 m/s on course 270 (west) from
    (0, 1500) ends at (0, 0)."""
    x, y = straight_line(0.0, 1500.0, deg(270.0), 15.0, 100.0)
    assert (x, y) == pytest.approx((0.0, 0.0), abs=1e-9)


# --- the exact integrator -------------------------------------------------------------------------
def _reference(ship: ShipParams, change: float, times: np.ndarray) -> np.ndarray:
    """Eq. 6-10 under Eq. 11, integrated numerically from rest at heading 0 (independent of
    Steering, which uses a closed form and never calls these two functions)."""

    def f(_t: float, x: np.ndarray) -> list[float]:
        return nomoto_rhs(list(x), rudder_command(change - x[1], ship.rudder_gain), ship)

    sol = solve_ivp(f, (0.0, times[-1]), [0.0, 0.0, 0.0, 0.0, ship.speed], method="DOP853",
                    rtol=1e-10, atol=1e-10, max_step=1.0, t_eval=times)
    assert sol.success
    return sol.y


@pytest.mark.parametrize(
    ("ship_name", "change_deg"), [("base", 25.0), ("base", -20.0), ("case1", 25.0)]
)
def test_exact_integration_matches_solve_ivp(ship_name: str, change_deg: float) -> None:
    """§3.1: Steering's closed-form integration of Eq. 6-11 agrees with scipy's DOP853 (rtol
    1e-10, max_step 1 s) on the same rudder law to under 0.1 m in position and 1e-3 deg in heading
    at every SIM_DT over the whole action (and 20 s beyond), through every switch of Eq. 11's
    regime (7 for the base ship's 25 deg turn, 5 for its -20 deg turn, 3 for the case-1 ship's
    25 deg turn)."""
    ship = SHIPS[ship_name]
    duration = completion_steps(ship, change_deg) * config.SIM_DT + config.SIM_DT
    times = np.arange(0.0, duration + 1e-9, config.SIM_DT)
    ref = _reference(ship, deg(change_deg), times)
    state = ShipState(0.0, 0.0, 0.0, 0.0)
    steering = Steering(ship, state, deg(change_deg))
    for i, _ in enumerate(times):
        if i:
            for _ in range(SUBSTEPS):
                steering.advance(config.SIM_DT / SUBSTEPS)
        assert math.hypot(state.x - ref[2, i], state.y - ref[3, i]) < 0.1
        assert abs(math.degrees(state.heading - ref[1, i])) < 1e-3
        assert abs(math.degrees(state.yaw_rate - ref[0, i])) < 1e-4


@pytest.mark.parametrize("h", [10.0, 20.0, 40.0])
def test_advance_does_not_depend_on_the_step_size(h: float) -> None:
    """§3.1: the heading integration is exact, so advancing 1000 s in calls of h seconds (up to
    40 s) gives the heading of 1 s calls to 1e-9 deg: the regime switches of Eq. 11 are located
    inside a call. Positions use Simpson's rule per call (the module's design is 5 s calls) and
    agree to 0.1 m for calls up to SIM_DT = 20 s. The environment calls it with 5 s."""
    for ship in SHIPS.values():
        for change_deg in (15.0, 20.0, 25.0, -25.0):
            one, many = ShipState(0.0, 0.0, 0.0, 0.0), ShipState(0.0, 0.0, 0.0, 0.0)
            s1, s2 = Steering(ship, one, deg(change_deg)), Steering(ship, many, deg(change_deg))
            for _ in range(round(1000 / h)):
                s1.advance(h)
                for _ in range(round(h)):
                    s2.advance(1.0)
                assert abs(math.degrees(one.heading - many.heading)) < 1e-9
                if h <= config.SIM_DT:
                    assert math.hypot(one.x - many.x, one.y - many.y) < 0.1


def test_one_long_advance_equals_many_short_ones() -> None:
    """§3.1: "Advance the own ship by h seconds, splitting at any switch of Eq. 11's regime" holds
    for any h: one 500 s call equals 100 calls of 5 s."""
    one, many = ShipState(0.0, 0.0, 0.0, 0.0), ShipState(0.0, 0.0, 0.0, 0.0)
    Steering(BASE_SHIP, one, deg(25.0)).advance(500.0)
    s = Steering(BASE_SHIP, many, deg(25.0))
    for _ in range(100):
        s.advance(5.0)
    assert abs(math.degrees(one.heading - many.heading)) < 1e-6
    assert math.hypot(one.x - many.x, one.y - many.y) < 0.1


def test_linear_regime_is_the_closed_form_second_order_response() -> None:
    """Eq. 6, 7, 11 (|e| <= 10 deg throughout): with u1 = k (psi_c - psi) the heading obeys
    T psi'' + psi' + K k psi = K k psi_c. Base ship: K k T = 0.1555 * 0.3 * 73.77 = 3.4414,
    w_n = sqrt(K k / T) = 0.025148 rad/s, zeta = 1 / (2 sqrt(K k T)) = 0.26953, so from rest
    psi(t) = psi_c (1 - e^(-zeta w_n t) (cos w_d t + zeta/sqrt(1-zeta^2) sin w_d t)),
    w_d = w_n sqrt(1 - zeta^2). A 5 deg command overshoots by about 0.415 * 5 = 2.1 deg, so it never
    leaves the linear regime."""
    K, T, k = BASE_SHIP.K, BASE_SHIP.T, BASE_SHIP.rudder_gain
    wn, zeta = math.sqrt(K * k / T), 1.0 / (2.0 * math.sqrt(K * k * T))
    assert (wn, zeta) == pytest.approx((0.025148, 0.26953), rel=1e-4)
    wd = wn * math.sqrt(1.0 - zeta**2)
    psi_c = deg(5.0)
    state = ShipState(0.0, 0.0, 0.0, 0.0)
    steering = Steering(BASE_SHIP, state, psi_c)
    peak = 0.0
    for i in range(1, 121):
        steering.advance(5.0)
        t = 5.0 * i
        g = math.exp(-zeta * wn * t)
        expected = psi_c * (1 - g * (math.cos(wd * t) + zeta / math.sqrt(1 - zeta**2)
                                     * math.sin(wd * t)))
        assert state.heading == pytest.approx(expected, abs=1e-10)
        peak = max(peak, state.heading)
    overshoot = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert overshoot == pytest.approx(0.415, abs=1e-3)
    assert peak == pytest.approx(psi_c * (1 + overshoot), rel=1e-3)


# --- settling on the commanded course -------------------------------------------------------------
def _run_action(ship: ShipParams, change_deg: float, extra_steps: int):
    """Step an action from rest to completion, then ``extra_steps`` more SIM_DT steps holding the
    same command; yield (state, steering, completed_yet) after every sub-step."""
    state = ShipState(0.0, 0.0, 0.0, 0.0)
    steering = Steering(ship, state, deg(change_deg))
    h = config.SIM_DT / SUBSTEPS
    steps = completion_steps(ship, change_deg)
    for i in range((steps + extra_steps) * SUBSTEPS):
        steering.advance(h)
        yield state, steering, i + 1 >= steps * SUBSTEPS


@pytest.mark.parametrize("ship_name", SHIPS)
@pytest.mark.parametrize("change_deg", config.ACTIONS_DEG)
def test_every_action_settles_on_its_course(ship_name: str, change_deg: float) -> None:
    """§3.1 / §3.2.2: under Eq. 11 "the state of the own-ship keeps changing until x1 and x2 decay
    to nearly 0 deg": every Table 1 action completes (|e| < 1 deg and yaw rate < 0.05 deg/s at the
    end of a step), the heading never runs away (it stays between the start and twice the
    commanded change; the largest overshoot, 16.3 deg on the base ship's 25 deg turn, is recorded
    below), after completion it stays within 2 deg of the command, and holding the command for 40
    more steps (800 s) converges onto it."""
    change = deg(change_deg)
    lo, hi = min(0.0, 2 * change) - deg(1.0), max(0.0, 2 * change) + deg(1.0)
    state = steering = None
    for state, steering, done in _run_action(SHIPS[ship_name], change_deg, extra_steps=40):
        assert lo <= state.heading <= hi
        if done:
            assert abs(steering.error) < deg(2.0)
    assert abs(steering.error) < deg(0.2)
    assert abs(state.yaw_rate) < deg(0.002)


# After completion the base ship's +-15 and +-20 deg turns and the case-1 ship's +-20 deg turn
# swing out of the 1 deg band again (to 1.48, 1.18 and 1.72 deg): the 0.05 deg/s yaw-rate
# threshold stops on the rate, not on the envelope of the oscillation. A threshold of 0.02 deg/s
# would keep every action inside 1 deg (and §4.1's ordering) but lengthen actions; the choice
# stands (config.COMPLETION_YAW_RATE_DEG_S) and this test pins the size of the residual swing.
@pytest.mark.parametrize(
    ("ship_name", "change_deg"),
    [pytest.param(s, a, id=f"{s}-{a:g}") for s in SHIPS for a in TURNS_DEG],
)
def test_completed_action_stays_within_two_degrees(ship_name: str, change_deg: float) -> None:
    """§3.1: the action is complete when "x1 and x2 decay to nearly 0": once complete, holding the
    command keeps the remaining heading difference under 2 deg (at most 1.72 deg observed)."""
    for _, steering, done in _run_action(SHIPS[ship_name], change_deg, extra_steps=40):
        if done:
            assert abs(steering.error) < math.radians(2.0)


def test_base_ship_overshoot_of_the_25_deg_turn() -> None:
    """§3.1 says phi1 and phi2 "struck a good balance between convergence rate and avoiding
    overshoot". With k = 0.3 the base ship's 25 deg turn peaks at 41.3 deg (16.3 deg past the
    command) and swings back to 13.9 deg before settling; the case-1 ship peaks at 36.4 deg.
    Recorded here so a change of k shows up."""
    peaks = {}
    for name, ship in SHIPS.items():
        state = ShipState(0.0, 0.0, 0.0, 0.0)
        steering = Steering(ship, state, deg(25.0))
        headings = []
        for _ in range(200):
            steering.advance(5.0)
            headings.append(math.degrees(state.heading))
        peaks[name] = max(headings)
    assert peaks["base"] == pytest.approx(41.3, abs=0.1)
    assert peaks["case1"] == pytest.approx(36.4, abs=0.1)


# --- completion in simulation steps: §4.1's required consequence ----------------------------------
# Observed with k = 0.3, SIM_DT = 20 s, MIN_ACTION_DURATION = 60 s (steps to completion):
#   action  [deg]  -25  -20  -15   0   15   20   25
#   base ship       25   21   18   3   18   21   25
#   case-1 ship     17   10   13   3   13   10   17
#   heading-only criterion (|e| < 1 deg, no yaw-rate condition):
#   base ship       13    8   11   3   11    8   13
#   case-1 ship      8    9   13   3   13    9    8
OBSERVED_STEPS = {
    "base": {-25.0: 25, -20.0: 21, -15.0: 18, 0.0: 3, 15.0: 18, 20.0: 21, 25.0: 25},
    "case1": {-25.0: 17, -20.0: 10, -15.0: 13, 0.0: 3, 15.0: 13, 20.0: 10, 25.0: 17},
}


@pytest.mark.parametrize("change_deg", TURNS_DEG)
def test_case1_ship_completes_every_turn_in_fewer_steps(change_deg: float) -> None:
    """§4.1: "Since the own-ship becomes lighter, it has less delay and becomes capable of achieving
    the desired angle in fewer steps" (docs/guide/decisions.md#action-completion): for every turning
    action of Table 1, the case-1 ship (K = 0.05, T = 50) completes in fewer SIM_DT steps than the
    base ship (K = 0.1555, T = 73.77)."""
    assert completion_steps(CASE1_SHIP, change_deg) < completion_steps(BASE_SHIP, change_deg)


def test_keep_course_lasts_the_minimum_action_duration_on_both_ships() -> None:
    """§3.2.2 with our MIN_ACTION_DURATION = 60 s: on a steady ship keep course (a4, 0 deg) is
    complete at once, so it lasts the floor, 60 s / 20 s = 3 steps, on either ship."""
    floor = round(config.MIN_ACTION_DURATION / config.SIM_DT)
    assert floor == 3
    assert completion_steps(BASE_SHIP, 0.0) == completion_steps(CASE1_SHIP, 0.0) == floor


@pytest.mark.parametrize("ship_name", SHIPS)
def test_completion_steps_per_action_as_recorded(ship_name: str) -> None:
    """§3.2.2 / §4.1: the number of simulation steps each Table 1 action lasts from rest, as
    recorded in the table above (turns are symmetric: a port turn lasts as long as its mirror)."""
    steps = {a: completion_steps(SHIPS[ship_name], a) for a in config.ACTIONS_DEG}
    assert steps == OBSERVED_STEPS[ship_name]


@pytest.mark.parametrize("ship_name", SHIPS)
def test_env_step_lasts_as_many_steps_as_the_action(ship_name: str) -> None:
    """§3.2.2 (Fig. 2): one environment step is one whole action; from rest on an open chart its
    info["sim_steps"] equals the completion count above (the environment and this file count the
    same way)."""
    case = Case("open sea", "no target ships", own_ship=SHIPS[ship_name],
                own_start=(-15000.0, 0.0, 0.0), waypoint=(20000.0, 0.0))
    for index, change_deg in enumerate(config.ACTIONS_DEG):
        env = ShipEnv(case)
        env.reset(seed=0)
        *_, info = env.step(index)
        assert info["outcome"] is None
        assert info["sim_steps"] == OBSERVED_STEPS[ship_name][change_deg]
        env.close()


def test_heading_only_criterion_breaks_the_ordering() -> None:
    """§3.2.2 states completion as "the remaining angle difference is less than ... 1 degree";
    §3.1 adds that x1 (yaw rate) decays to nearly 0. With the heading-only test the base ship's
    turns end mid-swing (its 25 deg turn passes within 1 deg of the command on the way back from a
    41 deg overshoot), and the case-1 ship is then no longer faster for every action: it takes
    longer for +-15 deg (13 vs 11 steps) and +-20 deg (9 vs 8). That is why completion also
    requires the yaw rate to have decayed (docs/guide/decisions.md#action-completion)."""
    slower = {
        a for a in TURNS_DEG
        if completion_steps(CASE1_SHIP, a, heading_only) >= completion_steps(BASE_SHIP, a,
                                                                              heading_only)
    }
    assert slower  # at least one action breaks §4.1's ordering
    assert slower == {-20.0, -15.0, 15.0, 20.0}


# --- refusing invalid values ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("K", 0.0), ("K", -0.1555), ("T", 0.0), ("T", -73.77), ("rudder_gain", 0.0),
        ("rudder_gain", -0.3), ("K", math.nan), ("T", math.inf), ("rudder_gain", -math.inf),
        ("speed", math.nan), ("speed", -15.0),
    ],
)
def test_ship_params_refuse_non_finite_or_non_positive(field: str, value: float) -> None:
    """Eq. 6: K and T (and Eq. 11's k) must be finite and positive for the model to mean anything;
    the speed x5 (Eq. 10) finite and non-negative. The error names the field and the value."""
    with pytest.raises(ValueError, match=rf"\b{field}\b.*{re.escape(repr(value))}"):
        ShipParams(**{field: value})


def test_ship_params_accept_the_paper_values() -> None:
    """§3.1, §4.1: the base and case-1 ships are valid parameter sets, and a stopped ship is
    allowed (speed 0 is finite and non-negative)."""
    assert (BASE_SHIP.K, BASE_SHIP.T) == (0.1555, 73.77)
    assert (CASE1_SHIP.K, CASE1_SHIP.T) == (0.05, 50.0)
    assert ShipParams(speed=0.0).speed == 0.0


@pytest.mark.parametrize("field", ["x", "y", "heading", "yaw_rate", "commanded_heading"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_steering_refuses_non_finite_states(field: str, value: float) -> None:
    """Eq. 1-5: a state with a non-finite component (or a non-finite commanded heading) is refused
    when steering starts, with an error naming the component and the value."""
    state = {"x": 0.0, "y": 0.0, "heading": 0.0, "yaw_rate": 0.0}
    commanded = 0.0
    if field == "commanded_heading":
        commanded = value
    else:
        state[field] = value
    with pytest.raises(ValueError, match=rf"\b{field}\b.*{re.escape(repr(value))}"):
        Steering(BASE_SHIP, ShipState(**state), commanded)
