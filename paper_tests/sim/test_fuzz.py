"""Property tests (hypothesis): whatever the agent does, the environment stays well defined, and
whatever the state, the steering law of Eq. 11 stays finite and stable.

Environment, for any action sequence in any case: reward, reward terms and the positions in
``info`` are finite; every observation lies in the observation space; the reward is the sum of
Eq. 12's terms; time never passes TIME_LIMIT and every episode ends by it (at most
TIME_LIMIT / MIN_ACTION_DURATION decisions), with exactly one of terminated / truncated.

Dynamics, for random finite states, commands, step lengths and ship parameters: ``Steering.advance``
keeps every state variable finite, and the heading error stays inside the bound the closed loop's
energy gives. With e the heading still to turn and r the yaw rate, Eq. 6 and 11 read
``T r' = -r + K u(e)``, ``e' = -r``, so ``V = T r^2 / 2 + K U(e)`` (U the integral of Eq. 11's u
from 0 to e) has ``V' = -r^2 <= 0``: V never grows, and since U(e) >= k e^2 / 2, |e| never exceeds
sqrt(2 V(0) / (K k)).

The default runs use few examples (fast); the ``slow`` variants many more.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from shipcolav.sim import config
from shipcolav.sim.cases import CASE_NAMES
from shipcolav.sim.dynamics import PHI1, PHI2, ShipParams, ShipState, Steering
from shipcolav.sim.env import ACTIONS, ShipEnv
from shipcolav.sim.reward import TERMS

MAX_DECISIONS = int(config.TIME_LIMIT / config.MIN_ACTION_DURATION)
FAST = settings(max_examples=50, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow])
THOROUGH = settings(max_examples=2000, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow])

_ENVS: dict[str, ShipEnv] = {}


def _env(case: str) -> ShipEnv:
    """One environment per case for the whole module (reset before every episode)."""
    if case not in _ENVS:
        _ENVS[case] = ShipEnv(case)
    return _ENVS[case]


def _finite(values) -> bool:
    return bool(np.all(np.isfinite(np.asarray(values, dtype=float))))


# Any actions, or only the small turns and keeping course (2, 3, 4), which stay on the chart
# long enough to reach the waypoint or the time limit more often.
episodes = st.tuples(
    st.sampled_from(CASE_NAMES),
    st.one_of(
        st.lists(st.integers(0, len(ACTIONS) - 1), min_size=1, max_size=MAX_DECISIONS + 5),
        st.lists(st.integers(2, 4), min_size=1, max_size=MAX_DECISIONS + 5),
    ),
)


def check_episode(case: str, actions: list[int]) -> None:
    """Play ``actions`` (repeated from the start if the episode outlasts them) to the end."""
    env = _env(case)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    terminated = truncated = False
    decisions = 0
    while not (terminated or truncated):
        assert decisions < MAX_DECISIONS, f"{case}: no end after {decisions} decisions"
        obs, reward, terminated, truncated, info = env.step(actions[decisions % len(actions)])
        decisions += 1
        assert env.observation_space.contains(obs)
        terms = info["reward_terms"]
        assert set(terms) == set(TERMS)
        assert _finite([reward, *terms.values()]), (reward, terms)
        assert math.isclose(reward, sum(terms.values()), rel_tol=1e-12, abs_tol=1e-9)
        assert _finite(info["own_ship"]) and _finite(info["target_ships"]), info
        assert 0.0 < info["time"] <= config.TIME_LIMIT
        assert info["sim_steps"] >= 1
    assert terminated != truncated
    assert (info["outcome"] == "timeout") == truncated
    assert info["outcome"] in ("goal", "collision", "off_chart", "timeout")
    event(f"{info['outcome']}")  # --hypothesis-show-statistics: which ends were reached


@FAST
@given(episodes)
def test_any_action_sequence_gives_a_well_defined_episode(episode):
    check_episode(*episode)


@pytest.mark.slow
@THOROUGH
@given(episodes)
def test_any_action_sequence_gives_a_well_defined_episode_thorough(episode):
    check_episode(*episode)


# --- Dynamics -------------------------------------------------------------------------------------

finite = {"allow_nan": False, "allow_infinity": False}
ships = st.one_of(
    st.sampled_from([ShipParams(config.K_BASE, config.T_BASE),
                     ShipParams(config.K_CASE1, config.T_CASE1)]),
    st.builds(ShipParams, K=st.floats(0.01, 1.0), T=st.floats(5.0, 300.0),
              speed=st.floats(0.0, 25.0), rudder_gain=st.floats(0.05, 3.0)),
)
steering_cases = st.tuples(
    ships,
    st.floats(-1e5, 1e5, **finite), st.floats(-1e5, 1e5, **finite),  # x, y [m]
    st.floats(-50.0, 50.0, **finite),  # heading [rad], any number of turns
    st.floats(-0.2, 0.2, **finite),  # yaw rate [rad/s], ~11 deg/s either way
    st.floats(-math.pi, math.pi, **finite),  # commanded - heading [rad]
    st.lists(st.floats(1e-3, 400.0, **finite), min_size=1, max_size=8),  # advance steps [s]
)


def energy(ship: ShipParams, yaw_rate: float, error: float) -> float:
    """V = T r^2 / 2 + K U(e), U(e) = integral of Eq. 11's u from 0 to |e| (u odd)."""
    k, x = ship.rudder_gain, abs(error)
    potential = k * x * x / 2
    if x > PHI1:
        potential += k * PHI2 * (x - PHI1)
    return ship.T * yaw_rate ** 2 / 2 + ship.K * potential


def check_steering(ship, x, y, heading, yaw_rate, change, steps) -> None:
    state = ShipState(x, y, heading, yaw_rate)
    steering = Steering(ship, state, heading + change)
    v0 = energy(ship, yaw_rate, steering.error)
    bound = math.sqrt(2 * v0 / (ship.K * ship.rudder_gain))
    tolerance = 1e-9 * (1 + v0)
    for h in steps:
        steering.advance(h)
        assert _finite([state.x, state.y, state.heading, state.yaw_rate]), state
        assert energy(ship, state.yaw_rate, steering.error) <= v0 + tolerance
        assert abs(steering.error) <= bound * (1 + 1e-9) + 1e-12, (steering.error, bound)
    # Speed is constant (Eq. 10): the distance run never exceeds speed x time.
    travelled = math.hypot(state.x - x, state.y - y)
    assert travelled <= ship.speed * sum(steps) * (1 + 1e-9) + 1e-6


@FAST
@given(steering_cases)
def test_steering_stays_finite_and_its_heading_error_bounded(case):
    check_steering(*case)


@pytest.mark.slow
@THOROUGH
@given(steering_cases)
def test_steering_stays_finite_and_its_heading_error_bounded_thorough(case):
    check_steering(*case)
