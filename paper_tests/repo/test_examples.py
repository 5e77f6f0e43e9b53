"""Every example of the README and of the guide (docs/guide/) runs, at smoke size, so none can go
stale: each ```python block, and each shell command (```bash/```sh/```console blocks, ``$ ``
prompts, indented blocks that start with a command).

A command runs in a scratch workspace (``data``, ``examples`` and ``replication`` linked in,
figures into the workspace), never into the committed results. ``SMOKE`` names, for every command
the docs show, the form that runs here: the command itself when it is already small or only
prints, else its smoke form with the reason. A command the table does not name fails
``test_every_command_of_the_docs_has_a_smoke_form``, so a new example cannot escape; an entry no
page shows any more fails too. A form two pages show runs once.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

from shipcolav import paths

REPO = paths.REPO_ROOT
PAGES = [REPO / "README.md", *sorted((REPO / "docs" / "guide").glob("*.md"))]
SHELL = {"bash", "sh", "console", "shell"}
CHECKED_AS_DATA = {"toml": tomllib.loads}
"""Fenced blocks that are not commands but data: each must parse."""
COMMAND_START = re.compile(r"(\$ |python |\.venv/bin/python |bash )")
"""An indented block is a shell example when its first line starts like this (others show
output)."""


@dataclass(frozen=True)
class Smoke:
    """How one command of the docs runs here: ``command`` (``AS_IS``: itself) and why."""

    command: str
    why: str = ""
    ok: tuple[int, ...] = (0,)


AS_IS = Smoke("")
SCRATCH_SMOKE = ("SHIPCOLAV_DATA={cwd}/smoke_root/smoke SHIPCOLAV_FIGURES={cwd}/figures "
                 "bash {repo}/run_all.sh --profile smoke --jobs 1")
ONE_TEST = "PYTEST_ADDOPTS='-p no:cacheprovider -k test_the_slug_is_github_s'"
TRAIN_SMALL = "--episodes 400 -> --episodes 2: 400 episodes take minutes"
VERIFY_CODES = (0, 3)
"""verify exits 3 when no run differs but some cannot repeat on this CPU kind (its --help)."""

SMOKE: dict[str, Smoke] = {
    # run_all.sh: the paper profile regenerates everything (tens of minutes), --fresh retrains
    # the study (a day), --tests would run this test inside itself
    "bash run_all.sh": Smoke(SCRATCH_SMOKE, "the paper profile -> the smoke profile, on a copy of "
                             "its stored runs (data/smoke), into the workspace"),
    "bash run_all.sh --profile quick": Smoke(SCRATCH_SMOKE, "quick (82 runs) -> smoke"),
    "bash run_all.sh --fresh DIR": Smoke("bash {repo}/run_all.sh --fresh fresh --profile smoke "
                                         "--jobs 1", "the paper profile -> smoke (41 tiny runs)"),
    "bash run_all.sh --fresh DIR --profile smoke": Smoke("bash {repo}/run_all.sh --fresh fresh "
                                                         "--profile smoke --jobs 1", "DIR named"),
    "bash run_all.sh --tests": Smoke(f"{ONE_TEST} bash {{repo}}/run_all.sh --tests",
                                     "the whole suite -> one test of it (the suite runs this one)"),
    "bash run_all.sh --tests --fast": Smoke(f"{ONE_TEST} bash {{repo}}/run_all.sh --tests --fast",
                                            "one test of the fast selection"),
    ".venv/bin/python -m pytest paper_tests": Smoke(
        f"{ONE_TEST} python -m pytest {{repo}}/paper_tests -q", "one test of the suite"),
    ".venv/bin/python replication/fig7.py": AS_IS,
    # verify: minutes to hours of retraining the paper's runs -> the stored smoke runs
    ".venv/bin/python -m shipcolav verify --sample 5": Smoke(
        "python -m shipcolav verify --sample 1 --data data/smoke", "one stored smoke run",
        VERIFY_CODES),
    ".venv/bin/python -m shipcolav verify --sample 5 [--seed S] [--reading NAME]": Smoke(
        "python -m shipcolav verify --sample 1 --seed 3 --reading reference --data data/smoke",
        "the options filled in, one smoke run", VERIFY_CODES),
    ".venv/bin/python -m shipcolav verify --reading template --sample 2 --seed 7": Smoke(
        "python -m shipcolav verify --reading reference --sample 1 --seed 7 --data data/smoke",
        "one smoke run (a template run takes minutes)", VERIFY_CODES),
    ".venv/bin/python -m shipcolav verify --against DIR": Smoke(
        "python -m shipcolav verify --against data/smoke --data data/smoke",
        "DIR: the stored smoke runs against themselves"),
    ".venv/bin/python -m shipcolav verify --lines 2": Smoke(
        "python -m shipcolav verify --lines 1 --data data/smoke --jobs 1", "52 min of retraining "
        "-> one stored smoke line (one seed: not decided, with nothing to test)"),
    ".venv/bin/python -m shipcolav verify --claim 5.1.1-e.case2 --long": Smoke(
        "python -m shipcolav verify --claim 5.1.1-e.case2 --data data/smoke --jobs 1",
        "the claim's 20 runs (over an hour) -> its 2 stored smoke runs"),
    # training and evaluating
    ".venv/bin/python -m shipcolav train --case base --seed 0 --episodes 400 --out runs": Smoke(
        "python -m shipcolav train --case base --seed 0 --episodes 2 --out runs --no-progress",
        TRAIN_SMALL),
    ".venv/bin/python -m shipcolav train --case case4 --seed 0 --episodes 400 --out runs "
    "--from-checkpoint data/base/model.pt --method feature-extraction --layers 2": Smoke(
        "python -m shipcolav train --case case4 --seed 0 --episodes 2 --out runs --no-progress "
        "--from-checkpoint data/base/model.pt --method feature-extraction --layers 2", TRAIN_SMALL),
    ".venv/bin/python -m shipcolav train --case examples/my_case.toml --episodes 400 --out runs":
        Smoke("python -m shipcolav train --case examples/my_case.toml --episodes 2 --out runs "
              "--no-progress", TRAIN_SMALL),
    ".venv/bin/python -m shipcolav train --case imazu-05 --episodes 400 --out runs "
    "--from-checkpoint data/base/model.pt --method finetune --layers 3": Smoke(
        "python -m shipcolav train --case imazu-05 --episodes 2 --out runs --no-progress "
        "--from-checkpoint data/base/model.pt --method finetune --layers 3", TRAIN_SMALL),
    "python -m shipcolav train --case examples/my_case.toml --episodes 3 --out my_runs": AS_IS,
    "python -m shipcolav train --case examples/my_case.toml --episodes 3 --out my_runs "
    "--method finetune --layers 3 --from-checkpoint data/base/model.pt": AS_IS,
    ".venv/bin/python -m shipcolav evaluate --model data/base/model.pt --case base --episodes 1 "
    "--out base_eval.json": AS_IS,
    ".venv/bin/python -m shipcolav cases": AS_IS,
    # grids: the quick profile trains 82 runs, a reading's grid writes into data/readings
    ".venv/bin/python -m shipcolav grid --profile quick --jobs 2": Smoke(
        "python -m shipcolav grid --profile smoke --cases base --jobs 1 --out grid",
        "quick -> the smoke profile's base runs, into the workspace"),
    ".venv/bin/python -m shipcolav grid --reading head-on": Smoke(
        "python -m shipcolav grid --reading head-on --profile smoke --cases base --jobs 1 "
        "--out head-on", "the smoke profile's base runs of the reading, into the workspace"),
    ".venv/bin/python -m shipcolav grid --profile quick --set learning_rate=3e-4 double_dqn=true "
    "--out /tmp/lr_grid": Smoke(
        "python -m shipcolav grid --profile smoke --cases base --jobs 1 "
        "--set learning_rate=3e-4 double_dqn=true --out lr_grid", "quick -> smoke's base runs"),
    # watching: a window -> a saved episode (no display here)
    ".venv/bin/python -m shipcolav watch --rollout data/base/greedy.json": Smoke(
        "python -m shipcolav watch --rollout data/base/greedy.json --save base.gif --no-progress",
        "no display: saved instead"),
    ".venv/bin/python -m shipcolav watch --rollout data/base/greedy.json --save base.gif": Smoke(
        "python -m shipcolav watch --rollout data/base/greedy.json --save base.gif --no-progress",
        "no progress bar"),
    ".venv/bin/python -m shipcolav watch --rollout "
    "data/runs/case4/finetune/layers=3/seed=0/greedy.json --fps 5": Smoke(
        "python -m shipcolav watch --rollout data/runs/case4/finetune/layers=3/seed=0/greedy.json "
        "--fps 5 --save case4.gif --no-progress", "no display: saved instead"),
    ".venv/bin/python -m shipcolav watch --model data/base/model.pt --case case4": Smoke(
        "python -m shipcolav watch --model data/base/model.pt --case case4 --save case4.gif "
        "--no-progress", "no display: saved instead"),
    ".venv/bin/python -m shipcolav watch --model data/base/model.pt --case case2 --reading "
    "head-on": Smoke("python -m shipcolav watch --model data/base/model.pt --case case2 --reading "
                     "head-on --save case2.gif --no-progress", "no display: saved instead"),
    "python -m shipcolav watch --model my_runs/runs/port-crossing/finetune/layers=3/seed=0/"
    "model.pt --save port-crossing.gif": AS_IS,
    # cases and the similarity study
    "python -m shipcolav cases generate --n 20 --seed 1 --out my_cases": Smoke(
        "python -m shipcolav cases generate --n 2 --seed 1 --out my_cases", "--n 20 -> --n 2"),
    "python -m shipcolav study similarity --cases my_cases/*.toml --seeds 1-5 --precision fp32 "
    "--out my_study --jobs 2": Smoke(
        "python -m shipcolav study similarity --cases my_cases/*.toml --seeds 1 --episodes 2 "
        "--precision fp32 --out my_study --jobs 1", "five seeds of 400 episodes -> one of 2"),
    "python -m shipcolav study similarity --cases imazu-01 imazu-02 ... imazu-22 --seeds 1-5 "
    "--precision bf16 --out data/imazu": Smoke(
        "python -m shipcolav study similarity --cases imazu-01 imazu-02 --seeds 1 --episodes 2 "
        "--precision fp32 --out imazu --jobs 1", "the registered study (660 bf16 runs, stored "
        "in data/imazu) -> two of its situations, one seed of 2 episodes in fp32 (any CPU), "
        "into the workspace"),
    "python -m shipcolav study population --jobs 2": Smoke(
        "python -m shipcolav study population --status", "the registered population study "
        "(2,430 bf16 runs, hours) -> its --status: the runs in, their CPU kind and whether this "
        "CPU may train the rest; the similarity commands above train its code at smoke size"),
    # the registered Imazu study: every run is stored, so it resumes to nothing and writes nothing
    ".venv/bin/python -m shipcolav.study.imazu_study --profile registered --jobs 2": AS_IS,
    ".venv/bin/python -m shipcolav.study.imazu_study --profile cpu_check --jobs 2": AS_IS,
    ".venv/bin/python -m shipcolav.study.imazu_measures": Smoke(
        "python -m shipcolav.study.imazu_measures --out imazu", "an empty root in the workspace: "
        "the stored networks are not committed"),
    ".venv/bin/python -m shipcolav.study.imazu_measures --out data/imazu/cpu_check": Smoke(
        "python -m shipcolav.study.imazu_measures --out imazu/cpu_check", "the same, in the "
        "workspace"),
    ".venv/bin/python replication/imazu_study.py": Smoke(
        "cp {repo}/README.md {repo}/REPORT.md . && python replication/imazu_study.py "
        "--figures figures --report REPORT.md --readme README.md", "rewrites the committed "
        "README.md, REPORT.md and its appendix -> copies of them in the workspace"),
    "python -m shipcolav.study.golden --record": Smoke(
        "python -m shipcolav.study.golden --record --only fp32 --into golden_replays.json",
        "records into the committed data/golden_replays.json -> a file of the workspace; the fp32 "
        "replay only (bf16 needs a bf16 CPU); exit 2 from a checkout with uncommitted changes, "
        "where recording is refused", (0, 2)),
}
"""Every shell command of README.md and docs/guide/, as the page shows it (continuations joined,
comments dropped), -> the form that runs here."""


def blocks(page: Path):
    """(line, language, lines) of each fenced block and each indented block that starts with a
    command (language ``"indented"``)."""
    lines = page.read_text(encoding="utf-8").splitlines()
    i = 0
    while i < len(lines):
        fence = re.match(r"```(\w*)\s*$", lines[i])
        if fence:
            j = i + 1
            while not lines[j].startswith("```"):
                j += 1
            yield i + 1, fence.group(1), lines[i + 1:j]
            i = j + 1
        elif (lines[i].startswith("    ") and (i == 0 or not lines[i - 1].strip())
              and COMMAND_START.match(lines[i][4:])):
            j = i
            while j < len(lines) and (lines[j].startswith("    ") or not lines[j].strip()):
                j += 1
            yield i + 1, "indented", [line[4:] for line in lines[i:j]]
            i = j
        else:
            i += 1


def commands(body: list[str]) -> list[str]:
    """The commands of a shell block: ``$ `` and comments dropped, continuations joined."""
    out, current = [], ""
    for line in body:
        line = re.sub(r"(^|\s+)#.*$", "", re.sub(r"^\$ ", "", line.strip()))
        current += line
        if current.endswith("\\"):
            current = current[:-1].rstrip() + " "
            continue
        if current.strip():
            out.append(" ".join(current.split()))
        current = ""
    return out


def examples(page: Path) -> list[tuple[str, str, object]]:
    """(where, kind, content) of a page's examples, in page order: kind python (the code),
    shell (one command), or a data language of ``CHECKED_AS_DATA``."""
    found = []
    for line, lang, body in blocks(page):
        where = f"{page.relative_to(REPO).as_posix()}:{line}"
        if lang == "python":
            found.append((where, "python", "\n".join(body)))
        elif lang in SHELL or lang == "indented":
            found += [(where, "shell", command) for command in commands(body)]
        else:
            found.append((where, lang, "\n".join(body)))
    return found


def test_every_command_of_the_docs_has_a_smoke_form() -> None:
    shown = {c for page in PAGES for _, kind, c in examples(page) if kind == "shell"}
    missing = sorted(shown - SMOKE.keys())
    assert not missing, ("commands of the docs without a form in SMOKE (add each, as is or with "
                         "its smoke form and why):\n" + "\n".join(missing))
    stale = sorted(SMOKE.keys() - shown)
    assert not stale, "SMOKE names commands no page shows any more:\n" + "\n".join(stale)


def test_every_block_of_the_docs_is_an_example_this_test_knows() -> None:
    unknown = [f"{where}: ```{kind}" for page in PAGES for where, kind, _ in examples(page)
               if kind not in ("python", "shell", *CHECKED_AS_DATA)]
    assert not unknown, ("blocks of the docs in a language this test neither runs nor parses "
                         "(label shell examples bash, Python ones python):\n" + "\n".join(unknown))


def test_the_extraction_reads_prompts_comments_and_continuations() -> None:
    body = ["$ python -m shipcolav cases   # the cases", "# a comment", "bash run_all.sh \\",
            "    --profile smoke"]
    assert commands(body) == ["python -m shipcolav cases", "bash run_all.sh --profile smoke"]


def _workspace(root: Path) -> Path:
    for name in ("data", "examples", "replication"):
        (root / name).symlink_to(REPO / name)
    smoke = root / "smoke_root"
    shutil.copytree(REPO / "data" / "smoke", smoke / "smoke")
    (smoke / "base").symlink_to(REPO / "data" / "base")
    return root


_RAN: dict[str, int] = {}
"""Exit status of each form already run in this session: a command two pages show (README and
reproducing.md share most) runs once."""


def _run(command: str, cwd: Path) -> int:
    if command in _RAN:
        return _RAN[command]
    shown, python = command, sys.executable
    command = command.replace("{repo}", str(REPO)).replace("{cwd}", str(cwd))
    command = re.sub(r"(^|\s)(?:\.venv/bin/)?python(?= )", rf"\g<1>{python}", command)
    env = {**os.environ, "SDL_VIDEODRIVER": "dummy", "OMP_NUM_THREADS": "1",
           "SHIPCOLAV_FIGURES": str(cwd / "figures"), "MPLBACKEND": "Agg"}
    done = subprocess.run(["bash", "-c", command], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=900)
    if done.returncode:
        print(f"{shown}: exit {done.returncode}\n{(done.stdout + done.stderr)[-1500:]}")
    _RAN[shown] = done.returncode
    return done.returncode


@pytest.mark.slow
@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(REPO).as_posix())
def test_every_example_of_the_page_runs(page: Path, tmp_path: Path) -> None:
    """The page's examples in order, in one workspace (a later one may read what an earlier one
    wrote, as a reader following the page would)."""
    found = examples(page)
    if not found:
        pytest.skip(f"{page.name} shows no example")
    uses_run_all = any(kind == "shell" and "run_all.sh" in SMOKE.get(c, AS_IS).command + c
                       for _, kind, c in found)
    if uses_run_all and not (REPO / ".venv" / "bin" / "python").exists():
        pytest.skip("run_all.sh runs in the repository's .venv, and there is none")
    cwd = _workspace(tmp_path)
    before = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain"], capture_output=True,
                            text=True).stdout
    failed = []
    for where, kind, content in found:
        if kind in CHECKED_AS_DATA:
            CHECKED_AS_DATA[kind](content)
            continue
        if kind == "python":
            script = tmp_path / f"example_{where.rsplit(':', 1)[1]}.py"
            script.write_text(content, encoding="utf-8")
            smoke, command = Smoke(""), f"python {script}"
        else:
            if content not in SMOKE:
                failed.append(f"{where}: {content}: no form in SMOKE")
                continue
            smoke = SMOKE[content]
            command = smoke.command or content
        status_of = _run(command, cwd)
        if status_of not in smoke.ok:
            failed.append(f"{where}: {command}: exit {status_of} (its output above)")
    after = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain"], capture_output=True,
                           text=True).stdout
    assert not failed, "examples that fail:\n" + "\n".join(failed)
    assert after == before, "the examples changed the repository's files"
