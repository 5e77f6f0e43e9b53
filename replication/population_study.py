"""The population study's results (docs/record/population_study.md), where people look: the page
``docs/report/population_study.md`` (verdicts of (a) and (b) over every situation by the registered
rule, the Imazu-only and generated-only results beside them, every line's rho, the figure), the
figure ``figures/population_similarity_gain.png`` (each transfer line's gain against its
similarity, generated and Imazu situations marked apart), README's sentence and REPORT's block
(between their ``MARKERS``).

It reads only ``data/population/analysis.json``, which ``python -m shipcolav study population``
writes once its runs are in; it trains and measures nothing. While no run exists the texts say
"not run: 0 of 2430 runs" and no figure is drawn.

    python replication/population_study.py [--analysis FILE] [--page FILE] [--figures DIR]
        [--readme FILE] [--report FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt

from shipcolav import paths
from shipcolav.analysis.cases_bootstrap import DEEP, PRIMARY, TRANSFER_LINES
from shipcolav.report import markdown, plotting
from shipcolav.report.sections import update_section
from shipcolav.runs import atomic
from shipcolav.study import population

README_MARKERS = ("<!-- readme_population_study: begin (written by "
                  "replication/population_study.py) -->", "<!-- readme_population_study: end -->")
REPORT_MARKERS = ("<!-- population_study: begin (written by replication/population_study.py) -->",
                  "<!-- population_study: end -->")
PAGE = paths.REPO_ROOT / "docs" / "report" / "population_study.md"
FIGURE = "population_similarity_gain"
N_RUNS = len(population.names()) * 6 * len(population.SEEDS)
MEASURE_NAMES = {"cka": "CKA at the transferred layer", "zero_shot": "zero-shot return, normalised",
                 "agreement": "action agreement"}
LINE_NAMES = {("finetune", "1"): "finetuning 1 conv (shallow control)",
              ("finetune", "3"): "finetuning 3 conv",
              ("finetune", "4+2fc"): "finetuning 4 conv + 2 fc",
              ("feature_extraction", "3"): "feature extraction 3 conv",
              ("feature_extraction", "4"): "feature extraction 4 conv"}
REGISTRATION = "[docs/record/population_study.md](docs/record/population_study.md)"
REPORT_TITLE = "### A population of generated situations (registered)"
ANSWERS = ("Once complete, this study answers the paper's similarity question: it is trained on "
           f"one CPU kind, over {population.GENERATED} generated situations and Imazu's "
           f"{len(population.IMAZU)} distinct ones, with an "
           "equivalence bound that lets (b) be decided either way. The Imazu study above stays "
           "as registered, its verdicts unchanged.")


def _f(x: float | None, d: int = 2) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    text = f"{x:.{d}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def _est(e: dict[str, Any]) -> str:
    return f"{_f(e['value'])} [{_f(e['low'])}, {_f(e['high'])}]"


def not_run() -> tuple[str, str, str]:
    """The page, README's sentence and (the same) REPORT's sentence while no run exists."""
    page = "\n".join([
        "# The population study: results", "",
        f"**Not run: 0 of {N_RUNS} runs** under `data/population/`. The study is pre-registered "
        "in [../record/population_study.md](../record/population_study.md) (its situations, "
        "lines, measures, hypotheses, equivalence bound and CPU-kind rule fixed before any run). "
        "It needs a CPU with bf16: `python -m shipcolav study population --jobs 2` trains it, "
        "and `python replication/population_study.py` then writes this page from "
        "`data/population/analysis.json`.", ""])
    sentence = (f"The pre-registered similarity study over a population of 81 situations "
                f"({REGISTRATION}) is not run: 0 of {N_RUNS} runs.")
    return page, sentence, sentence


def verdicts(s: dict[str, Any]) -> tuple[str, str]:
    """(a)'s and (b)'s verdicts as the registered rule reads them, or "pending"."""
    if not s["complete"]:
        return "pending", "pending"
    return s["verdicts"]["a"], s["verdicts"]["b"]


def _b_with_90(s: dict[str, Any], measure: str = PRIMARY) -> str:
    b = s["primary"][measure]["b"]
    low90, high90 = s["equivalence"]["b90"][measure]
    return f"{_est(b)}, 90 % [{_f(low90)}, {_f(high90)}]"


def hypotheses_table(s: dict[str, Any]) -> str:
    rows = []
    for measure in s["primary"]:
        st = s["primary"][measure]
        v_a = st["a"]["verdict"] if s["complete"] else "pending"
        v_b = s["equivalence"]["b_verdict"][measure] if s["complete"] else "pending"
        rows.append([MEASURE_NAMES[measure] + (" (primary)" if measure == PRIMARY else ""),
                     _est(st["a"]), v_a, _b_with_90(s, measure), v_b])
    return markdown.table(["measure", "(a) mean deep rho [95 %]", "(a)",
                           "(b) deep less shallow [95 %], 90 %", "(b)"], rows)


def groups_table(s: dict[str, Any]) -> str:
    rows = [["all", len(s["cases"]), len(s["situations"]), _est(s["primary"][PRIMARY]["a"]),
             _est(s["primary"][PRIMARY]["b"])]]
    for name, g in s.get("groups", {}).items():
        st = g["statistics"][PRIMARY]
        rows.append([name, g["cases"], g["measured"], _est(st["a"]), _est(st["b"])])
    return markdown.table(["situations", "registered", "measured", "(a) [95 %]", "(b) [95 %]"],
                          rows)


def rho_table(s: dict[str, Any]) -> str:
    rows = []
    for line in TRANSFER_LINES:
        key = "/".join(line)
        rows.append([LINE_NAMES[line], "deep" if line in DEEP else "shallow",
                     _est(s["primary"][PRIMARY]["rho"][key])])
    return markdown.table(["line", "", f"rho of gain and {MEASURE_NAMES[PRIMARY]} [95 %]"], rows)


def page(s: dict[str, Any]) -> str:
    a, b = verdicts(s)
    state = (f"{s['n_runs']} of {s['n_expected']} runs, {len(s['situations'])} of "
             f"{len(s['cases'])} situations measured")
    return "\n".join([
        "# The population study: results", "",
        "Written by `python replication/population_study.py` from `data/population/analysis.json`"
        f" ({state}). The rule: [../record/population_study.md](../record/population_study.md).",
        "", "## Verdicts", "",
        f"(a), the deep lines' gain rises with similarity: **{a}**. (b), the dependence is "
        f"specific to the transferred depth (equivalence bound ±{s['equivalence']['bound']}): "
        f"**{b}**." + ("" if s["complete"] else " The intervals below are interim."), "",
        hypotheses_table(s), "",
        "## Beside the verdicts (not verdicts)", "",
        "The generated and the Imazu situations alone, the primary measure:", "",
        groups_table(s), "",
        rho_table(s), "",
        f"![gain against similarity](../../figures/{FIGURE}.png)", ""])


def sentence(s: dict[str, Any]) -> str:
    a, b = verdicts(s)
    if not s["complete"]:
        return (f"The pre-registered similarity study over 81 situations ({REGISTRATION}) is "
                f"under way: {s['n_runs']} of {s['n_expected']} runs; its verdicts are pending.")
    r, groups = s["primary"][PRIMARY], s.get("groups", {})
    parts = " and ".join(f"{g['cases']} {name}" for name, g in groups.items())
    return (f"Over a population of {len(s['cases'])} situations ({parts}; "
            f"{REGISTRATION}, trained on one CPU kind), hypothesis (a), that the deep lines' "
            f"gain rises with similarity ({MEASURE_NAMES[PRIMARY]}), is **{a}** (mean rho "
            f"{_est(r['a'])}), and (b), that this is specific to the transferred depth, is "
            f"**{b}** ({_b_with_90(s)}); "
            "[docs/report/population_study.md](docs/report/population_study.md).")


def figure(s: dict[str, Any], figures: Path) -> list[Path]:
    generated = set(dict(population.groups())["generated"])
    fig, axes = plt.subplots(1, len(TRANSFER_LINES), figsize=(3.0 * len(TRANSFER_LINES), 3.2),
                             sharey=True)
    for ax, line in zip(axes, TRANSFER_LINES, strict=True):
        key = "/".join(line)
        for marker, label, pick in (("o", "generated", True), ("^", "Imazu", False)):
            xs, ys = [], []
            for case, row in s["situations"].items():
                x, g = row["similarity"][PRIMARY].get(key), row["gain"].get(key)
                if (case in generated) == pick and x is not None and g is not None:
                    xs.append(x)
                    ys.append(g["value"])
            ax.scatter(xs, ys, marker=marker, s=16, alpha=0.75, label=label)
        ax.axhline(0.0, color="grey", lw=0.6)
        rho = s["primary"][PRIMARY]["rho"][key]
        ax.set_title(f"{LINE_NAMES[line]}\nrho {_est(rho)}", fontsize=8)
        ax.set_xlabel(MEASURE_NAMES[PRIMARY], fontsize=8)
    axes[0].set_ylabel("gain over the baseline (AUC)")
    axes[0].legend(fontsize=7, frameon=False)
    fig.suptitle("Population study: each line's gain against the situation's similarity to the "
                 "base case (generated and Imazu situations marked apart)", fontsize=9)
    fig.tight_layout()
    return plotting.save(fig, FIGURE, figures)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--analysis", type=Path, default=population.ROOT / "analysis.json")
    parser.add_argument("--page", type=Path, default=PAGE)
    parser.add_argument("--figures", type=Path, default=paths.FIGURES)
    parser.add_argument("--readme", type=Path, default=paths.REPO_ROOT / "README.md")
    parser.add_argument("--report", type=Path, default=paths.REPORT)
    args = parser.parse_args(argv)
    summary = (json.loads(args.analysis.read_text(encoding="utf-8"))
               if args.analysis.exists() else None)
    if summary is None or summary["n_runs"] == 0:
        text, readme, _ = not_run()
        figure_line = ""
    else:
        text, readme = page(summary), sentence(summary)
        figure(summary, args.figures)
        figure_line = f"\n\n![Gain against similarity over the population](figures/{FIGURE}.png)"
    report = (f"{REPORT_TITLE}\n\n{readme} Its results page: "
              "[docs/report/population_study.md](docs/report/population_study.md). "
              f"{ANSWERS}{figure_line}")
    args.page.parent.mkdir(parents=True, exist_ok=True)
    atomic.atomic_write_text(args.page, text)
    update_section(args.readme, readme, README_MARKERS)
    update_section(args.report, report, REPORT_MARKERS)
    print(f"wrote {args.page}, README's and REPORT's population sentences")
    return 0


if __name__ == "__main__":
    sys.exit(main())
