"""Cases as data: a target case written as a TOML file or built in Python, checked before any
simulation, and the registry of every built-in case (the paper's five and Imazu's 22).

A case (``CaseSpec``) is the own ship's dynamics within the paper's model (Nomoto K and T, Eq. 6,
and the constant speed of Eq. 10), its start and waypoint, and each target ship's start, course
and speed (target ships keep course and speed, §4.1). ``CaseSpec.build()`` gives the simulator's
``scenarios.Case``; ``CaseSpec.from_case`` gives the description of a built-in case, so the
paper's cases are expressed in this form and round-trip exactly. In a TOML file
(docs/guide/cases.md)::

    name = "port-crossing"
    description = "one target ship crossing from port: stand on"

    [own_ship]
    K = 0.1555            # 1/s
    T = 73.77             # s
    speed = 15.0          # m/s
    start = [-11112.0, 0.0]   # x north, y east [m]
    heading_deg = 0.0
    waypoint = [11112.0, 0.0]

    [[target_ships]]
    name = "target ship 1"
    x = -11112.0
    y = 0.0
    course_deg = 90.0
    speed = 15.0

Every problem raises a ``CaseError`` (a ValueError) of one line naming the bad key or value.
This module reads no file: a case file is read by ``shipcolav.cases.case_files`` (``load_toml``,
``case_argument``), outside the simulator, which receives the validated description, never a
path. ``resolve`` is what ``ShipEnv(case=...)`` calls.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from shipcolav.sim import config, imazu, scenarios
from shipcolav.sim.dynamics import ShipParams
from shipcolav.sim.scenarios import Case, TargetShip, in_ship_domain

MAX_TARGET_SHIPS = 6
"""Our choice. The observation (``render.Renderer.draw``) and the environment draw and judge any
number of target ships; the limit is the viewer's: ``python -m shipcolav watch`` lists each target
ship in two lines of its 600 px panel, and six fit beside a three-line description
(paper_tests/cases/test_case_files.py draws them). Imazu's situations have at most three."""

K_RANGE = (0.02, 0.5)
"""1/s, our choice: the paper's two ships (K 0.05 and 0.1555, §3.1, §4.1) widened about threefold
either way. Inside K_RANGE x T_RANGE every action of Table 1 completes within TIME_LIMIT / 3
(checked at the corners by paper_tests/cases/test_case_files.py), so an episode has room to
decide."""

T_RANGE = (10.0, 200.0)
"""s, our choice: the paper's T of 50 and 73.77 s widened the same way (see ``K_RANGE``)."""

MAX_SPEED = 30.0
"""m/s, our choice: two ships closing at 60 m/s move 300 m between collision checks (SIM_DT /
SUBSTEPS = 5 s), less than the domain's 480 m half-width, so no collision is stepped over."""

NAME_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")
"""A case's name: it names the run directory (``runs/{case}/...``), so letters, digits, - and _."""

TOP_KEYS = {"name": True, "description": False, "label": False, "title": False,
            "own_ship": True, "target_ships": False}
OWN_KEYS = {"K": True, "T": True, "speed": True, "start": True, "heading_deg": True,
            "waypoint": True}
TARGET_KEYS = {"name": True, "x": True, "y": True, "course_deg": True, "speed": True}
"""The keys of a case file, each with whether it is required."""


class CaseError(ValueError):
    """A case description that cannot be simulated: one line naming the bad key or value."""


def _number(path: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CaseError(f"{path}: expected a number, got {value!r} ({type(value).__name__})")
    if not math.isfinite(value):
        raise CaseError(f"{path}: must be finite, got {value!r}")
    return float(value)


def _point(path: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise CaseError(f"{path}: expected [x, y] in metres (x north, y east), got {value!r}")
    return _number(f"{path}[0]", value[0]), _number(f"{path}[1]", value[1])


def _text(path: str, value: Any) -> str:
    if not isinstance(value, str):
        raise CaseError(f"{path}: expected a string, got {value!r} ({type(value).__name__})")
    return value


def _speed(path: str, value: Any) -> float:
    speed = _number(path, value)
    if not 0.0 < speed <= MAX_SPEED:
        raise CaseError(f"{path}: must be positive and at most {MAX_SPEED:g} m/s, got {value!r}")
    return speed


def _on_chart(path: str, point: tuple[float, float], what: str) -> None:
    if max(abs(point[0]), abs(point[1])) > config.CHART_HALF_SIZE:
        raise CaseError(f"{path}: {what} ({point[0]:g}, {point[1]:g}) m lies off the chart "
                        f"(|x| and |y| at most {config.CHART_HALF_SIZE:g} m)")


@dataclass(frozen=True)
class OwnShipSpec:
    """The own ship: Nomoto K [1/s] and T [s] (Eq. 6), speed [m/s], start (x, y) [m], heading at
    the start [deg, clockwise from north], waypoint (x, y) [m]."""

    K: float
    T: float
    speed: float
    start: tuple[float, float]
    heading_deg: float
    waypoint: tuple[float, float]


@dataclass(frozen=True)
class TargetShipSpec:
    """A target ship that keeps course and speed: start (x north, y east) [m], course [deg],
    speed [m/s]."""

    name: str
    x: float
    y: float
    course_deg: float
    speed: float


@dataclass(frozen=True)
class CaseSpec:
    """A case as data, checked on construction (``CaseError``, one line): see the module doc.

    ``name`` names its runs' directory; ``description``, ``label`` and ``title`` document it
    (as ``scenarios.Case``'s do)."""

    name: str
    own_ship: OwnShipSpec
    target_ships: tuple[TargetShipSpec, ...] = field(default_factory=tuple)
    description: str = ""
    label: str = ""
    title: str = ""

    def __post_init__(self) -> None:
        name = _text("name", self.name)
        if not NAME_PATTERN.fullmatch(name):
            raise CaseError(f"name: {name!r} cannot name a run directory (use letters, digits, "
                            "- and _, starting with a letter or digit, at most 64)")
        for key in ("description", "label", "title"):
            _text(key, getattr(self, key))
        own = self.own_ship
        if not isinstance(own, OwnShipSpec):
            raise CaseError(f"own_ship: expected a table, got {own!r}")
        checked = OwnShipSpec(
            K=_number("own_ship.K", own.K), T=_number("own_ship.T", own.T),
            speed=_speed("own_ship.speed", own.speed),
            start=_point("own_ship.start", own.start),
            heading_deg=_number("own_ship.heading_deg", own.heading_deg),
            waypoint=_point("own_ship.waypoint", own.waypoint))
        for key, (low, high), unit in (("K", K_RANGE, "1/s"), ("T", T_RANGE, "s")):
            value = getattr(checked, key)
            if not low <= value <= high:
                raise CaseError(f"own_ship.{key}: {value:g} {unit} lies outside the model's "
                                f"range [{low:g}, {high:g}] {unit} (encounters.{key}_RANGE)")
        _on_chart("own_ship.start", checked.start, "the own ship's start")
        _on_chart("own_ship.waypoint", checked.waypoint, "the waypoint")
        if math.dist(checked.start, checked.waypoint) <= config.GOAL_RADIUS:
            raise CaseError(f"own_ship.waypoint: within GOAL_RADIUS ({config.GOAL_RADIUS:g} m) "
                            "of the start, the episode would end at once")
        object.__setattr__(self, "own_ship", checked)
        object.__setattr__(self, "target_ships", self._checked_targets(checked))

    def _checked_targets(self, own: OwnShipSpec) -> tuple[TargetShipSpec, ...]:
        targets = self.target_ships
        if not isinstance(targets, (list, tuple)):
            raise CaseError(f"target_ships: expected an array of tables, got {targets!r}")
        if len(targets) > MAX_TARGET_SHIPS:
            raise CaseError(f"target_ships: {len(targets)} target ships, more than the "
                            f"{MAX_TARGET_SHIPS} the viewer can list (encounters.MAX_TARGET_SHIPS)")
        checked, names = [], set()
        heading = math.radians(own.heading_deg)
        for i, ts in enumerate(targets):
            path = f"target_ships[{i}]"
            if not isinstance(ts, TargetShipSpec):
                raise CaseError(f"{path}: expected a table, got {ts!r}")
            name = _text(f"{path}.name", ts.name)
            if name in names:
                raise CaseError(f"{path}.name: {name!r} names two target ships")
            names.add(name)
            ship = TargetShipSpec(name, _number(f"{path}.x", ts.x), _number(f"{path}.y", ts.y),
                                  _number(f"{path}.course_deg", ts.course_deg),
                                  _speed(f"{path}.speed", ts.speed))
            _on_chart(path, (ship.x, ship.y), f"target ship {name!r}'s start")
            if in_ship_domain(*own.start, heading, ship.x, ship.y) or in_ship_domain(
                    ship.x, ship.y, math.radians(ship.course_deg), *own.start):
                raise CaseError(f"{path}: target ship {name!r} starts at ({ship.x:g}, {ship.y:g}) "
                                "m, inside the collision radius (ship domain, §4.2.1) of the own "
                                "ship's start")
            checked.append(ship)
        return tuple(checked)

    # -- conversions ---------------------------------------------------------------------------
    def build(self) -> Case:
        """The simulator's scenario (``scenarios.Case``) this description stands for."""
        own = self.own_ship
        return Case(
            self.name, self.description, own_ship=ShipParams(own.K, own.T, own.speed),
            own_start=(*own.start, math.radians(own.heading_deg)), waypoint=own.waypoint,
            target_ships=tuple(TargetShip(ts.name, ts.x, ts.y, ts.course_deg, ts.speed)
                               for ts in self.target_ships),
            label=self.label, title=self.title)

    @classmethod
    def from_case(cls, case: Case) -> CaseSpec:
        """The description of a scenario (a built-in case): ``from_case(c).build() == c``."""
        if case.own_ship.rudder_gain != config.RUDDER_GAIN:
            raise CaseError(f"case {case.name!r}: rudder gain {case.own_ship.rudder_gain!r} is "
                            f"not the model's {config.RUDDER_GAIN!r}; a description cannot hold it")
        x, y, heading = case.own_start
        own = OwnShipSpec(case.own_ship.K, case.own_ship.T, case.own_ship.speed, (x, y),
                          math.degrees(heading), case.waypoint)
        targets = tuple(TargetShipSpec(ts.name, ts.x, ts.y, ts.course_deg, ts.speed)
                        for ts in case.target_ships)
        return cls(case.name, own, targets, case.description, case.label, case.title)

    def to_mapping(self) -> dict[str, Any]:
        """The description as plain data (the tables and keys of a case file)."""
        own = self.own_ship
        return {"name": self.name, "description": self.description, "label": self.label,
                "title": self.title,
                "own_ship": {"K": own.K, "T": own.T, "speed": own.speed, "start": list(own.start),
                             "heading_deg": own.heading_deg, "waypoint": list(own.waypoint)},
                "target_ships": [{"name": ts.name, "x": ts.x, "y": ts.y,
                                  "course_deg": ts.course_deg, "speed": ts.speed}
                                 for ts in self.target_ships]}

    @classmethod
    def from_mapping(cls, data: Any, source: str = "case") -> CaseSpec:
        """Check the keys of ``data`` (a parsed case file) and build the description; problems
        are ``CaseError``s prefixed with ``source`` (the file's name)."""
        try:
            top = _keys(data, TOP_KEYS, "the top level")
            own = _keys(top["own_ship"], OWN_KEYS, "own_ship")
            raw_targets = top.get("target_ships", [])
            if not isinstance(raw_targets, list):
                raise CaseError(f"target_ships: expected an array of tables ([[target_ships]]), "
                                f"got {raw_targets!r}")
            targets = [_keys(t, TARGET_KEYS, f"target_ships[{i}]")
                       for i, t in enumerate(raw_targets)]
            return cls(top["name"], OwnShipSpec(**own),
                       tuple(TargetShipSpec(**t) for t in targets),
                       top.get("description", ""), top.get("label", ""), top.get("title", ""))
        except CaseError as exc:
            raise CaseError(f"{source}: {exc}") from None

    def to_json(self) -> str:
        """Canonical JSON (sorted keys, no spaces): what a run's configuration records
        (``run_config.DQNConfig.case_spec``)."""
        return json.dumps(self.to_mapping(), sort_keys=True, separators=(",", ":"),
                          allow_nan=False)

    @classmethod
    def from_json(cls, text: str, source: str = "case_spec") -> CaseSpec:
        """The inverse of ``to_json``."""
        try:
            data = json.loads(text)
        except (TypeError, ValueError) as exc:
            raise CaseError(f"{source}: not a case description's JSON ({exc})") from None
        return cls.from_mapping(data, source)

    def to_toml(self) -> str:
        """The description as a case file that ``from_toml`` reads back to an equal one."""
        own, lines = self.own_ship, []
        for key in ("name", "description", "label", "title"):
            if getattr(self, key) or key == "name":
                lines.append(f"{key} = {json.dumps(getattr(self, key))}")
        lines += ["", "[own_ship]", f"K = {own.K!r}", f"T = {own.T!r}", f"speed = {own.speed!r}",
                  f"start = [{own.start[0]!r}, {own.start[1]!r}]",
                  f"heading_deg = {own.heading_deg!r}",
                  f"waypoint = [{own.waypoint[0]!r}, {own.waypoint[1]!r}]"]
        for ts in self.target_ships:
            lines += ["", "[[target_ships]]", f"name = {json.dumps(ts.name)}", f"x = {ts.x!r}",
                      f"y = {ts.y!r}", f"course_deg = {ts.course_deg!r}", f"speed = {ts.speed!r}"]
        return "\n".join(lines) + "\n"

    @classmethod
    def from_toml(cls, text: str, source: str = "case file") -> CaseSpec:
        """Parse a case file's text (``tomllib``) and check it."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise CaseError(f"{source}: not valid TOML ({exc})") from None
        return cls.from_mapping(data, source)


def _keys(data: Any, keys: Mapping[str, bool], where: str) -> dict[str, Any]:
    """``data`` as a dict after checking its keys against ``keys`` (name -> required)."""
    if not isinstance(data, Mapping):
        raise CaseError(f"{where}: expected a table, got {data!r}")
    for key in data:
        if key not in keys:
            raise CaseError(f"unknown key {key!r} in {where}; expected one of {', '.join(keys)}")
    for key, required in keys.items():
        if required and key not in data:
            raise CaseError(f"missing required key {key!r} in {where}")
    return dict(data)


# --- The registry of built-in cases ----------------------------------------------------------


def builtin_names() -> tuple[str, ...]:
    """Every built-in case: the paper's five (``scenarios.CASES``), then imazu-01 ... imazu-22."""
    return (*scenarios.CASES, *imazu.CASES)


def builtin_case(name: str) -> Case:
    """The built-in case called ``name``; a ``CaseError`` listing them when there is none."""
    if name in scenarios.CASES:
        return scenarios.CASES[name]
    if name in imazu.CASES:
        return imazu.CASES[name]
    raise CaseError(f"unknown case {name!r}; choose a built-in case ({', '.join(scenarios.CASES)}, "
                    f"imazu-01 ... imazu-{len(imazu.CASES):02d}: python -m shipcolav cases) or a "
                    "case file (FILE.toml)")


def resolve(case: str | Case | CaseSpec) -> Case:
    """What ``ShipEnv(case=...)`` simulates: a built-in case's name, a ``CaseSpec`` or a
    ``scenarios.Case``. Reads no file (a path is ``case_files.case_argument``'s, outside the
    simulator)."""
    if isinstance(case, Case):
        return case
    if isinstance(case, CaseSpec):
        return case.build()
    if isinstance(case, str):
        return builtin_case(case)
    raise CaseError(f"case must be a built-in case's name, a CaseSpec or a Case, got {case!r}")


def config_case(case: str | CaseSpec) -> tuple[str, str | None]:
    """(``DQNConfig.case``, ``DQNConfig.case_spec``) for a case: the paper's cases by name alone
    (their geometry is in the simulator's hash, so their configuration is as it always was), any
    other case by its name and its description's canonical JSON (so its runs are keyed by their
    geometry and can be repeated from their config.json alone)."""
    if isinstance(case, str):
        return (case, None) if case in scenarios.CASES else (case, imazu_spec(case).to_json())
    if case.name in builtin_names():
        if case.build() == builtin_case(case.name):
            return config_case(case.name)
        raise CaseError(f"name: {case.name!r} is a built-in case; give the case file another name")
    return case.name, case.to_json()


def imazu_spec(name: str) -> CaseSpec:
    """The description of a built-in case outside the paper's five (an Imazu situation)."""
    return CaseSpec.from_case(builtin_case(name))


def check_config_case(case: str, case_spec: str | None) -> str | None:
    """``DQNConfig``'s check of its (case, case_spec) pair; returns the case_spec to keep.

    Raises:
        CaseError: an unknown case, a paper case with a description, a built-in case whose
            description is not today's, or a description naming another case.
    """
    if case in scenarios.CASES:
        if case_spec is not None:
            raise CaseError(f"case {case!r} is one of the paper's cases: its configuration "
                            "records no case_spec")
        return None
    if case in imazu.CASES:
        current = imazu_spec(case).to_json()
        if case_spec is not None and case_spec != current:
            raise CaseError(f"case_spec of {case!r} is not the built-in description of today's "
                            "code (shipcolav.sim.imazu changed?)")
        return current
    if case_spec is None:
        builtin_case(case)  # a CaseError naming the built-in cases
    spec = CaseSpec.from_json(case_spec)
    if spec.name != case:
        raise CaseError(f"case {case!r} but its case_spec describes {spec.name!r}")
    return spec.to_json()
