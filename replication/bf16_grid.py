"""Is bf16 harmless for the study? The ``bf16`` reading's grid against the reference's, cell by
cell, under the criterion pre-registered in docs/guide/performance.md ("When is bf16 harmless?")
before the reading's cases 3 and 4 existed (the bf16 reading's second step):

(a) the base case is equivalent (``replication/bf16_base.py``, ``data/bf16_base.md``);
(b) no claim of version 2 flips between "reproduced" and "not reproduced" (``data/robustness.csv``,
    the reference's column against the ``bf16`` one);
(c) across the 40 transfer cells (case x method x level, 10 seeds each) the cells where bf16 and
    fp32 differ (Welch p < ``study_statistics.ALPHA``, per statistic: per-seed AUC, last-20 %
    reward) are no more than chance gives: the one-sided binomial p of that count at rate ALPHA
    is >= ALPHA.

Writes ``data/bf16_grid.md`` (the verdict, the counts and every cell) and
``figures/bf16_grid.{png,pdf}`` (per cell, bf16 - fp32 with its 95 % CI). A cell the bf16 reading
has not finished is listed as pending and the verdict is "pending"; nothing is averaged over the
seeds that exist. Trains nothing.

    python replication/bf16_grid.py [--figures DIR]
"""

from __future__ import annotations

import csv
import sys
from dataclasses import dataclass
from pathlib import Path

import matplotlib.pyplot as plt
from scipy import stats

from shipcolav import architecture, paths
from shipcolav.analysis import load, robustness, study_statistics
from shipcolav.report import plotting
from shipcolav.report.markdown import table
from shipcolav.sim.cases import TARGET_CASES, case_label

READING = "bf16"
REPORT = paths.PAPER_DATA / "bf16_grid.md"
ROBUSTNESS = paths.PAPER_DATA / "robustness.csv"
BASE_REPORT = paths.PAPER_DATA / "bf16_base.md"
STATISTICS = {"auc": ("AUC (mean reward over all episodes)", study_statistics.auc),
              "final_mean": ("mean reward, last 20 % of episodes", study_statistics.final_mean)}


@dataclass(frozen=True)
class Cell:
    """bf16 - fp32 of one statistic in one (case, method, level) cell (None: still training)."""

    case: str
    method: str
    level: str
    statistic: str
    contrast: study_statistics.Contrast | None

    @property
    def p(self) -> float:
        return self.contrast.p_two_sided() if self.contrast is not None else float("nan")

    @property
    def differs(self) -> bool:
        return self.contrast is not None and self.p < study_statistics.ALPHA


def cells(reference: load.Study, bf16: load.Study) -> list[Cell]:
    """Every cell of every statistic, in case, configuration, statistic order."""
    out = []
    for case in TARGET_CASES:
        for method, level in architecture.CONFIGURATIONS:
            key = (case, method, level)
            for name, (_, statistic) in STATISTICS.items():
                if key not in bf16.curves:
                    out.append(Cell(case, method, level, name, None))
                    continue
                contrast = study_statistics.compare(statistic(bf16.curves[key]),
                                                    statistic(reference.curves[key]))
                out.append(Cell(case, method, level, name, contrast))
    return out


def chance_p(differing: int, tested: int) -> float:
    """One-sided binomial p of ``differing`` or more of ``tested`` cells at rate ALPHA."""
    return float(stats.binomtest(differing, tested, study_statistics.ALPHA,
                                 alternative="greater").pvalue)


def flips(path: Path = ROBUSTNESS) -> tuple[list[str], list[str], int]:
    """Claims flipped between the decided verdicts, flipped to or from inconclusive, and the
    number of claims the bf16 reading has decided (not pending)."""
    with path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows or READING not in rows[0]:
        sys.exit(f"bf16_grid: {path} has no {READING!r} column: run replication/claims.py")
    decided_flips, soft_flips, tested = [], [], 0
    for row in rows:
        a, b = row["reference"], row[READING]
        if b == "pending":
            continue
        tested += 1
        if a != b:
            (decided_flips if {a, b} == robustness.DECIDED else soft_flips).append(
                f"{row['claim_id']} ({a} -> {b})")
    return decided_flips, soft_flips, tested


def base_equivalent(path: Path = BASE_REPORT) -> bool | None:
    """Criterion (a), read from ``data/bf16_base.md`` (None: not written yet)."""
    if not path.exists():
        return None
    rows = [line for line in path.read_text().splitlines() if line.startswith("| mean reward")]
    return bool(rows) and all("| equivalent |" in line for line in rows)


def markdown(all_cells: list[Cell]) -> str:
    pending = sorted({(c.case, c.method, c.level) for c in all_cells if c.contrast is None})
    decided_flips, soft_flips, tested_claims = flips()
    base_ok = base_equivalent()
    lines = [f"The `{READING}` reading's grid against the reference (fp32), cell by cell: bf16 - "
             "fp32 of the seed means, Welch's t. Criterion pre-registered in "
             "docs/guide/performance.md; written by replication/bf16_grid.py.", ""]
    verdicts = {"(a) base case equivalent (data/bf16_base.md)":
                "pending" if base_ok is None else ("yes" if base_ok else "no")}
    verdicts[f"(b) no claim flips between reproduced and not reproduced ({tested_claims} claims "
             "decided)"] = "yes" if not decided_flips else "no: " + ", ".join(decided_flips)
    for name, (label, _) in STATISTICS.items():
        tested = [c for c in all_cells if c.statistic == name and c.contrast is not None]
        differing = sum(c.differs for c in tested)
        p = chance_p(differing, len(tested)) if tested else float("nan")
        ok = "pending" if pending else ("yes" if p >= study_statistics.ALPHA else "no")
        verdicts[f"(c) cells differing in {label}: {differing} of {len(tested)} "
                 f"(binomial p {p:.3g})"] = ok
    answers = list(verdicts.values())
    if pending or "pending" in answers:
        overall = f"pending ({len(pending)} of 40 cells still training)"
    else:
        overall = ("harmless: the other readings may run in bf16, compared with the bf16 reading"
                   if all(a == "yes" for a in answers)
                   else "not harmless: the other readings run in fp32")
    lines += [f"**Verdict: {overall}.**", "",
              table(["criterion", "holds"], verdicts.items())]
    lines += ["", "Claims flipped to or from inconclusive (reported, not counted against): "
              + (", ".join(soft_flips) or "none") + ".", ""]
    by_key: dict[tuple[str, str, str], dict[str, Cell]] = {}
    for c in all_cells:
        by_key.setdefault((c.case, c.method, c.level), {})[c.statistic] = c
    rows = []
    for (case, method, level), row in by_key.items():
        entries = []
        for name in STATISTICS:
            c = row[name]
            if c.contrast is None:
                entries.append("pending")
                continue
            low, high = c.contrast.ci(0.95)
            mark = " **differs**" if c.differs else ""
            entries.append(f"{c.contrast.estimate:+.0f} [{low:+.0f}, {high:+.0f}], "
                           f"{c.p:.2g}{mark}")
        rows.append([case_label(case), architecture.label(method, level), *entries])
    lines += [table(["case", "line", *(f"{label}: bf16 - fp32 [95 % CI], p"
                                       for label, _ in STATISTICS.values())], rows), ""]
    return "\n".join(lines)


def draw(all_cells: list[Cell], figures: Path | None) -> list[Path]:
    fig, axes = plt.subplots(1, len(STATISTICS), sharey=True,
                             figsize=(plotting.WIDTH_DOUBLE, 6.4))
    keys = [(case, m, lv) for case in TARGET_CASES for m, lv in architecture.CONFIGURATIONS]
    by_key = {(c.case, c.method, c.level, c.statistic): c for c in all_cells}
    for ax, (name, (label, _)) in zip(axes, STATISTICS.items(), strict=True):
        ax.axvline(0.0, color="0.5", lw=0.8)
        for y, key in enumerate(keys):
            c = by_key[(*key, name)]
            if c.contrast is None:
                continue
            low, high = c.contrast.ci(0.95)
            colour = f"C{TARGET_CASES.index(key[0])}"
            ax.errorbar(c.contrast.estimate, y, xerr=[[c.contrast.estimate - low],
                                                       [high - c.contrast.estimate]],
                        fmt="o" if not c.differs else "D", color=colour, ms=3, lw=0.9)
        ax.set_title(label, fontsize=8)
        ax.set_xlabel("bf16 - fp32 (reward units), 95 % CI", fontsize=8)
    axes[0].set_yticks(range(len(keys)),
                       [f"{case_label(c)}: {architecture.label(m, lv)}" for c, m, lv in keys],
                       fontsize=6)
    axes[0].invert_yaxis()
    fig.text(0.5, 0.97, "bf16 reading against the reference, per cell (10 seeds each); "
             "diamonds: Welch p < 0.05", ha="center", fontsize=8)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    return plotting.save(fig, "bf16_grid", figures)


def main(argv: list[str] | None = None) -> None:
    args = plotting.arguments(__doc__, data=False).parse_args(argv)
    try:
        reference = load.load_study()
        bf16 = load.load_reading(READING, partial=True)
    except (load.StudyDataError, ValueError) as exc:
        sys.exit(f"bf16_grid: cannot load the runs:\n{exc}")
    all_cells = cells(reference, bf16)
    text = markdown(all_cells)
    tmp = REPORT.with_suffix(".md.tmp")
    tmp.write_text(text)
    tmp.replace(REPORT)
    written = draw(all_cells, args.figures)
    print(text.split("\n\n")[1])
    print(f"wrote {REPORT} and {written[0]}")


if __name__ == "__main__":
    main()
