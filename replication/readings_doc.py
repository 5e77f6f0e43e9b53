"""docs/record/readings.md's generated parts, from the readings' definitions
(``shipcolav.readings``): the table of every reading with what each of its changes sets, and the
``template`` reading's projection (``shipcolav.readings.template``) that its episode count and its
cost rule rest on.
The reasons themselves, change by change, are the page's prose. Needs no results.

Rewrites the blocks between ``MARKERS`` and ``PROJECTION_MARKERS`` in docs/record/readings.md;
``paper_tests/readings/test_readings.py`` checks that they are what this script writes.

    python replication/readings_doc.py
"""

from __future__ import annotations

import re
import sys

from shipcolav import paths, readings
from shipcolav.readings import template
from shipcolav.report import markdown, sections
from shipcolav.sim.cases import TARGET_CASES

PAGE = paths.REPO_ROOT / "docs" / "record" / "readings.md"
MARKERS = ("<!-- readings: begin (written by replication/readings_doc.py) -->",
           "<!-- readings: end -->")
PROJECTION_MARKERS = ("<!-- readings template: begin (written by replication/readings_doc.py) -->",
                      "<!-- readings template: end -->")


def table() -> str:
    """One row per change of every reading, numbered as the page's reasons are."""
    rows = []
    for reading in readings.READINGS.values():
        cases = ", ".join(reading.cases)
        if reading.registered_cases is not None:
            cases += f" (registered: {', '.join(reading.registered_cases)})"
        for number, change in enumerate(reading.changes, start=1):
            first = number == 1
            rows.append([f"`{reading.name}`" if first else "", reading.summary if first else "",
                         f"{number}. {change}", cases if first else "",
                         reading.base if first else "", reading.compare_with if first else ""])
    return markdown.table(["reading", "what it is", "change", "cases it runs", "base network",
                           "compared with"], rows)


def projection() -> str:
    """The sentences of the ``template`` reading's reasons that carry computed numbers."""
    dqn = template.TEMPLATE_DQN
    case4 = template.template_schedule("case4", dqn)
    case4_at_6000 = template.template_schedule("case4", dqn, 6000)
    all_hours = template.template_grid_hours(TARGET_CASES, dqn)
    run_hours = template.template_grid_hours(template.TEMPLATE_CASES, dqn)
    return (
        f"Episode count. Our episodes are the simulator's (median "
        f"{readings.SCHEDULE_DECISIONS_PER_EPISODE} decisions in the reference runs). Uniform "
        f"random episodes are shortest in case 4 "
        f"({template.TEMPLATE_RANDOM_EPISODE_DECISIONS['case4']} decisions; "
        f"{template.TEMPLATE_LEARNED_EPISODE_DECISIONS['case4']} in the last fifth of its "
        f"reference runs), so there the random phase takes ~{case4['random_episodes']:,.0f} "
        f"episodes and the annealing ~{case4['anneal_episodes']:,.0f}: "
        f"{template.TEMPLATE_EPISODES:,} episodes leave ~{case4['settled_decisions']:,.0f} "
        f"decisions at epsilon {dqn['epsilon_end']}, 6,000 would leave "
        f"~{case4_at_6000['settled_decisions']:,.0f}. A case-4 run then takes "
        f"~{case4['gradient_steps']:,.0f} gradient steps.\n\n"
        f"Cost rule. At the measured cost (`TEMPLATE_COST_MS`, under load) the whole grid would "
        f"take ~{all_hours:.1f} h on {template.TEMPLATE_CORES} cores, cases "
        f"{' and '.join(c.removeprefix('case') for c in template.TEMPLATE_CASES)} "
        f"~{run_hours:.1f} h.")


def reasons(name: str, text: str | None = None) -> list[str]:
    """The numbered reasons of reading ``name``'s section of the page (``text``: the page's), one
    string a reason, its lines joined; [] where the page has no such section."""
    text = PAGE.read_text(encoding="utf-8") if text is None else text
    found = re.search(rf"^## `{re.escape(name)}`\n(.*?)(?=^## |\Z)", text, flags=re.M | re.S)
    if found is None:
        return []
    items: list[str] = []
    for line in found.group(1).splitlines():
        if re.match(r"\d+\. ", line):
            items.append(line.split(". ", 1)[1])
        elif items and line.startswith("   "):
            items[-1] += " " + line.strip()
        elif line.strip() and items:  # prose after the list ends it
            break
    return items


def main() -> None:
    sections.update_section(PAGE, table(), MARKERS)
    sections.update_section(PAGE, projection(), PROJECTION_MARKERS)
    print(f"readings: wrote the generated parts of {PAGE.relative_to(paths.REPO_ROOT)}")


if __name__ == "__main__":
    sys.exit(main())
