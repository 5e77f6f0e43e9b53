"""The ``template`` reading's settled phase, measured: decisions each stored run took at eps 0.1.

The reading's 7,000 episodes per run were chosen (``template.TEMPLATE_EPISODES``) so that, by a
projection from the episode lengths of random and of learned policies, at least as many decisions
as the annealing took (``exploration_decisions``, 10,000) follow at ``epsilon_end`` in every case.
This script checks that promise on the stored runs instead of the projection: per case, how many
runs meet it, and the median and fewest decisions at epsilon 0.1
(``template.template_settled_decisions`` over result.json's ``decisions``). A run that falls short
stays in the study: the definition is not changed after its data exist.

Writes ``data/readings/template/settled.csv`` and REPORT.md's appendix "Template: the settled
phase" (``docs/report/template.md``).

    python replication/template_settled.py [--data DIR]
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import statistics
import sys
from pathlib import Path

from shipcolav import paths, readings
from shipcolav.readings import template
from shipcolav.report import sections
from shipcolav.runs import atomic, results
from shipcolav.runs.run_config import DQNConfig
from shipcolav.sim.cases import CASE_NAMES

READING = "template"
CSV_NAME = "settled.csv"
MARKERS = ("<!-- template_settled: begin (written by replication/template_settled.py) -->",
           "<!-- template_settled: end -->")


def settled_rows(root: Path) -> list[dict[str, object]]:
    """One row per stored run of the reading under results root ``root``: case, method, level,
    seed, decisions, decisions at epsilon_end, and whether they reach ``exploration_decisions``."""
    rows = []
    runs = readings.results_root(READING, root) / "runs"
    for result_path in sorted(runs.glob(f"*/*/layers=*/seed=*/{results.RESULT_FILE}")):
        run = result_path.parent
        config = json.loads((run / results.CONFIG_FILE).read_text(encoding="utf-8"))["config"]
        cfg = DQNConfig.from_dict(config)
        decisions = int(json.loads(result_path.read_text(encoding="utf-8"))["decisions"])
        settled = template.template_settled_decisions(decisions, config)
        rows.append({"case": cfg.case, "method": cfg.method, "level": cfg.level,
                     "seed": cfg.seed, "decisions": decisions, "settled": settled,
                     "meets": settled >= cfg.exploration_decisions})
    return rows


def csv_text(rows: list[dict[str, object]]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fieldnames=["case", "method", "level", "seed", "decisions",
                                             "settled", "meets"], lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def section(rows: list[dict[str, object]]) -> str:
    """The appendix's section: per case, runs, runs meeting the promise, median and fewest."""
    promise = readings.READINGS[READING].dqn["exploration_decisions"]
    lines = [
        "## Template: the settled phase, measured on the stored runs",
        "",
        f"The `template` reading's episode count was projected to leave at least {promise:,} "
        "decisions at epsilon 0.1 in every case (`template.TEMPLATE_EPISODES`). Measured on the "
        "stored runs (result.json's decisions past the random phase and the annealing; "
        "`replication/template_settled.py`, per run in "
        f"`data/readings/{READING}/{CSV_NAME}`):",
        "",
        "| case | runs | meet the promise | median decisions at epsilon 0.1 | fewest |",
        "|---|---|---|---|---|",
    ]
    for case in CASE_NAMES:
        settled = [int(r["settled"]) for r in rows if r["case"] == case]
        if not settled:
            lines.append(f"| {case} | 0 | - | - | - |")
            continue
        meets = sum(bool(r["meets"]) for r in rows if r["case"] == case)
        lines.append(f"| {case} | {len(settled)} | {meets} | {statistics.median(settled):,.0f} "
                     f"| {min(settled):,} |")
    short = sum(not r["meets"] for r in rows)
    lines += ["", f"{short} of {len(rows)} stored runs fall short of the projection. They stay "
              "in the study: the definition is not changed after its data exist, and a longer "
              "run would be another reading."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data", type=Path, default=paths.PAPER_DATA,
                        help=f"results root (default {paths.PAPER_DATA})")
    args = parser.parse_args(argv)
    rows = settled_rows(args.data)
    if not rows:
        sys.exit(f"template_settled: no stored {READING} run under "
                 f"{readings.results_root(READING, args.data)}")
    atomic.atomic_write_text(readings.results_root(READING, args.data) / CSV_NAME,
                              csv_text(rows))
    sections.update_page("template", section(rows), MARKERS)
    print(f"template_settled: {len(rows)} runs, {sum(not r['meets'] for r in rows)} short")


if __name__ == "__main__":
    main()
