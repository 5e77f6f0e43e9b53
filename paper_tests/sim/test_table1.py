"""Table 1: the seven actions, their heading changes and their order (§3.2.2)."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

from shipcolav.sim import config

REPO = Path(__file__).resolve().parents[2]
TABLE_1 = {"a1": -25.0, "a2": -20.0, "a3": -15.0, "a4": 0.0, "a5": 15.0, "a6": 20.0, "a7": 25.0}


def test_actions_are_table_1_in_order() -> None:
    assert list(config.ACTIONS_DEG) == list(TABLE_1.values())


def test_index_3_keeps_course_and_higher_indices_turn_to_starboard() -> None:
    actions = config.ACTIONS_DEG
    assert config.KEEP_COURSE_ACTION == 3
    assert actions[config.KEEP_COURSE_ACTION] == 0.0
    assert all(a > 0 for a in actions[4:]), "+ = starboard (right), as at sea"
    assert all(a < 0 for a in actions[:3])
    assert list(actions) == sorted(actions)
    # symmetric: each port turn has its starboard mirror
    assert list(actions) == [-a for a in reversed(actions)]


def test_table1_script_writes_table_1(tmp_path: Path) -> None:
    env = {**os.environ, "SHIPCOLAV_ROOT": str(tmp_path)}
    subprocess.run(
        [sys.executable, str(REPO / "replication" / "table1.py")],
        env=env,
        check=True,
        capture_output=True,
    )
    with open(tmp_path / "data" / "table1.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert {r["action"]: float(r["heading_change_deg"]) for r in rows} == TABLE_1
    assert [int(r["index"]) for r in rows] == list(range(7))
    markdown = (tmp_path / "data" / "table1.md").read_text(encoding="utf-8")
    assert "| a4 | 0 | keep course |" in markdown
