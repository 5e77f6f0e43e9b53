"""The seeded encounter generator (docs/guide/cases.md#generated-encounters):
``python -m shipcolav cases generate`` gives the same bytes for the same seed, every file loads,
trains and carries its scripted checks, every target ship meets the own ship inside its domain,
near-duplicates are redrawn, and bad input writes nothing."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from shipcolav import cli
from shipcolav.cases import case_files, generate
from shipcolav.runs.run_config import DQNConfig
from shipcolav.sim import case_checks, encounters, imazu
from shipcolav.sim.colregs import Encounter
from shipcolav.sim.encounters import CaseError, CaseSpec

N, SEED = 3, 4
"""Seed 4's first three situations: one of three target ships, one of one and one of two, each
checked in about a second (some three-ship situations take a quarter of a minute to check, and
the fast tier is for every behaviour at its smallest size)."""


def _generate(out: Path, capsys, *extra: str) -> tuple[int, str]:
    try:
        code = cli.main(["cases", "generate", "--n", str(N), "--seed", str(SEED), "--out",
                         str(out), "--no-progress", *extra])
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    return code, capsys.readouterr().err


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("generated") / "set"
    assert cli.main(["cases", "generate", "--n", str(N), "--seed", str(SEED), "--out", str(out),
                     "--no-progress"]) == 0
    return out


def _case_files(folder: Path) -> list[Path]:
    return sorted(folder.glob("*.toml"))


@pytest.mark.slow
def test_the_same_seed_gives_the_same_files_byte_for_byte_on_any_jobs(generated, tmp_path,
                                                                      capsys) -> None:
    again = tmp_path / "again"
    code, err = _generate(again, capsys, "--jobs", "2")  # the checks on two processes
    assert code == 0, err
    names = sorted(p.name for p in generated.iterdir())
    assert names == sorted(p.name for p in again.iterdir())
    assert names == sorted([*(f"generated-s{SEED}-{i:03d}.toml" for i in range(1, N + 1)),
                            "cases.md", "cases.png"])
    for name in names:
        assert (generated / name).read_bytes() == (again / name).read_bytes(), name


def test_each_file_loads_and_records_its_draws_and_checks(generated) -> None:
    files = _case_files(generated)
    assert len(files) == N
    counts = {len(case_files.load_toml(path).target_ships) for path in files}
    assert counts == set(generate.SHIP_COUNTS), counts  # every number of target ships drawn
    for index, path in enumerate(files, start=1):
        spec = case_files.load_toml(path)
        record = case_files.load_record(path)
        assert record["seed"] == SEED and record["index"] == index
        assert record["version"] == generate.GENERATOR_VERSION
        assert 1 <= len(spec.target_ships) <= 3 == max(generate.SHIP_COUNTS)
        assert len(record["ships"]) == len(spec.target_ships)
        for drawn, ts in zip(record["ships"], spec.target_ships, strict=True):
            kind = Encounter(drawn["type"])
            low, high = generate.BEARINGS_DEG[kind]
            assert low <= drawn["bearing_deg"] <= high
            low, high = generate.SPEED_RATIOS[kind]
            assert low <= drawn["speed_ratio"] <= high
            assert math.isclose(ts.speed, drawn["speed_ratio"] * 15.0)
            assert ts.course_deg == drawn["relative_course_deg"]
        checks = record["checks"]
        assert checks["drawn"] == [d["type"] for d in record["ships"]]
        for key in ("judged", "types_agree", "keep_course", "meets_every_ship",
                    "every_sequence_fails" if "escape" not in checks else "escape_follows_rules"):
            assert key in checks, (path.name, key)
        # the stored situation is the one its seed, index and attempt draw
        drawn_spec, _ = generate.draw_situation(SEED, index, record["attempt"])
        assert drawn_spec == spec


def test_the_recorded_checks_are_what_the_checks_give(generated) -> None:
    path = _case_files(generated)[0]
    spec = case_files.load_toml(path)
    record = case_files.load_record(path)
    row, _ = case_checks.case_row(spec.build())
    assert {k: v for k, v in record["checks"].items() if k not in ("drawn", "types_agree")} == {
        k: (["none" if t is None else t for t in v] if k == "judged" else v)
        for k, v in row.items() if v is not None}


def test_every_target_ship_meets_the_own_ship_inside_its_domain(generated) -> None:
    for path in _case_files(generated):
        case = case_files.load_toml(path).build()
        assert all(case_checks.meets_every_ship(case)), path.name
        assert case_files.load_record(path)["checks"]["meets_every_ship"] is True


def test_each_file_trains_one_episode(generated, tmp_path) -> None:
    from shipcolav.agent.dqn import train

    for path in _case_files(generated):
        case, case_spec = encounters.config_case(case_files.case_argument(str(path)))
        run = train(DQNConfig(case=case, case_spec=case_spec, episodes=1,
                              learning_starts=10**6), tmp_path / "runs", progress=False)
        assert (run / "result.json").exists(), path.name


def test_the_loader_leaves_the_record_out_of_the_case(generated) -> None:
    path = _case_files(generated)[0]
    text = path.read_text(encoding="utf-8")
    with pytest.raises(CaseError, match="unknown key 'generator'"):
        CaseSpec.from_toml(text)  # the simulator's own format has no such table
    spec = case_files.load_toml(path)
    assert spec == CaseSpec.from_toml(spec.to_toml())
    example = Path(__file__).resolve().parents[2] / "examples" / "my_case.toml"
    assert case_files.load_record(example) is None


def test_the_table_lists_every_situation(generated) -> None:
    table = (generated / "cases.md").read_text(encoding="utf-8")
    for path in _case_files(generated):
        assert f"| {path.stem} |" in table
    assert f"of {N} situations" in table


# --- near-duplicates ---------------------------------------------------------------------------


def test_among_imazus_situations_only_the_repeated_one_is_a_near_duplicate() -> None:
    keys = dict(zip(imazu.CASES, generate.IMAZU_KEYS, strict=True))
    names = list(keys)
    pairs = [(a, b) for i, a in enumerate(names) for b in names[i + 1:]
             if generate.near_duplicate(keys[a], keys[b])]
    assert pairs == [("imazu-05", "imazu-08")]


def test_ships_match_within_the_stated_tolerances_and_not_beyond() -> None:
    key = generate.ShipKey(30.0, 250.0, 1.0, 700.0)
    within = generate.ShipKey(30.0 + generate.BEARING_TOLERANCE_DEG,
                              250.0 - generate.COURSE_TOLERANCE_DEG,
                              1.0 + generate.SPEED_RATIO_TOLERANCE * 0.99,
                              700.0 + generate.MEETING_TIME_TOLERANCE_S)
    assert generate.ships_match(key, within)
    for beyond in (generate.ShipKey(34.0, 250.0, 1.0, 700.0),
                   generate.ShipKey(30.0, 246.0, 1.0, 700.0),
                   generate.ShipKey(30.0, 250.0, 1.06, 700.0),
                   generate.ShipKey(30.0, 250.0, 1.0, 761.0)):
        assert not generate.ships_match(key, beyond)
    wrap = generate.ShipKey(359.0, 1.0, 1.0, 700.0)  # angles compared round the circle
    assert generate.ships_match(wrap, generate.ShipKey(1.0, 359.0, 1.0, 700.0))
    # a situation matches in any order of its ships, but not with another number of them
    other = generate.ShipKey(300.0, 100.0, 0.8, 650.0)
    assert generate.near_duplicate((key, other), (other, within))
    assert not generate.near_duplicate((key,), (key, other))


def test_a_near_duplicate_is_redrawn(monkeypatch) -> None:
    """Situation 2's first draw repeats situation 1 (a ship moved within the tolerances): it is
    redrawn, and the file records the attempt that was kept."""
    real = generate.draw_situation

    def draw(seed: int, index: int, attempt: int):
        if index == 2 and attempt == 0:
            spec, ships = real(seed, 1, 0)
            moved = spec.target_ships[0]
            moved = encounters.TargetShipSpec(moved.name, moved.x + 50.0, moved.y,
                                              moved.course_deg, moved.speed)
            return CaseSpec(generate.case_name(seed, 2), spec.own_ship,
                            (moved, *spec.target_ships[1:])), ships
        return real(seed, index, attempt)

    monkeypatch.setattr(generate, "draw_situation", draw)
    monkeypatch.setattr(generate, "check", lambda spec, ships: ({}, None))  # checks not needed
    first_two = generate.generate(2, 7)
    first = generate.ship_keys(first_two[0].spec.build())
    repeat = generate.ship_keys(draw(7, 2, 0)[0].build())
    assert generate.near_duplicate(first, repeat)
    assert first_two[1].attempt >= 1
    assert not generate.near_duplicate(first, generate.ship_keys(first_two[1].spec.build()))


def test_drawn_ships_keep_their_bearing_and_close() -> None:
    """The course a draw gives keeps the bearing constant and closes (constant bearing,
    decreasing range), for every type."""
    for kind, (low, high) in generate.BEARINGS_DEG.items():
        ratio = sum(generate.SPEED_RATIOS[kind]) / 2
        for bearing in (low, (low + high) / 2, high):
            try:
                course = math.radians(generate._closing_course(kind, bearing, ratio))
            except generate.Redraw:
                continue
            vx, vy = ratio * math.cos(course) - 1.0, ratio * math.sin(course)
            b = math.radians(bearing)
            assert abs(vx * math.sin(b) - vy * math.cos(b)) < 1e-9  # along the line of sight
            assert vx * math.cos(b) + vy * math.sin(b) < 0.0  # towards the own ship


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize("argv, named", [
    (["--n", "0", "--seed", "1"], "--n"),
    (["--n", "2", "--seed", "-1"], "--seed"),
    (["--n", "2", "--seed", "one"], "--seed"),
])
def test_bad_numbers_fail_in_one_line_and_write_nothing(tmp_path, capsys, argv, named) -> None:
    out = tmp_path / "set"
    with pytest.raises(SystemExit) as exc:
        cli.main(["cases", "generate", *argv, "--out", str(out)])
    assert exc.value.code == 2
    lines = [line for line in capsys.readouterr().err.splitlines() if "error:" in line]
    assert len(lines) == 1 and named in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_an_existing_folder_with_files_is_refused_and_left_alone(tmp_path, capsys) -> None:
    out = tmp_path / "set"
    out.mkdir()
    (out / "mine.txt").write_text("keep me", encoding="utf-8")
    code, err = _generate(out, capsys)
    assert code == 2
    lines = [line for line in err.splitlines() if "error:" in line]
    assert len(lines) == 1 and lines[0].startswith("error: --out") and "Traceback" not in err
    assert [p.name for p in out.iterdir()] == ["mine.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["set"]  # no staging folder left


def test_a_failure_while_writing_leaves_no_half_written_set(tmp_path, monkeypatch) -> None:
    from shipcolav.report import generated_set

    monkeypatch.setattr(generate, "check", lambda spec, ships: ({"drawn": []}, None))
    situation_set = generate.generate(2, 3)

    def broken(_set):
        raise OSError("disk full")

    monkeypatch.setattr(generated_set, "table", broken)
    with pytest.raises(OSError):
        generated_set.write(situation_set, tmp_path / "set", with_figure=False)
    assert list(tmp_path.iterdir()) == []
