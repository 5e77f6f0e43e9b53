"""Numbers that comments and notes state, recomputed, so a changed value cannot leave them stale.

Each test names the comment it checks (module and constant or function). A number in a comment or
docstring is either derived where it is used (``SIM_DT / SUBSTEPS``) or checked here or by the
test of the thing it describes; anything measured (timings, speed-ups) names its benchmark
instead of quoting a number.

The repository also stands alone: every design decision a file cites is a section of
docs/guide/decisions.md (``test_every_decision_anchor_names_a_heading``), and no file cites a
document outside the repository or an issue number (``test_no_file_cites_outside_the_repository``).
"""

from __future__ import annotations

import math
import re

import pytest

from shipcolav import paths
from shipcolav.runs.run_config import DQNConfig
from shipcolav.sim import config, dynamics

STRAIGHT_RUN_S = 2 * config.IMAZU_DISTANCE / config.SPEED
"""The straight run from the start to the waypoint (the notes' "1,482 s straight run")."""

VIEW_SIDE = 2 * config.VIEW_HALF_WIDTH
"""The window's side in metres."""


def test_straight_run_and_episode_length_notes():
    # TIME_LIMIT: "about 2.4x the 1,482 s straight run"
    assert round(STRAIGHT_RUN_S) == 1482
    assert round(config.TIME_LIMIT / STRAIGHT_RUN_S, 1) == 2.4
    # MIN_ACTION_DURATION: "without a floor the 1,482 s straight run would take ~75 decisions
    # (one 20 s step each). 60 s (900 m) makes it ~25 decisions and caps an episode at
    # TIME_LIMIT / 60 s = 60"
    assert config.SIM_DT == 20.0 and math.ceil(STRAIGHT_RUN_S / config.SIM_DT) == 75
    assert config.MIN_ACTION_DURATION * config.SPEED == 900.0
    assert math.ceil(STRAIGHT_RUN_S / config.MIN_ACTION_DURATION) == 25
    assert config.TIME_LIMIT / config.MIN_ACTION_DURATION == 60


def test_shaping_stays_below_the_terminal_reward():
    # SIM_DT: "an episode (at most TIME_LIMIT / SIM_DT = 180 steps) sums to at most 2.5*180 =
    # 450 of R_dev, below R_goal = 1000"
    steps = config.TIME_LIMIT / config.SIM_DT
    assert steps == 180 and config.K2_DEV == 2.5
    assert config.K2_DEV * steps == 450 < config.R_GOAL == 1000
    # DIST_UNIT: "a whole 12 nm run sums to 0.5*222 = 111 ... R_dev (2.5 per step)"
    assert 2 * config.IMAZU_DISTANCE == 12 * config.NM
    assert int(2 * config.IMAZU_DISTANCE / config.DIST_UNIT) == 222
    assert config.K1_DIST * 222 == 111


def test_rudder_and_action_notes():
    # RUDDER_GAIN: "keeps the rudder under 0.3*(25+70) = 28.5 deg (inside a usual 35 deg limit)"
    largest = max(abs(a) for a in config.ACTIONS_DEG)
    rudder = config.RUDDER_GAIN * (largest + config.PHI2_DEG)
    assert (config.RUDDER_GAIN, largest, config.PHI2_DEG) == (0.3, 25.0, 70.0)
    assert math.isclose(rudder, 28.5) and rudder < 35.0
    # GOAL_RADIUS: "One 25 deg action lasts ~500 s (7.5 km) under Eq. 11"
    from shipcolav.sim.env import ShipEnv

    env = ShipEnv("base")
    env.reset(seed=0)
    env.step(len(config.ACTIONS_DEG) - 1)
    assert round(env.time, -2) == 500
    assert round(env.time * config.SPEED, -2) == 7500
    env.close()


def test_sub_steps_and_integration_pieces():
    # dynamics: Simpson's rule on pieces of at most MAX_PIECE; a sub-step is one such piece
    assert config.SIM_DT / dynamics.SUBSTEPS <= dynamics.MAX_PIECE


def test_the_numbers_of_the_drawing_notes_hold():
    px84, px600 = config.OBS_SIZE / VIEW_SIDE, config.WINDOW_SIZE / VIEW_SIDE  # px per metre
    assert (config.OBS_SIZE, config.WINDOW_SIZE) == (84, 600)
    # VIEW_HALF_WIDTH: "the 5 nm circle R plus a 0.5 nm margin"
    assert config.VIEW_HALF_WIDTH == config.COLREG_R + 0.5 * config.NM
    # MIN_SHIP_LENGTH_PX: "a 300 m ship spans ~1.2 px at 84"
    assert round(config.SHIP_LENGTH * px84, 1) == 1.2
    # MIN_BUMPER_WIDTH_PX: "the true 480 m is 1.98 px"
    assert config.BUMPER_WIDTH == 480.0 and round(config.BUMPER_WIDTH * px84, 2) == 1.98
    # WAYPOINT_MARKER_RADIUS: "4 px at 600"
    assert round(config.WAYPOINT_MARKER_RADIUS * px600) == 4
    # SHIP_BEAM_FRACTION: "a real L/6 hull is 1.5 px at 600"
    assert round(config.SHIP_LENGTH / 6 * px600, 1) == 1.5
    # LINE_WIDTH_DIVISOR: "max(1, size // 250): 1 px at 84, 2 px at 600"
    assert max(1, 84 // config.LINE_WIDTH_DIVISOR) == 1
    assert max(1, 600 // config.LINE_WIDTH_DIVISOR) == 2
    # Ship domain and bumper in ship lengths (§4.2): 4L, 1.6L, 6.4L, 1.6L; R = 5 nm, r = 2 nm
    length = config.SHIP_LENGTH
    assert (config.DOMAIN_HALF_MAJOR, config.DOMAIN_HALF_MINOR) == (4 * length, 1.6 * length)
    assert (config.BUMPER_LENGTH, config.BUMPER_WIDTH) == (6.4 * length, 1.6 * length)
    assert (config.COLREG_R, config.COLREG_r) == (5 * config.NM, 2 * config.NM)


def test_the_numbers_of_the_network_notes_hold():
    # network: "the dueling head (1,608 weights, 0.1 % of the work)"; "a second 2.7 MB pass at
    # batch 32"; "conv4 ... its 627,200 weights"
    from shipcolav.agent.network import QNetwork

    net = QNetwork()
    head = sum(p.numel() for n, p in net.named_parameters() if n.startswith("fc_"))
    assert head == 1608
    assert net.conv_trunk.conv4.weight.numel() == 627_200
    assert round(32 * 3 * 84 * 84 * 4 / 1e6, 1) == 2.7


@pytest.mark.data
def test_the_numbers_of_the_results_notes_hold():
    # results.load_run: "all 410 networks would be 1.2 GB" (model.pt is not committed)
    runs = sorted(paths.PAPER_DATA.glob("runs/*/*/layers=*/seed=*/result.json"))
    assert len(runs) == 410
    size = (paths.PAPER_DATA / "base" / "model.pt").stat().st_size
    assert round(len(runs) * size / 1e9, 1) == 1.2


def test_the_numbers_of_the_dqn_help_texts_hold():
    cfg = DQNConfig()
    # gamma: "its horizon 1 / (1 - gamma) decisions is longer than any episode"
    assert 1 / (1 - cfg.gamma) > config.TIME_LIMIT / config.MIN_ACTION_DURATION
    # reward_scale: "returns reach the terminal +-R_GOAL and Huber/Adam ... expect O(1) targets"
    assert cfg.reward_scale * config.R_GOAL <= 10 * cfg.huber_delta


# --- The repository stands alone ------------------------------------------------------------------

SCANNED = ("src", "docs", "README.md", "replication", "paper_tests", "benchmarks")
"""What a reader of a clone reads: the code, its docs, the scripts, the tests, the benchmarks."""

SPEC_WORD, STYLE_WORD, ISSUE_WORD = "SP" "EC", "STY" "LE", "iss" "ue"
"""The words searched for, each spelt in two halves so that this file does not match itself."""

OUTSIDE_DOCUMENTS = re.compile(rf"\b({SPEC_WORD}|{STYLE_WORD})\b")
"""The names of the project's specification and style notes, which live outside the repository
(as ``grep -wE``: whole words, case-sensitive)."""

ISSUE_NUMBERS = re.compile(rf"{ISSUE_WORD}s? +#?[0-9]+|\(#[0-9]+\)", re.IGNORECASE)
"""An issue cited by number: the word and a number (with a decimal, a possessive, a plural, a
hash), or a number in parentheses after a hash."""

DECISION_ANCHOR = re.compile(r"decisions\.md#([A-Za-z0-9_-]+)")


def _text_files():
    """(path, text) of every UTF-8 text file under ``SCANNED`` (caches left out)."""
    root = paths.REPO_ROOT
    for entry in SCANNED:
        top = root / entry
        files = [top] if top.is_file() else sorted(p for p in top.rglob("*") if p.is_file())
        for path in files:
            if "__pycache__" in path.parts:
                continue
            try:
                yield path.relative_to(root), path.read_text(encoding="utf-8")
            except UnicodeDecodeError:
                continue  # a binary file cites nothing


def _github_anchor(heading: str) -> str:
    """The anchor GitHub gives a Markdown heading: lower case, punctuation dropped, spaces as
    hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_github_anchor_of_a_heading():
    assert _github_anchor("Findings and the freeze") == "findings-and-the-freeze"
    assert _github_anchor("DQN") == "dqn"
    assert _github_anchor("The paper's findings, checked") == "the-papers-findings-checked"


def test_every_decision_anchor_names_a_heading():
    decisions = (paths.REPO_ROOT / "docs" / "guide" / "decisions.md").read_text(encoding="utf-8")
    headings = {_github_anchor(line.lstrip("#")) for line in decisions.splitlines()
                if line.startswith("#")}
    cited = {}
    for path, text in _text_files():
        for number, line in enumerate(text.splitlines(), 1):
            for anchor in DECISION_ANCHOR.findall(line):
                cited.setdefault(anchor, f"{path}:{number}")
    assert cited, "no file cites docs/guide/decisions.md"
    unknown = {anchor: where for anchor, where in cited.items() if anchor not in headings}
    assert not unknown, f"anchors that are no heading of docs/guide/decisions.md: {unknown}"


def test_no_file_cites_outside_the_repository():
    """What ``grep -rnwE`` of the two names and ``grep -rniE`` of an issue number over ``SCANNED``
    would find (and the other forms of an issue number): nothing. State the decision or the fact
    itself, or link a section of docs/."""
    found = [f"{path}:{number}: {line.strip()[:80]}" for path, text in _text_files()
             for number, line in enumerate(text.splitlines(), 1)
             if OUTSIDE_DOCUMENTS.search(line) or ISSUE_NUMBERS.search(line)]
    assert not found, "citations of documents outside the repository:\n" + "\n".join(found)


@pytest.mark.parametrize("line", [
    f"see {SPEC_WORD} here", f"({STYLE_WORD}.md, 5)", f"{ISSUE_WORD} 24",
    f"I{ISSUE_WORD[1:]} 11: a", f"{ISSUE_WORD} 24.6", f"{ISSUE_WORD} 11's",
    f"{ISSUE_WORD}s 11 and 12", f"(#{11})", f"{ISSUE_WORD} #7"])
def test_the_citation_patterns_catch_every_form(line):
    assert OUTSIDE_DOCUMENTS.search(line) or ISSUE_NUMBERS.search(line), line


@pytest.mark.parametrize("line", ["PLOT_STYLE = {", "LAYER_ORDER", '"#000000"', "issued 3 times",
                                  "the spec sheet"])
def test_the_citation_patterns_spare_ordinary_text(line):
    assert not (OUTSIDE_DOCUMENTS.search(line) or ISSUE_NUMBERS.search(line)), line
