"""The case registry is one list: ``scenarios.CASES`` (name, own ship, target ships, label, title),
and the environment's registration, the run configuration, the readings, the grid, the CLI, the
viewer and the figures all read it (``shipcolav.sim.cases``), none keeps its own."""

from __future__ import annotations

import re
from pathlib import Path

import gymnasium
import pytest

import shipcolav
from _scripts import load_script
from shipcolav import cli, readings
from shipcolav.agent.dqn import DQNConfig
from shipcolav.cases import case_files
from shipcolav.sim import cases, scenarios
from shipcolav.sim.env import ShipEnv
from shipcolav.study import grid, grid_plan

REPO = Path(__file__).resolve().parents[2]


def test_the_names_are_the_registry_s_keys() -> None:
    assert cases.CASE_NAMES == tuple(scenarios.CASES) == ("base", "case1", "case2", "case3",
                                                          "case4")
    assert cases.BASE_CASE == cases.CASE_NAMES[0]
    assert cases.TARGET_CASES == cases.CASE_NAMES[1:]
    for name, case in scenarios.CASES.items():
        assert case.name == name and case.label and case.title.startswith(case.label)


@pytest.mark.parametrize("name", cases.CASE_NAMES)
def test_the_environment_reads_the_registry(name: str) -> None:
    assert set(shipcolav.ENV_IDS) == set(cases.CASE_NAMES)
    env = gymnasium.make(shipcolav.ENV_IDS[name])
    assert env.unwrapped.case is scenarios.CASES[name]
    env.close()
    assert ShipEnv(name).case is scenarios.get_case(name)
    assert DQNConfig(case=name).case == name


def test_the_configuration_and_the_readings_know_no_other_case() -> None:
    with pytest.raises(ValueError, match="case9"):
        DQNConfig(case="case9")
    assert all(set(r.cases) <= set(cases.TARGET_CASES) for r in readings.READINGS.values())
    assert readings.Reading("probe", "", ()).cases == cases.TARGET_CASES


def test_the_grid_runs_the_registry_s_cases() -> None:
    profile = grid_plan.get_profile("smoke")
    assert {spec.case for spec in grid_plan.base_runs(profile)} == {cases.BASE_CASE}
    assert tuple(dict.fromkeys(spec.case for spec in grid_plan.expected_runs(profile))) \
        == cases.TARGET_CASES
    with pytest.raises(ValueError, match="choose from base, case1, case2, case3, case4"):
        grid.run_grid("smoke", REPO / "unused", cases=("case9",))


@pytest.mark.parametrize("command", ["train", "evaluate", "watch"])
def test_the_cli_offers_the_registry_s_cases(command: str, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """Every command that takes ``--case`` takes any built-in case or a case file, checked by
    ``case_files.case_argument`` when parsed, not a fixed argparse list."""
    from shipcolav.sim import encounters

    sub = next(a for a in cli.build_parser()._actions if a.dest == "command")
    case = next(a for a in sub.choices[command]._actions if a.dest == "case")
    assert case.choices is None
    assert encounters.builtin_names()[:len(cases.CASE_NAMES)] == cases.CASE_NAMES
    assert all(case_files.case_argument(name) == name for name in cases.CASE_NAMES)
    try:  # refused in one line naming the bad value, before anything runs
        status = cli.main([command, "--case", "nope", *(
            ["--out", str(tmp_path / "out")] if command == "train"
            else ["--model", str(tmp_path / "unused.pt")])])
    except SystemExit as exc:
        status = exc.code
    assert status not in (0, None)
    assert "unknown case 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_viewer_and_fig4_title_a_case_by_the_registry() -> None:
    from shipcolav.report import watch
    from shipcolav.sim.reward import TERMS
    from shipcolav.sim.rollout import Moment

    case = scenarios.CASES["case3"]
    moment = Moment(0.0, 0, 0, None, case.own_start,
                    tuple((t.x, t.y, t.course) for t in case.target_ships),
                    dict.fromkeys(TERMS, 0.0), ((None, "safe"),) * 2, None, True)
    assert watch.panel_lines(moment, case)[0][0] == "Case 3: + ship from port" == case.title
    fig4 = load_script("fig4")
    assert tuple(fig4.PANELS) == cases.CASE_NAMES


def test_no_other_module_lists_the_cases() -> None:
    """The target cases written out as a list appear in scenarios.py only (a pair, such as the
    cases of one figure, is a choice, not the list)."""
    listed = re.compile(r"""["']case1["']\s*,\s*["']case2["']\s*,\s*["']case3["']""")
    found = [str(p.relative_to(REPO)) for folder in ("src", "replication", "benchmarks")
             for p in sorted((REPO / folder).rglob("*.py"))
             if p.name != "scenarios.py" and listed.search(p.read_text(encoding="utf-8"))]
    assert not found, f"{found} list the cases: read shipcolav.sim.cases instead"
