"""The README's animations: one small GIF per case of the trained own ship's greedy episode in the
gameplay window (Fig. 5), every simulation step that is shown drawn by the environment's renderer.

The episodes are the stored greedy rollouts (``greedy.json``), replayed through the environment
(``shipcolav.sim.rollout``; a replay that does not reproduce its stored outcome and return stops the
script). Which run per case, fixed by configuration rather than by result:

* base: the base network (the baseline of seed 0 in the base case; ``data/base`` is a copy), the
  network every transfer starts from;
* cases 1-4: finetuning 3 conv, seed 0, a transferred network (the paper's subject). Of the two
  candidates we considered, this one and the baseline of seed 0 (Fig. 4's), it is the one whose
  four episodes all show what §4.1 describes: each reaches the waypoint, turning to starboard in
  cases 1-3 and to port in case 4 (the baseline of seed 0 first turns to port in case 1). We chose
  it after looking at both sets of four; seed 0 is the first seed, not the best one.

Three of Imazu's situations, from the similarity study's runs (``data/imazu``,
docs/record/imazu_study.md), fixed by configuration before any of their runs existed: ``imazu-01``
(one target ship, head-on),
``imazu-05`` (two: head-on and a crossing from starboard) and ``imazu-17`` (three: overtaken, from
port and from starboard), one, two and three target ships each with a rule-abiding escape
(data/imazu.md). The network: finetuning 3 conv, seed 1, the study's first seed of the line the
paper's cases show. A results root without the study (every profile but the stored data) has no
``imazu`` folder and gets no Imazu GIFs; a situation whose runs are not there yet is skipped and
said so; a situation whose runs are there but whose rollout is missing or does not replay stops
the script, as for the paper's cases.

One generated situation of the population study (``data/population``,
docs/record/population_study.md), fixed by configuration before any of its runs existed
(``shipcolav.study.population.GIF``): ``generated-s2024-002``, the first generated situation with
three target ships, finetuning 3 conv, seed 1; skipped, and said so, until its run is there.

Frames: ``shipcolav.report.watch.FrameMaker`` at scale 0.75 (672 x 450 px: the scene shrunk with a
box filter, the overlay drawn at that size), every second simulation step (40 s of simulated time)
and always the last, 5 frames per second. Each GIF stays well under 1 MB (a test checks the
committed ones). Every profile trains seed 0 of every configuration, so the runs exist in any
results root; another profile's GIFs go to its own figure folder and show its own (less trained)
networks. A missing or unreproducible rollout is named and the script exits 1.

Writes figures/watch_{case}.gif, figures/watch_imazu-NN.gif and
figures/watch_generated-s2024-002.gif.

    python replication/gifs.py [--data DIR] [--figures DIR]
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from shipcolav.cases import case_files
from shipcolav.report import plotting, watch
from shipcolav.runs import stored_rollout
from shipcolav.runs.results import GREEDY_FILE, run_dir
from shipcolav.sim import rollout
from shipcolav.sim.encounters import builtin_case
from shipcolav.study import population

RUNS = {
    "base": ("baseline", "0", "the base network"),
    "case1": ("finetune", "3", "finetune 3 conv, seed 0"),
    "case2": ("finetune", "3", "finetune 3 conv, seed 0"),
    "case3": ("finetune", "3", "finetune 3 conv, seed 0"),
    "case4": ("finetune", "3", "finetune 3 conv, seed 0"),
}
IMAZU = {
    "imazu-01": ("finetune", "3", "imazu-01: finetune 3 conv, seed 1"),
    "imazu-05": ("finetune", "3", "imazu-05: finetune 3 conv, seed 1"),
    "imazu-17": ("finetune", "3", "imazu-17: finetune 3 conv, seed 1"),
}
IMAZU_SEED = 1
SCALE, EVERY, FPS = 0.75, 2, 5.0


GENERATED_CASE, GENERATED_METHOD, GENERATED_LEVEL, GENERATED_SEED = population.GIF


def greedy_file(data: Path, case: str) -> Path:
    """The rollout animated for ``case`` (a paper's case, one of ``IMAZU`` or the population
    study's generated situation)."""
    if case == GENERATED_CASE:
        return run_dir(data / "population", case, GENERATED_METHOD, GENERATED_LEVEL,
                       GENERATED_SEED) / GREEDY_FILE
    if case in IMAZU:
        method, level, _ = IMAZU[case]
        return run_dir(data / "imazu", case, method, level, IMAZU_SEED) / GREEDY_FILE
    method, level, _ = RUNS[case]
    return run_dir(data, case, method, level, 0) / GREEDY_FILE


def imazu_landed(data: Path) -> list[str]:
    """The situations of ``IMAZU`` whose runs are under ``data/imazu`` (each said when not)."""
    if not (data / "imazu" / "runs").is_dir():
        return []
    found = [case for case in IMAZU if (data / "imazu" / "runs" / case).is_dir()]
    for case in IMAZU:
        if case not in found:
            print(f"gifs: {case}: the study's runs are not in {data / 'imazu'} yet; skipped")
    return found


def frames_of(moments: list[rollout.Moment]) -> list[rollout.Moment]:
    """Every EVERY-th moment from the reset, and the last one."""
    chosen = moments[::EVERY]
    return chosen if chosen[-1] is moments[-1] else [*chosen, moments[-1]]


def main(argv: list[str] | None = None) -> None:
    args = plotting.arguments(__doc__).parse_args(argv)
    data = args.data
    episodes, problems = {}, []
    labels = {case: label for case, (_, _, label) in RUNS.items()}
    labels |= {case: IMAZU[case][2] for case in imazu_landed(data)}
    if greedy_file(data, GENERATED_CASE).parent.is_dir():
        labels[GENERATED_CASE] = f"{GENERATED_CASE}: finetune 3 conv, seed {GENERATED_SEED}"
    elif (data / "population").is_dir():
        print(f"gifs: {GENERATED_CASE}: the population study's run is not in "
              f"{data / 'population'} yet; skipped")
    for case in labels:
        try:
            stored = stored_rollout.read_rollout(greedy_file(data, case), case)
            episodes[case] = stored_rollout.replay(stored)
        except stored_rollout.ReplayError as exc:
            problems.append(str(exc))
    if problems:
        sys.exit("gifs: cannot make them:\n  " + "\n  ".join(problems))
    for case, moments in episodes.items():
        target = args.figures / f"watch_{case}.gif"
        scene = (case_files.load_toml(population.CASES / f"{case}.toml").build()
                 if case == GENERATED_CASE else builtin_case(case))
        make_frame = watch.FrameMaker(scene, labels[case], scale=SCALE)
        start = time.perf_counter()
        count = watch.save(frames_of(moments), make_frame, target, fps=FPS, progress=False)
        last = moments[-1]
        print(f"wrote {target}: {count} frames, {target.stat().st_size / 1024:.0f} KiB, "
              f"{time.perf_counter() - start:.1f} s ({last.outcome}, return {last.reward:.1f})")


if __name__ == "__main__":
    main()
