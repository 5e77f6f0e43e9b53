"""The population study's registration numbers in its document (docs/record/population_study.md):
the power table, the base network's zero-shot returns (table and
``figures/population_zero_shot.png``, generated and Imazu situations apart), written between
``MARKERS`` from ``data/population/registration.json``. ``python -m
shipcolav.study.population_numbers`` computes that file (it runs the base network; this script does
not), before any run of the study.

    python replication/population_registration.py
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from shipcolav import paths
from shipcolav.report import markdown, plotting
from shipcolav.report.sections import update_section
from shipcolav.study import population

MARKERS = ("<!-- population_registration: begin (written by "
           "replication/population_registration.py) -->",
           "<!-- population_registration: end -->")
DOC = paths.REPO_ROOT / population.DOC
FIGURE = "population_zero_shot"


def figure(reg: dict, figures: Path) -> list[Path]:
    zs = reg["zero_shot"]
    fig, ax = plt.subplots(figsize=(7.0, 2.8))
    colours = {"goal": "tab:green", "collision": "tab:red"}
    for y, which in ((1, "generated"), (0, "imazu")):
        rows = [r for r in zs.values() if r["set"] == which]
        jitter = np.random.default_rng(0).uniform(-0.18, 0.18, len(rows))
        for r, j in zip(rows, jitter, strict=True):
            ax.scatter(r["return"], y + j, s=18, color=colours.get(r["outcome"], "tab:grey"),
                       marker="o" if which == "generated" else "^", alpha=0.8)
    ax.set_yticks([0, 1], [f"Imazu ({sum(r['set'] == 'imazu' for r in zs.values())})",
                           f"generated ({sum(r['set'] == 'generated' for r in zs.values())})"])
    ax.set_xlabel("base network's zero-shot return (greedy, fp32 arithmetic)")
    for outcome, colour in colours.items():
        ax.scatter([], [], color=colour, label=outcome)
    ax.scatter([], [], color="tab:grey", label="other (off the chart, timeout)")
    ax.legend(fontsize=7, loc="center", frameon=False)
    ax.set_title("The base network in each situation of the population study, before any run",
                 fontsize=9)
    fig.tight_layout()
    return plotting.save(fig, FIGURE, figures)


def _f(x: float, d: int = 2) -> str:
    return f"{x:.{d}f}"


def section(reg: dict) -> str:
    pw, zs = reg["power"], reg["zero_shot"]
    n_small, n_big = str(len(population.IMAZU)), str(len(reg["situations"]))
    rows = []
    for n in (n_small, n_big):
        p = pw[n]
        rows.append([n, _f(p["sd"]["a"]), _f(p["width95"]["a"]), _f(p["sd"]["b"]),
                     _f(p["width95"]["b"]), _f(p["width90"]["b"]), _f(p["p_a_supported"]),
                     _f(p["p_b_contradicted"]), _f(p["p_b_equivalent_if_zero"])])
    power_table = markdown.table(
        ["situations", "(a) SD", "(a) 95 % width", "(b) SD", "(b) 95 % width",
         "(b) 90 % width", "P((a) supported)", "P((b) contradicted)",
         "P((b) equivalent | no dependence)"], rows)
    spread_rows = []
    for which in ("generated", "imazu"):
        rs = [r for r in zs.values() if r["set"] == which]
        ret = np.array([r["return"] for r in rs])
        counts = {o: sum(r["outcome"] == o for r in rs) for o in ("goal", "collision")}
        spread_rows.append([which, len(rs), counts["goal"], counts["collision"],
                            len(rs) - counts["goal"] - counts["collision"], _f(ret.min(), 0),
                            _f(np.percentile(ret, 25), 0), _f(np.median(ret), 0),
                            _f(np.percentile(ret, 75), 0), _f(ret.max(), 0)])
    spread_table = markdown.table(["set", "situations", "goal", "collision", "other", "min",
                                   "25 %", "median", "75 %", "max"], spread_rows)
    goals = {w: (sum(r["outcome"] == "goal" for r in zs.values() if r["set"] == w),
                 sum(r["set"] == w for r in zs.values())) for w in ("generated", "imazu")}
    share = {w: g / n for w, (g, n) in goals.items()}
    lean = ("more often" if share["generated"] > share["imazu"] else
            "less often" if share["generated"] < share["imazu"] else "as often")
    pairs = [r for r in zs.values() if "stored_bf16_return" in r]
    same = sum(math.isclose(r["return"], r["stored_bf16_return"], abs_tol=1e-6) for r in pairs)
    return "\n".join([
        "### Power (computed before any run)",
        "",
        f"The registered bootstrap ({pw['reps']} resamples, `default_rng({pw['seed']})`), "
        f"drawing {n_small} or {n_big} situations from the Imazu study's {n_small} distinct ones "
        "and then their seeds (`cases_bootstrap.spread`): the spread to expect if the generated "
        "situations vary as Imazu's do. The chances are normal approximations at the Imazu "
        f"study's point estimates over its {n_small} distinct situations, (a) "
        f"{_f(pw['imazu_21']['a'])} and (b) {_f(pw['imazu_21']['b'])}, and for the equivalence "
        f"verdict at a true (b) of 0 (its 90 % interval inside ±{population.EQUIVALENCE_BOUND}).",
        "",
        power_table,
        "",
        "### The base network's zero-shot return in each situation (no run needed)",
        "",
        "The base network's greedy episode, seed 0, computed in fp32 arithmetic on its weights "
        "(the registration is made on a CPU without bf16; the study measures it again in bf16). "
        f"For Imazu's situations it equals the stored bf16 return in {same} of {len(pairs)}.",
        "",
        spread_table,
        "",
        f"The base network reaches the waypoint zero-shot in {goals['generated'][0]} of "
        f"{goals['generated'][1]} generated situations and in {goals['imazu'][0]} of "
        f"{goals['imazu'][1]} of Imazu's: the generated set spans the same range of returns, "
        f"and holds situations the base network solves untrained {lean} than Imazu's.",
        "",
        f"![zero-shot returns](../../figures/{FIGURE}.png)",
    ])


def main() -> int:
    reg = json.loads(population.REGISTRATION.read_text(encoding="utf-8"))
    figure(reg, paths.FIGURES)
    update_section(DOC, section(reg), MARKERS)
    print(f"wrote {paths.FIGURES / FIGURE}.png and {DOC}'s section")
    return 0


if __name__ == "__main__":
    sys.exit(main())
