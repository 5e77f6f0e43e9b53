"""What a case means when simulated: scripted checks of Imazu's situations, or of any case.

For each case (``case_row``; ``situation_row`` for an Imazu situation), on the true simulator:

* **judged**: the encounter type the COLREG judge (``colregs.encounter_type``, through
  ``env.ShipEnv``) latches for each target ship when it first comes within R, the own ship keeping
  course (a ship that has not manoeuvred yet: the situation as it presents itself);
* **keep course**: the outcome of always keeping course (Table 1's a4);
* **meets every ship**: whether, keeping course, every target ship on its own would come inside
  the own ship's domain (straight lines, every second up to TIME_LIMIT);
* **escape**: the first of ``ESCAPES`` (scripted policies, rule-abiding ones first) that reaches
  the waypoint, and whether it follows the rules: no simulation step with a COLREG violation
  (Eq. 14's -5 for some target ship: giving way in the COLREG zone, the own ship did not turn
  right). A case none of whose rule-abiding escapes reaches the waypoint is one where reaching it
  (with these manoeuvres) requires breaking a rule;
* **every sequence fails**: where no escape is found, whether an exhaustive search over every
  sequence of actions proves that none reaches the waypoint (True), finds one (False) or stops at
  ``SEARCH_CAP`` actions undecided (None).

``python replication/imazu.py`` writes the table for all 22 situations (data/imazu.md) and
paper_tests/sim/test_imazu.py checks it against this module.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from shipcolav.sim import config, encounters, imazu, scripted
from shipcolav.sim.dynamics import straight_line
from shipcolav.sim.env import ACTIONS, ShipEnv
from shipcolav.sim.rollout import Episode
from shipcolav.sim.scenarios import Case, in_ship_domain

STARBOARD, PORT = len(ACTIONS) - 1, 0


def _preview(env: ShipEnv, action: int) -> tuple[str | None, bool, ShipEnv]:
    """(outcome, whether some simulation step violated a rule, the environment after it)."""
    clone = copy.deepcopy(env)
    trace = clone.trace_action(action)
    return clone.outcome, _violates(trace), clone


def _violates(trace: list[dict[str, Any]]) -> bool:
    """Whether some step of an action's trace carries a COLREG violation (Eq. 14's -5). A step's
    COLREG reward is a sum over target ships of +2, -5 or 0: with at most three ships, negative
    exactly when one of them was violated (-5 + 2 + 2 < 0)."""
    previous = 0.0
    for step in trace:
        if step["cum_colregs"] - previous < 0.0:
            return True
        previous = step["cum_colregs"]
    return False


@dataclass
class HoldThenLookahead:
    """Take ``first`` (an action index) for the first ``hold`` decisions, then at each decision
    the action that, previewed ``depth`` decisions ahead on the true simulator, ends nearest the
    waypoint without a collision; with ``rule_abiding``, also without a COLREG violation on the
    way, and the held turn only while it violates no rule. ``hold=1`` without ``rule_abiding`` is
    ``scripted.FirstTurnThenLookahead(first)``'s manoeuvre ("turn, then go to the waypoint")."""

    first: int
    hold: int = 1
    rule_abiding: bool = False
    depth: int = 2
    _held: int = 0

    def _admissible(self, outcome: str | None, violated: bool) -> bool:
        return outcome in (None, "goal") and not (self.rule_abiding and violated)

    def _score(self, env: ShipEnv, depth: int) -> float:
        best = -math.inf
        for a in range(len(ACTIONS)):
            outcome, violated, after = _preview(env, a)
            if not self._admissible(outcome, violated):
                continue
            if outcome == "goal":
                return 1e9 + depth  # reaching sooner scores higher
            score = (self._score(after, depth - 1) if depth > 1
                     else -after._distance_to_waypoint())
            best = max(best, score)
        return best

    def __call__(self, env: ShipEnv) -> int:
        if env.time == 0.0:
            self._held = 0
        if self._held < self.hold:
            self._held += 1
            if not self.rule_abiding or not _preview(env, self.first)[1]:
                return self.first
            self._held = self.hold  # the held turn would break a rule: look ahead instead
        scores = []
        for a in range(len(ACTIONS)):
            outcome, violated, after = _preview(env, a)
            if not self._admissible(outcome, violated):
                scores.append(-math.inf)
            elif outcome == "goal":
                scores.append(2e9)
            else:
                scores.append(self._score(after, self.depth - 1) if self.depth > 1
                              else -after._distance_to_waypoint())
        return max(range(len(ACTIONS)), key=lambda i: (scores[i], i == scripted.KEEP))


def _escapes() -> tuple[tuple[str, Callable[[], HoldThenLookahead]], ...]:
    turns = ((STARBOARD, "25 deg to starboard"), (scripted.KEEP, "keep course"),
             (PORT, "25 deg to port"))
    out = []
    for rule_abiding in (True, False):
        for hold in HOLDS:
            for first, words in turns:
                if first == scripted.KEEP and hold > 1:
                    continue
                label = (f"{'rule-abiding: ' if rule_abiding else ''}{words}"
                         f"{f' x{hold}' if hold > 1 else ''}, then look-ahead")
                out.append((label, lambda f=first, h=hold, r=rule_abiding:
                            HoldThenLookahead(f, h, r)))
    return tuple(out)


HOLDS = (1, 2, 3)
"""How many decisions the first action is held for."""

ESCAPES = _escapes()
"""The scripted manoeuvres tried, in order: rule-abiding ones first (a full turn to starboard,
keeping course, a full turn to port, held for 1-3 decisions, then the rule-abiding look-ahead),
then the same without the rules (``scripted.FirstTurnThenLookahead``'s look-ahead)."""


@dataclass(frozen=True)
class Played:
    """One scripted episode: outcome, decisions, whether a step violated a rule, the own ship's
    path [(x, y), ...] at the start and after every simulation step."""

    outcome: str
    decisions: int
    violated: bool
    path: tuple[tuple[float, float], ...]
    judged: tuple[str | None, ...]


def play(case: str | Case, policy: Callable[[ShipEnv], int]) -> Played:
    """Run ``policy`` (a function of the env) for one episode of ``case``, reset with seed 0,
    recording every simulation step (violations, path, the first encounter type judged for each
    target ship)."""
    env = ShipEnv(case)
    env.record_trace = True
    episode = Episode(env, lambda _obs: policy(env), seed=0)
    own = env.case.own_start
    path, violated = [(own[0], own[1])], False
    judged: list[str | None] = [None] * len(env.case.target_ships)
    for step in episode:
        trace = step.info["trace"]
        violated = violated or _violates(trace)  # the action's own sums, from 0
        for entry in trace:
            path.append((entry["x"], entry["y"]))
            for i, (encounter, _zone) in enumerate(entry["colregs"]):
                if judged[i] is None:
                    judged[i] = encounter
    env.close()
    return Played(episode.outcome, episode.decisions, violated, tuple(path), tuple(judged))


def meets_every_ship(case: Case) -> tuple[bool, ...]:
    """Per target ship: whether it alone would come inside the own ship's domain (§4.2.1) while
    both keep course and speed, checked every second up to TIME_LIMIT."""
    x, y, heading = case.own_start
    speed = case.own_ship.speed
    met = []
    for ts in case.target_ships:
        met.append(any(
            in_ship_domain(*straight_line(x, y, heading, speed, t), heading,
                           *straight_line(ts.x, ts.y, ts.course, ts.speed, t))
            for t in range(int(config.TIME_LIMIT) + 1)))
    return tuple(met)


def escape(case: str | Case) -> tuple[str | None, Played | None]:
    """The first of ``ESCAPES`` that reaches the waypoint in ``case`` following the rules, else
    the first that reaches it at all, and its episode; (None, None) when none does."""
    found: tuple[str | None, Played | None] = (None, None)
    for name, make in ESCAPES:
        played = play(case, make())
        if played.outcome == "goal":
            if not played.violated:
                return name, played
            if found[0] is None:
                found = (name, played)
    return found


SEARCH_CAP = 3000
"""Actions simulated at most by ``every_sequence_fails`` before it answers None (undecided)."""


def every_sequence_fails(case: str | Case, cap: int = SEARCH_CAP) -> bool | None:
    """Whether no sequence of Table 1's actions reaches the waypoint: True when every branch of
    the exhaustive search (every action at every decision, breadth first) ends in a collision, off
    the chart or at the time limit; False when one reaches the waypoint; None when ``cap``
    actions were simulated without deciding."""
    env = ShipEnv(case)
    env.reset(seed=0)
    frontier, simulated = [env], 0
    while frontier:
        alive = []
        for state in frontier:
            for action in range(len(ACTIONS)):
                if simulated >= cap:
                    return None
                after = copy.deepcopy(state)
                after._advance(action)
                simulated += 1
                if after.outcome == "goal":
                    return False
                if after.outcome is None:
                    alive.append(after)
        frontier = alive
    return True


def case_row(case: str | Case) -> tuple[dict[str, Any], Played | None]:
    """The scripted checks of any case (see the module doc): its row, keyed as ``situation_row``'s
    from ``judged`` on, and the escape's episode (None where no escape is found)."""
    case = encounters.resolve(case)
    keep = play(case, scripted.keep_course)
    escaped_by, escaped = escape(case)
    row = {
        "judged": list(keep.judged),
        "keep_course": keep.outcome,
        "meets_every_ship": all(meets_every_ship(case)),
        "escape": escaped_by,
        "escape_follows_rules": None if escaped is None else not escaped.violated,
        "escape_decisions": None if escaped is None else escaped.decisions,
        "every_sequence_fails": False if escaped is not None else every_sequence_fails(case),
    }
    return row, escaped


def situation_row(name: str) -> dict[str, Any]:
    """One row of the Imazu table for the built-in case ``name`` (see the module doc)."""
    case = encounters.builtin_case(name)
    checked, _ = case_row(case)
    intended = [e.value for e in imazu.INTENDED[name]]
    return {"case": name, "courses": [ts.course_deg for ts in case.target_ships],
            "intended": intended, "judged": checked["judged"],
            "types_agree": intended == checked["judged"],
            **{key: value for key, value in checked.items() if key != "judged"}}
