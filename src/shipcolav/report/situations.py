"""A set of encounter situations drawn and tabulated: the panels of Imazu's figure and the columns
of its table (``replication/imazu.py``), for Imazu's 22 or any set of cases with their scripted
checks (``shipcolav.sim.case_checks.case_row``; the generated ones: ``generated_set``).

A panel draws a situation as Fig. 4 draws the paper's cases: start positions and courses, the
circle R, the target ships' paths, the scripted escape's path where there is one.
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib.pyplot as plt
from matplotlib.patches import Circle

from shipcolav.report import plotting
from shipcolav.sim import case_checks, config
from shipcolav.sim.scenarios import Case

NM = config.NM
HALF_VIEW = 8.0  # nm around the meeting point
COLOURS = ("#1a9641", "#7570b3", "#d95f02")
COLUMNS = 6
SHORT = {"head-on": "H", "crossing give-way": "GW", "crossing stand-on": "SO",
         "overtaking": "OT", "overtaken": "OD", "past and clear": "C", None: "-"}
UNAVOIDABLE = {True: "yes", False: "no", None: "undecided"}

CHECK_HEADERS = ["judged", "agree", "keep course", "meets every ship", "escape", "rules",
                 "unavoidable"]
"""The columns of the scripted checks, after the intended types (``check_cells``)."""


def types(names: list[str | None]) -> str:
    """Encounter types in short (H GW SO OT)."""
    return " ".join(SHORT[t] for t in names)


def check_cells(row: dict[str, Any]) -> list[str]:
    """A row's scripted checks, as ``CHECK_HEADERS`` names them."""
    return [types(row["judged"]), "yes" if row["types_agree"] else "NO", row["keep_course"],
            "yes" if row["meets_every_ship"] else "NO", row["escape"] or "none found",
            {None: "-", True: "follows", False: "breaks"}[row["escape_follows_rules"]],
            UNAVOIDABLE[row["every_sequence_fails"]]]


def nearest(case: Case) -> float:
    """The range [nm] from the own ship's start to the nearest target ship's start."""
    return min(math.dist(case.own_start[:2], (ts.x, ts.y)) for ts in case.target_ships) / NM


def summary(rows: list[dict[str, Any]], intended: str = "intended") -> str:
    """The sentence under a table: how many agree, collide, escape following or breaking the
    rules, and how many none of the escapes leaves (and how many of those are proven)."""
    agree = sum(r["types_agree"] for r in rows)
    collide = sum(r["keep_course"] == "collision" for r in rows)
    follows = sum(r["escape_follows_rules"] is True for r in rows)
    breaks = sum(r["escape_follows_rules"] is False for r in rows)
    none = sum(r["escape"] is None for r in rows)
    proven = sum(r["every_sequence_fails"] is True for r in rows)
    return (f"Judged types agree with the {intended} ones in {agree} of {len(rows)} "
            f"situations; keeping course collides in {collide}. A scripted manoeuvre reaches the "
            f"waypoint following the rules in {follows}, only by breaking a rule in {breaks}, and "
            f"none of `case_checks.ESCAPES` reaches it in {none} (of which the exhaustive search "
            f"proves {proven} unavoidable: every sequence of actions collides or fails). These "
            "situations are reported as they are, not bent to fit.")


def panel(ax: Any, case: Case, row: dict[str, Any], played: case_checks.Played | None,
          half_view: float = HALF_VIEW, south: float | None = None) -> None:
    """One situation: start positions, courses, R, the target ships' paths, the escape's path
    (``played``, the escape's episode). The view spans ``half_view`` nm either side of the origin
    and north of it, and ``south`` nm south (default: just below R around the own ship's start)."""
    ox, oy, _ = case.own_start
    ax.add_patch(Circle((oy / NM, ox / NM), config.COLREG_R / NM, fill=False, ls="--",
                        color=plotting.rgb(config.COLOUR_R), lw=0.8))
    ax.plot([oy / NM, case.waypoint[1] / NM], [ox / NM, case.waypoint[0] / NM], color="0.6",
            lw=0.8, ls=":")
    ax.plot(case.waypoint[1] / NM, case.waypoint[0] / NM, "*", color="black", ms=7)
    ax.annotate("", xy=(oy / NM, ox / NM + 2.0), xytext=(oy / NM, ox / NM),
                arrowprops=dict(arrowstyle="-|>", color="black", lw=1.4, mutation_scale=9))
    for ts, colour in zip(case.target_ships, COLOURS, strict=False):
        span = 2 * config.IMAZU_DISTANCE
        end = (ts.x + span * math.cos(ts.course), ts.y + span * math.sin(ts.course))
        ax.plot([ts.y / NM, end[1] / NM], [ts.x / NM, end[0] / NM], color=colour, lw=0.8,
                alpha=0.6)
        ax.annotate("", xy=(ts.y / NM + 2.0 * math.sin(ts.course),
                            ts.x / NM + 2.0 * math.cos(ts.course)),
                    xytext=(ts.y / NM, ts.x / NM),
                    arrowprops=dict(arrowstyle="-|>", color=colour, lw=1.4, mutation_scale=9))
    if played is not None:
        track = played.path
        ax.plot([p[1] / NM for p in track], [p[0] / NM for p in track], color="black", lw=1.2,
                ls="-" if not played.violated else "--")
    verdict = {None: "no escape found", True: "escape follows rules",
               False: "escape breaks a rule"}[row["escape_follows_rules"]]
    if row["every_sequence_fails"] is True:
        verdict = "unavoidable (every sequence fails)"
    ax.set_title(f"{case.label}: {types(row['judged'])}\n{verdict}", fontsize=8)
    ax.set_xlim(-half_view, half_view)
    if south is None:
        south = config.IMAZU_DISTANCE / NM + config.COLREG_R / NM + 0.3
    ax.set_ylim(-south, half_view)
    ax.set_aspect("equal")
    ax.tick_params(labelsize=6)


def figure(situations: list[tuple[Case, dict[str, Any], case_checks.Played | None]], title: str,
           **view: float) -> Any:
    """Every situation (case, its checks' row, its escape's episode) in panels, ``COLUMNS`` to a
    row, the legend in the last cell (east right, north up, in nm); ``view``: ``panel``'s."""
    n = len(situations)
    rows = -(-(n + 1) // COLUMNS)
    fig, axes = plt.subplots(rows, COLUMNS, figsize=(15, 3.2 * rows), constrained_layout=True,
                             squeeze=False)
    for ax, (case, row, played) in zip(axes.flat, situations, strict=False):
        panel(ax, case, row, played, **view)
    for ax in axes.flat[n:]:
        ax.axis("off")
    for ax in axes[:, 0]:
        ax.set_ylabel("nm north", fontsize=7)
    for column in range(min(n, COLUMNS)):
        axes[(n - 1 - column) // COLUMNS, column].set_xlabel("nm east", fontsize=7)
    legend = axes.flat[-1]
    legend.plot([], [], color="black", lw=1.2, label="escape, following the rules")
    legend.plot([], [], color="black", lw=1.2, ls="--", label="escape, breaking a rule")
    legend.plot([], [], ls="--", color=plotting.rgb(config.COLOUR_R), label="R = 5 nm at start")
    legend.plot([], [], "*", color="black", label="waypoint")
    for i, colour in enumerate(COLOURS, start=1):
        legend.plot([], [], color=colour, label=f"target ship {i}")
    legend.legend(loc="center", fontsize=8, frameon=False)
    fig.suptitle(title, fontsize=11)
    return fig
