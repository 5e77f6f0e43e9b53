"""The Gymnasium environment: one step is one decision of the own ship (§3.2.2, Fig. 2).

**Action space** ``Discrete(7)``: Table 1's heading changes -25, -20, -15, 0, 15, 20, 25 deg from
the current heading (index 3 keeps course, higher indices turn to starboard).

**Observation** ``Box(0, 255, (84, 84, 3), uint8)``: the gameplay window of Fig. 5 drawn with
Pygame, own ship at the centre heading up (see ``shipcolav.sim.render``). It is drawn only at
decision points: the frames between the start and the completion of an action are never rendered.

**Step.** The commanded heading is the current heading plus the action's change. The simulation
then runs in SIM_DT steps until the action completes (|e| < 1 deg, yaw rate < 0.05 deg/s and at
least MIN_ACTION_DURATION elapsed) or the episode ends. The returned reward r_a is the sum over
those steps of Eq. 12's five terms (``shipcolav.sim.reward``); ``info["reward_terms"]`` holds each
term's sum, and they add up to r_a.

**Episode end.** terminated: the waypoint is within GOAL_RADIUS ("goal", +1000), a target ship is
inside the own ship's minimal domain ("collision", -1000), or the own ship leaves the chart
("off_chart", no terminal reward). truncated: TIME_LIMIT of simulated time ("timeout"). Goal and
collision are checked every SIM_DT / SUBSTEPS of simulated time (each sub-step); collision wins a
tie.

**Start state.** Fixed by the case: a built-in case's name (the paper's five of
``shipcolav.sim.scenarios``, Imazu's of ``shipcolav.sim.imazu``), a description
(``encounters.CaseSpec``, checked before it gets here) or a ``scenarios.Case``: the environment is
deterministic, so ``reset(seed=...)`` reproduces the episode exactly; all exploration noise belongs
to the agent.

**Settings** (keyword arguments, as Gymnasium's own environments take their variants; a reading
of ``shipcolav.readings`` hands over its ``simulator`` settings, ``Reading.env_kwargs``):
``head_on`` is how a head-on encounter is judged: ``"sectors"`` (the reference: Fig. 1's sectors,
``colregs.encounter_type``) or ``"route"`` (a target ship on a course reciprocal to the own ship's
route, within ``head_on_half_sector_deg``, is head-on against the route, ``colregs.reciprocal``).

**info**: ``sim_steps``, ``outcome`` (None while running), ``reward_terms``, ``time`` [s],
``own_ship`` [x, y, heading], ``target_ships`` [[x, y, course], ...], ``colregs`` (per target ship
the latched encounter and the zone at the end of the action); with ``record_trace`` set, also
``trace``: the action's simulation steps as ``trace_action`` returns them (for a viewer).
"""

from __future__ import annotations

import copy
import math
from typing import Any

import gymnasium as gym
import numpy as np

from shipcolav.sim import config, encounters
from shipcolav.sim.colregs import (
    Encounter,
    Zone,
    colreg_zone,
    encounter_type,
    head_on_against_route,
    range_opening,
    reciprocal,
)
from shipcolav.sim.dynamics import SUBSTEPS, ShipState, Steering, straight_line
from shipcolav.sim.reward import (
    TERMS,
    collision_reward,
    colregs_reward,
    deviation,
    deviation_reward,
    distance_reward,
    goal_reward,
)
from shipcolav.sim.scenarios import Case, in_ship_domain

ACTIONS = tuple(math.radians(a) for a in config.ACTIONS_DEG)


class ShipEnv(gym.Env):
    """Own ship steering to a waypoint past target ships, seen as pixels (see module doc)."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 4}
    record_trace = False
    """Set True to get each action's simulation steps in ``info["trace"]`` (off when training)."""

    def __init__(self, case: str | Case | encounters.CaseSpec = "base",
                 render_mode: str | None = None, *, head_on: str = "sectors",
                 head_on_half_sector_deg: float | None = None) -> None:
        self.case = encounters.resolve(case)  # a built-in name, a CaseSpec or a Case
        if head_on not in ("sectors", "route"):
            raise ValueError(f"unknown head_on {head_on!r}; choose sectors or route")
        if (head_on == "route") != (head_on_half_sector_deg is not None):
            raise ValueError("head_on_half_sector_deg goes with head_on='route' (and only there), "
                             f"got head_on={head_on!r}, "
                             f"head_on_half_sector_deg={head_on_half_sector_deg!r}")
        self.head_on = head_on
        self._route_head_on: frozenset[int] = frozenset()
        if head_on == "route":
            if not 0 < head_on_half_sector_deg < 90:
                raise ValueError("head_on_half_sector_deg must lie in (0, 90), got "
                                 f"{head_on_half_sector_deg!r}")
            self._head_on_half_sector = math.radians(head_on_half_sector_deg)
            self._route_head_on = self.head_on_ships(self.case, self._head_on_half_sector)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"unknown render_mode {render_mode!r}; choose human or rgb_array")
        self.render_mode = render_mode
        self.observation_space = gym.spaces.Box(
            0, 255, (config.OBS_SIZE, config.OBS_SIZE, 3), np.uint8
        )
        self.action_space = gym.spaces.Discrete(len(ACTIONS))
        self._obs_renderer: Any = None
        self._window_renderer: Any = None
        self._screen: Any = None
        self.own = ShipState(*self.case.own_start)
        self.time = 0.0
        self.targets: list[tuple[float, float, float]] = []
        self.outcome: str | None = None
        self._latched: list[Encounter | None] = []

    # -- state -------------------------------------------------------------------------------------
    def _target_positions(self, t: float) -> list[tuple[float, float, float]]:
        return [(*straight_line(ts.x, ts.y, ts.course, ts.speed, t), ts.course)
                for ts in self.case.target_ships]

    def _distance_to_waypoint(self) -> float:
        wx, wy = self.case.waypoint
        return math.hypot(wx - self.own.x, wy - self.own.y)

    def _event(self) -> str | None:
        o = self.own
        for tx, ty, _ in self.targets:
            if in_ship_domain(o.x, o.y, o.heading, tx, ty):
                return "collision"
        if self._distance_to_waypoint() <= config.GOAL_RADIUS:
            return "goal"
        if max(abs(o.x), abs(o.y)) > config.CHART_HALF_SIZE:
            return "off_chart"
        return None

    def _encounter(self, i: int, pose: tuple[float, float, float],
                   target: tuple[float, float, float], zone: Zone) -> Encounter:
        """Target ship i's encounter: judged when it first comes within R, kept while it stays
        there, CLEAR once the range opens (see ``shipcolav.sim.colregs``)."""
        if zone is Zone.SAFE:  # beyond R no rule applies (Eq. 13): nothing to judge yet
            self._latched[i] = None
            return Encounter.CLEAR
        if self._latched[i] is None:
            self._latched[i] = self._judge(i, pose, target)
        ts = self.case.target_ships[i]
        if range_opening(pose, self.case.own_ship.speed, target, ts.speed):
            return Encounter.CLEAR
        return self._latched[i]

    @staticmethod
    def head_on_ships(case: Case, half_sector: float) -> frozenset[int]:
        """Indices of ``case``'s head-on ships under the ``head-on`` reading: target ships whose
        course is reciprocal, within ``half_sector`` [rad], to the own ship's starting course to
        the waypoint (a static property of the scenario: case 2's target ship 2 only)."""
        x, y, _ = case.own_start
        course = math.atan2(case.waypoint[1] - y, case.waypoint[0] - x)
        return frozenset(i for i, ts in enumerate(case.target_ships)
                         if reciprocal(math.radians(ts.course_deg), course, half_sector))

    def _judge(self, i: int, pose: tuple[float, float, float],
               target: tuple[float, float, float]) -> Encounter:
        """Target ship i's encounter as it enters R: the reference's sectors
        (``colregs.encounter_type``), except for a head-on ship under the ``head-on`` reading."""
        if i in self._route_head_on and head_on_against_route(
                pose, target, self.case.waypoint, self._head_on_half_sector):
            return Encounter.HEAD_ON
        return encounter_type(pose, target)

    def _info(self, sim_steps: int, terms: dict[str, float]) -> dict[str, Any]:
        own = (self.own.x, self.own.y, self.own.heading)
        return {
            "sim_steps": sim_steps,
            "outcome": self.outcome,
            "reward_terms": terms,
            "time": self.time,
            "own_ship": list(own),
            "target_ships": [list(t) for t in self.targets],
            "colregs": [
                (None if e is None else e.value, colreg_zone(math.dist(own[:2], t[:2])).value)
                for e, t in zip(self._latched, self.targets, strict=True)
            ],
        }

    # -- Gymnasium API -----------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self.own = ShipState(*self.case.own_start)
        self.time = 0.0
        self.targets = self._target_positions(0.0)
        self.outcome = None
        self._latched = [None] * len(self.targets)
        return self._observation(), self._info(0, dict.fromkeys(TERMS, 0.0))

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        trace: list[dict[str, Any]] | None = [] if self.record_trace else None
        terms, sim_steps, truncated = self._advance(self._checked_action(action), trace)
        reward = sum(terms.values())
        terminated = self.outcome is not None and not truncated
        if self.render_mode == "human":
            self.render()
        info = self._info(sim_steps, terms)
        if trace is not None:
            info["trace"] = trace
        return self._observation(), reward, terminated, truncated, info

    def _checked_action(self, action: Any) -> int:
        if self.outcome is not None:
            raise RuntimeError("step() called after the episode ended; call reset() first")
        try:
            index = int(action)
        except (TypeError, ValueError):
            raise ValueError(f"action must be an integer 0-6, got {action!r}") from None
        if index != action or not 0 <= index < len(ACTIONS):
            raise ValueError(f"action must be an integer 0-6, got {action!r}")
        return index

    def _advance(
        self, index: int, trace: list[dict[str, Any]] | None = None
    ) -> tuple[dict[str, float], int, bool]:
        """Run action ``index`` to completion or episode end; no rendering (Fig. 2: the frames
        between the start and completion of an action are never given to the network). With
        ``trace`` a list, one dict per simulation step is appended to it (Fig. 2's data)."""
        change = ACTIONS[index]
        own = self.own
        own.heading %= 2 * math.pi
        steering = Steering(self.case.own_ship, own, own.heading + change)
        wx, wy = self.case.waypoint
        h = config.SIM_DT / SUBSTEPS
        terms = dict.fromkeys(TERMS, 0.0)
        sim_steps, elapsed, truncated = 0, 0.0, False
        while True:  # one iteration = one simulation step of Eq. 12
            prev_dist = self._distance_to_waypoint()
            event = None
            for _ in range(SUBSTEPS):
                steering.advance(h)
                self.time += h
                elapsed += h
                self.targets = self._target_positions(self.time)
                event = self._event()
                if event is not None:
                    break
            sim_steps += 1
            pose = (own.x, own.y, own.heading)
            terms["goal"] += goal_reward(event == "goal")
            terms["col"] += collision_reward(event == "collision")
            for i, t in enumerate(self.targets):
                zone = colreg_zone(math.dist(pose[:2], t[:2]))
                terms["colregs"] += colregs_reward(self._encounter(i, pose, t, zone), zone, change)
            terms["dist"] += distance_reward(prev_dist, self._distance_to_waypoint())
            terms["dev"] += deviation_reward(deviation(*pose, wx, wy))
            if trace is not None:
                total = sum(terms.values())
                trace.append({"time": self.time, "heading": own.heading, "yaw_rate": own.yaw_rate,
                              "reward": total - (trace[-1]["cum_total"] if trace else 0.0),
                              "cum_total": total, **{f"cum_{k}": v for k, v in terms.items()},
                              "x": own.x, "y": own.y,
                              "target_ships": [list(t) for t in self.targets],
                              "colregs": self._info(sim_steps, terms)["colregs"]})
            if event is not None:
                self.outcome = event
                break
            if self.time >= config.TIME_LIMIT - 1e-9:
                self.outcome, truncated = "timeout", True
                break
            if elapsed >= config.MIN_ACTION_DURATION and steering.completed():
                break
        return terms, sim_steps, truncated

    def trace_action(self, action: int) -> list[dict[str, Any]]:
        """Take ``action`` like ``step`` and return its simulation steps (Fig. 2): per step the
        time [s], heading [rad], yaw rate [rad/s], that step's reward, the running sum of each
        of Eq. 12's terms (``cum_goal`` ... ``cum_dev``) and of their total (``cum_total``),
        the own ship's position ``x``, ``y`` [m] and, as ``info`` has them, ``target_ships``
        and ``colregs``. Advances this environment."""
        trace: list[dict[str, Any]] = []
        self._advance(self._checked_action(action), trace)
        return trace

    def preview(self, action: int) -> tuple[float, str | None, ShipEnv]:
        """What ``action`` would do, without changing this environment: (r_a, outcome, the
        environment after it). Used by the scripted policies' look-ahead; nothing is drawn. The
        look-ahead runs on a copy (``__deepcopy__``) that shares no state with this one."""
        clone = copy.deepcopy(self)
        terms, _, _ = clone._advance(int(action))
        return sum(terms.values()), clone.outcome, clone

    # -- snapshots ---------------------------------------------------------------------------------
    _fixed_attributes = frozenset({
        "case", "head_on", "render_mode", "observation_space", "action_space",
        "_route_head_on", "_head_on_half_sector",
    })
    """Attributes set at construction that the environment never changes in place (nor draws
    from: the spaces' own ``sample`` generators are the caller's): a snapshot shares them. Every
    other attribute (the episode's state, the Gymnasium generator, any attribute added later) is
    copied, so forgetting to list a new attribute costs time, never a shared state."""

    _renderer_attributes = ("_obs_renderer", "_window_renderer", "_screen")
    """What the frames are drawn with (pygame surfaces, the window): resources, not state. A
    snapshot leaves them out; a copy draws with its own, made when first needed."""

    def snapshot(self) -> dict[str, Any]:
        """This environment's whole state (every attribute but the renderers), copied: stepping
        the environment afterwards leaves the snapshot as it was; ``restore`` puts it back."""
        return self._copied({k: v for k, v in vars(self).items()
                             if k not in self._renderer_attributes})

    def restore(self, state: dict[str, Any]) -> None:
        """Return to ``state``, a ``snapshot`` of this environment; the snapshot is copied again,
        so it can be restored more than once. The renderers stay (the next frame is drawn anew)."""
        vars(self).update(self._copied(state))

    def _copied(self, state: dict[str, Any]) -> dict[str, Any]:
        memo: dict[int, Any] = {id(v): v for k, v in state.items() if k in self._fixed_attributes}
        return copy.deepcopy(state, memo)

    def __deepcopy__(self, memo: dict[int, Any]) -> ShipEnv:
        """A copy in this environment's state that shares none of it (``snapshot``), with no
        renderer of its own yet; ``copy.copy`` gives the same, never a shallow copy."""
        clone = type(self).__new__(type(self))
        memo[id(self)] = clone
        vars(clone).update(dict.fromkeys(self._renderer_attributes), **self.snapshot())
        return clone

    def __copy__(self) -> ShipEnv:
        return self.__deepcopy__({})

    # -- rendering (§4.2, Fig. 5) ------------------------------------------------------------------
    def _draw(self, renderer: Any) -> np.ndarray:
        return renderer.draw((self.own.x, self.own.y, self.own.heading), self.targets,
                             self.case.waypoint)

    def _observation(self) -> np.ndarray:
        if self._obs_renderer is None:
            from shipcolav.sim.render import Renderer

            self._obs_renderer = Renderer(config.OBS_SIZE)
        return self._draw(self._obs_renderer)

    def render(self) -> np.ndarray | None:
        """The full-size gameplay window: an RGB array, or shown on screen in "human" mode."""
        if self.render_mode is None:
            return None
        if self._window_renderer is None:
            from shipcolav.sim.render import Renderer

            self._window_renderer = Renderer(config.WINDOW_SIZE)
        frame = self._draw(self._window_renderer)
        if self.render_mode == "rgb_array":
            return frame
        import pygame

        if self._screen is None:
            pygame.display.init()
            self._screen = pygame.display.set_mode(frame.shape[1::-1])
        pygame.surfarray.blit_array(self._screen, frame.transpose(1, 0, 2))
        pygame.event.pump()
        pygame.display.flip()
        return None

    def close(self) -> None:
        for r in (self._obs_renderer, self._window_renderer):
            if r is not None:
                r.close()
        if self._screen is not None:
            import pygame

            pygame.display.quit()
            self._screen = None
