"""A case as data (docs/guide/cases.md): case files checked before any simulation, the paper's cases
in the same form, and a case file training, transferring and being watched like a built-in case.

The bad files are one per kind of problem, each with the one line that must name it. The CLI
tests run docs/guide/cases.md's commands on examples/my_case.toml at smoke length (3 episodes, no
gradient step: learning_starts is 300 decisions), about a minute in all.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env

import shipcolav
from shipcolav import cli
from shipcolav.cases import case_files
from shipcolav.runs.run_config import DQNConfig, config_hash
from shipcolav.sim import config, encounters, scenarios
from shipcolav.sim.dynamics import ShipParams, ShipState, Steering
from shipcolav.sim.encounters import CaseError, CaseSpec

REPO = Path(__file__).resolve().parents[2]
EXAMPLE = REPO / "examples" / "my_case.toml"

GOOD = """name = "ok"
description = "a good case"

[own_ship]
K = 0.1555
T = 73.77
speed = 15.0
start = [-11112.0, 0.0]
heading_deg = 0.0
waypoint = [11112.0, 0.0]

[[target_ships]]
name = "ts1"
x = 0.0
y = 11112.0
course_deg = 270.0
speed = 15.0
"""


def _edit(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new, 1)


_SEVEN = "".join(f'\n[[target_ships]]\nname = "t{i}"\nx = {1000.0 * i}\ny = 11112.0\n'
                 'course_deg = 270.0\nspeed = 15.0\n' for i in range(7))

BAD_FILES = {
    "unknown top-level key": (GOOD + "\n", "colour = 3\n", "unknown key 'colour' in the top level"),
    "unknown own-ship key": (_edit("K = 0.1555", "K = 0.1555\nrudder = 0.3"), "",
                             "unknown key 'rudder' in own_ship"),
    "unknown target key": (_edit('name = "ts1"', 'name = "ts1"\nheading = 1.0'), "",
                           "unknown key 'heading' in target_ships[0]"),
    "missing required key": (_edit("T = 73.77\n", ""), "", "missing required key 'T' in own_ship"),
    "wrong type": (_edit("K = 0.1555", 'K = "fast"'), "",
                   "own_ship.K: expected a number, got 'fast' (str)"),
    "zero or negative speed": (_edit("course_deg = 270.0\nspeed = 15.0",
                                     "course_deg = 270.0\nspeed = -3.0"), "",
                               "target_ships[0].speed: must be positive"),
    "non-finite number": (_edit("x = 0.0", "x = nan"), "", "target_ships[0].x: must be finite"),
    "target inside the collision radius": (_edit("x = 0.0\ny = 11112.0", "x = -11000.0\ny = 0.0"),
                                           "", "inside the collision radius"),
    "waypoint off the chart": (_edit("waypoint = [11112.0, 0.0]", "waypoint = [30000.0, 0.0]"),
                               "", "own_ship.waypoint: the waypoint (30000, 0) m lies off the "
                               "chart"),
    "own start off the chart": (_edit("start = [-11112.0, 0.0]", "start = [-11112.0, -25000.0]"),
                                "", "own_ship.start: the own ship's start (-11112, -25000) m lies "
                                "off the chart"),
    "more target ships than drawn": (GOOD.split("[[target_ships]]")[0] + _SEVEN, "",
                                     "target_ships: 7 target ships, more than the 6"),
    "K out of the model's range": (_edit("K = 0.1555", "K = 2.0"), "",
                                   "own_ship.K: 2 1/s lies outside the model's range [0.02, 0.5]"),
    "T out of the model's range": (_edit("T = 73.77", "T = 1.0"), "",
                                   "own_ship.T: 1 s lies outside the model's range [10, 200]"),
    "duplicate target names": (GOOD + GOOD[GOOD.index("[[target_ships]]"):].replace(
        "x = 0.0", "x = 5000.0"), "", "target_ships[1].name: 'ts1' names two target ships"),
    "ill-formed TOML": (_edit("K = 0.1555", "K = = 0.1555"), "", "not valid TOML"),
}


@pytest.mark.parametrize("kind", sorted(BAD_FILES))
def test_each_bad_case_file_gets_its_one_line_error(kind: str, tmp_path: Path, capsys) -> None:
    head, tail, message = BAD_FILES[kind]
    text = (tail + head) if kind == "unknown top-level key" else head + tail
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(CaseError) as caught:
        case_files.load_toml(path)
    assert isinstance(caught.value, ValueError)
    line = str(caught.value)
    assert "\n" not in line and message in line and str(path) in line, line
    code = cli.main(["train", "--case", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith("error: ") and message in err and "\n" not in err
    assert not (tmp_path / "out").exists()  # checked before anything is written


def test_a_missing_case_file_is_named(tmp_path: Path) -> None:
    with pytest.raises(CaseError, match=r"case file .*nope\.toml: cannot read it"):
        case_files.load_toml(tmp_path / "nope.toml")


def test_the_good_file_is_good() -> None:
    spec = CaseSpec.from_toml(GOOD)
    assert spec.build().target_ships == (scenarios.TargetShip("ts1", 0.0, 11112.0, 270.0, 15.0),)


@pytest.mark.parametrize("name", list(scenarios.CASES))
def test_the_paper_s_cases_are_expressed_in_this_form(name: str) -> None:
    case = scenarios.CASES[name]
    spec = CaseSpec.from_case(case)
    assert spec.build() == case
    assert CaseSpec.from_toml(spec.to_toml()) == spec  # a generated file of each case
    assert CaseSpec.from_toml(spec.to_toml()).build() == case
    assert CaseSpec.from_json(spec.to_json()) == spec
    assert encounters.config_case(spec) == (name, None)  # recorded by name, as always


@pytest.mark.data
def test_the_paper_s_configurations_are_as_they_were() -> None:
    stored = json.loads((REPO / "data" / "base" / "config.json").read_text(encoding="utf-8"))
    cfg = DQNConfig.from_dict(stored["config"])
    assert cfg.case_spec is None and "case_spec" not in cfg.to_dict()
    assert config_hash(cfg) == stored["config_hash"]
    imazu_cfg = DQNConfig(case="imazu-05")
    assert CaseSpec.from_json(imazu_cfg.case_spec).build() == encounters.builtin_case("imazu-05")
    assert config_hash(DQNConfig(case="imazu-01")) != config_hash(DQNConfig(case="imazu-02"))


def test_configurations_refuse_a_wrong_case() -> None:
    with pytest.raises(ValueError, match="unknown case 'case9'"):
        DQNConfig(case="case9")
    with pytest.raises(ValueError, match="records no case_spec"):
        DQNConfig(case="base", case_spec=CaseSpec.from_case(scenarios.CASES["base"]).to_json())
    spec = case_files.load_toml(EXAMPLE)
    with pytest.raises(ValueError, match="describes 'port-crossing'"):
        DQNConfig(case="other", case_spec=spec.to_json())
    renamed = CaseSpec.from_toml(EXAMPLE.read_text(encoding="utf-8").replace(
        'name = "port-crossing"', 'name = "base"'))
    with pytest.raises(CaseError, match="'base' is a built-in case"):
        encounters.config_case(renamed)


def test_the_model_s_range_leaves_every_action_time_to_complete() -> None:
    """K_RANGE x T_RANGE's corners: every Table-1 action completes within TIME_LIMIT / 3."""
    for K in encounters.K_RANGE:
        for T in encounters.T_RANGE:
            for change in config.ACTIONS_DEG:
                if change == 0.0:
                    continue
                state = ShipState(0.0, 0.0, 0.0)
                steering, t = Steering(ShipParams(K, T), state, math.radians(change)), 0.0
                while not (t >= config.MIN_ACTION_DURATION and steering.completed()):
                    steering.advance(5.0)
                    t += 5.0
                    assert t < config.TIME_LIMIT / 3, (K, T, change)


def test_the_viewer_lists_max_target_ships_and_no_more() -> None:
    """MAX_TARGET_SHIPS is what the watch panel (600 px) lists beside a 3-line description."""
    import pygame

    from shipcolav.report import watch
    from shipcolav.sim import rollout
    from shipcolav.sim.env import ShipEnv

    pygame.font.init()
    pitch = pygame.font.Font(None, watch.FONT_SIZE).get_linesize() + 3
    head = GOOD.split("[[target_ships]]")[0]
    ships = "".join(f'\n[[target_ships]]\nname = "target ship {i}"\nx = {2000.0 * i}\n'
                    'y = 11112.0\ncourse_deg = 270.0\nspeed = 15.0\n'
                    for i in range(encounters.MAX_TARGET_SHIPS))
    spec = CaseSpec.from_toml(head + ships)
    env = ShipEnv(spec)
    moment = next(rollout.play(env, lambda _obs: 3))
    rows = len(watch.panel_lines(moment, env.case, "label")) + 2  # + the outcome's two lines
    room = (config.WINDOW_SIZE - 2 * 10 - 3 * pitch) // pitch
    assert rows <= room < rows + 2  # one more ship (two lines) would not fit
    env.close()


def test_gym_make_custom_reads_a_case_file() -> None:
    env = gymnasium.make(shipcolav.CUSTOM_ENV_ID, case=str(EXAMPLE))
    assert env.unwrapped.case == case_files.load_toml(EXAMPLE).build()
    check_env(env.unwrapped, skip_render_check=True)
    env.close()
    with pytest.raises(CaseError, match="unknown case 'nope'"):
        gymnasium.make(shipcolav.CUSTOM_ENV_ID, case="nope")


def test_cases_lists_every_built_in_case(capsys) -> None:
    assert cli.main(["cases"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split()[0] for line in lines] == list(encounters.builtin_names())
    assert len(lines) == 5 + 22
    assert "shipcolav/Imazu07-v0" in lines[5 + 6] and "shipcolav/Case4-v0" in lines[4]


@pytest.mark.data
def test_the_docs_example_trains_transfers_and_is_watched(tmp_path: Path, capsys,
                                                          monkeypatch) -> None:
    """docs/guide/cases.md's commands, run from the repository root at 3 episodes."""
    monkeypatch.chdir(REPO)
    out = tmp_path / "runs"
    docs = (REPO / "docs" / "guide" / "cases.md").read_text(encoding="utf-8")
    for command in ("train --case examples/my_case.toml --episodes 3",
                    "--method finetune --layers 3 --from-checkpoint data/base/model.pt",
                    "watch --model"):
        assert command in docs, command
    assert cli.main(["train", "--case", "examples/my_case.toml", "--episodes", "3",
                     "--out", str(out), "--no-progress"]) == 0
    baseline = Path(capsys.readouterr().out.strip().splitlines()[-1])
    assert baseline == out / "runs" / "port-crossing" / "baseline" / "layers=0" / "seed=0"
    stored = json.loads((baseline / "config.json").read_text(encoding="utf-8"))
    assert CaseSpec.from_json(stored["config"]["case_spec"]) == case_files.load_toml(EXAMPLE)
    assert cli.main(["train", "--case", "examples/my_case.toml", "--episodes", "3",
                     "--method", "finetune", "--layers", "3", "--from-checkpoint",
                     "data/base/model.pt", "--out", str(out), "--no-progress"]) == 0
    transfer = Path(capsys.readouterr().out.strip().splitlines()[-1])
    assert (transfer / "result.json").exists() and "finetune" in transfer.parts
    gif = tmp_path / "my_case.gif"
    assert cli.main(["watch", "--model", str(transfer / "model.pt"), "--save", str(gif),
                     "--no-progress"]) == 0
    said = capsys.readouterr().out
    assert "in port-crossing:" in said and gif.stat().st_size > 0


def test_the_example_means_what_docs_cases_says() -> None:
    """docs/guide/cases.md: keeping course collides; a turn to starboard, then back to the waypoint,
    reaches it without breaking a rule."""
    from shipcolav.sim import case_checks, scripted

    case = case_files.load_toml(EXAMPLE).build()
    keep = case_checks.play(case, scripted.keep_course)
    assert keep.outcome == "collision" and keep.judged == ("crossing stand-on",)
    name, played = case_checks.escape(case)
    assert name.startswith("rule-abiding: 25 deg to starboard")
    assert played.outcome == "goal" and not played.violated


@pytest.mark.data  # plays the committed base network (data/base/model.pt)
def test_evaluate_and_watch_take_a_case_file_or_an_imazu_situation(tmp_path, capsys):
    """A case of one's own, or a built-in one beyond the paper's five, is evaluated and watched as
    the paper's are; a bad name fails in one line naming it."""
    from shipcolav import paths

    model = paths.PAPER_DATA / "base" / "model.pt"
    for case, name in ((str(EXAMPLE), "port-crossing"), ("imazu-01", "imazu-01")):
        out = tmp_path / f"{name}.json"
        assert cli.main(["evaluate", "--model", str(model), "--case", case, "--episodes", "1",
                         "--out", str(out)]) == 0
        assert json.loads(out.read_text())["case"] == name
    gif = tmp_path / "w.gif"
    assert cli.main(["watch", "--model", str(model), "--case", str(EXAMPLE), "--fps", "50",
                     "--save", str(gif)]) == 0
    assert gif.stat().st_size > 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as failed:
        cli.main(["evaluate", "--model", str(model), "--case", "nope", "--episodes", "1",
                  "--out", str(tmp_path / "x.json")])
    assert failed.value.code == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if "error" in ln]
    assert len(err) == 1 and "unknown case 'nope'" in err[0]
