"""``python -m benchmarks [--quick] [--out DIR] [--only NAME ...]``: every benchmark in one go.

Runs the simulator, learner, peer (Stable-Baselines3), grid, real-runs, memory, variants and
bf16 benchmarks in that order, then writes ``RESULTS.md`` (the machine, library versions, one
table of every figure with its median over the repeats, target and verdict) and ``results.csv``
to ``--out`` (default: this folder), atomically. With the default ``--out`` the table in
``benchmarks/README.md`` is refreshed too. Every ratio is measured within this one run, never
against a stored number. A benchmark that fails becomes an ``<name>/error`` row (exit status 1);
a missed target is a result, not a failure (exit status 0).

Full mode takes several minutes on an idle 2-core machine; ``--quick`` a minute or two (the
figures are then rougher). Timings mean little while anything else runs: RESULTS.md records
the load average before and after.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import io
import os
import platform
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Any

# Before torch or pygame load: one OpenMP thread per process, no display, no pygame banner.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

HERE = Path(__file__).resolve().parent
BENCHMARKS = ("sim", "learner", "peer", "grid", "real_runs", "memory", "variants", "bf16")
CSV_COLUMNS = ("name", "value", "unit", "target", "met", "note")
README_START = "<!-- results:start -->"
README_END = "<!-- results:end -->"
LIBRARIES = ("torch", "numpy", "gymnasium", "pygame", "scipy", "joblib", "stable_baselines3")


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` via a temporary file and ``os.replace`` (all or nothing)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def memory_total() -> str:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                return f"{int(line.split()[1]) / 2**20:.1f} GiB"
    except (OSError, ValueError):
        pass
    return "unknown"


def library_versions() -> dict[str, str]:
    versions = {}
    for name in LIBRARIES:
        try:
            versions[name] = str(importlib.import_module(name).__version__)
        except ImportError:
            versions[name] = "not installed"
    sys.path.insert(0, str(HERE.parent / "src"))
    try:
        import shipcolav

        versions["shipcolav"] = shipcolav.__version__
    except ImportError:
        versions["shipcolav"] = "not importable"
    return versions


def git_commit() -> str:
    try:
        def git(*args: str) -> str:
            return subprocess.run(["git", *args], cwd=HERE.parent, capture_output=True,
                                  text=True, check=True, timeout=10).stdout.strip()

        dirty = " (working tree modified)" if git("status", "--porcelain") else ""
        return git("rev-parse", "--short=12", "HEAD") + dirty
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def machine(load_before: tuple[float, ...]) -> dict[str, str]:
    import torch

    cores = os.cpu_count()
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else cores
    return {
        "CPU": cpu_model(),
        "cores": f"{cores} ({usable} usable by this process)",
        "memory": memory_total(),
        "OS": platform.platform(),
        "Python": platform.python_version(),
        **{name: v for name, v in library_versions().items()},
        "torch threads / oneDNN": f"{torch.get_num_threads()} / "
        f"{'available' if torch.backends.mkldnn.is_available() else 'absent'}",
        "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", ""),
        "commit": git_commit(),
        "load average before (1, 5, 15 min)": ", ".join(f"{x:.2f}" for x in load_before),
    }


def format_value(value: Any) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return str(value)
    if isinstance(value, int):
        return f"{value:,}"
    if abs(value) >= 100:
        return f"{value:,.0f}"
    if abs(value) >= 10:
        return f"{value:.1f}"
    return f"{value:.3f}"


def format_met(met: Any) -> str:
    return {True: "yes", False: "**no**", None: ""}.get(met, str(met))


def table(rows: list[dict[str, Any]]) -> str:
    """The Markdown table of ``rows``."""
    lines = ["| figure | median | unit | target | met | note |", "|---|---:|---|---|---|---|"]
    for r in rows:
        note = str(r.get("note", "")).replace("|", "/")
        lines.append(f"| `{r['name']}` | {format_value(r['value'])} | {r['unit']} | "
                     f"{r['target']} | {format_met(r['met'])} | {note} |")
    return "\n".join(lines)


def results_markdown(rows: list[dict[str, Any]], info: dict[str, str], mode: str,
                     seconds: float) -> str:
    missed = [r["name"] for r in rows if r["met"] is False]
    lines = [
        "# Benchmark results",
        "",
        f"Written by `python -m benchmarks{' --quick' if mode == 'quick' else ''}` "
        f"({mode} mode, {seconds:.0f} s). Every value is the median over the benchmark's "
        "repeats; every ratio was measured within this run. See benchmarks/README.md for what "
        "each figure means.",
        "",
        "## Machine",
        "",
        *(f"- {key}: {value}" for key, value in info.items()),
        "",
        "## Figures",
        "",
        table(rows),
        "",
        f"Targets missed: {', '.join(f'`{m}`' for m in missed) if missed else 'none'}.",
        "",
    ]
    if mode == "quick":
        lines += ["Quick mode: tiny sizes, few repeats; the figures are rough, the grid "
                  "projections especially.", ""]
    return "\n".join(lines)


def results_csv(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_COLUMNS, extrasaction="ignore",
                            lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({**{c: "" for c in CSV_COLUMNS}, **r,
                         "met": "" if r["met"] is None else str(r["met"])})
    return buffer.getvalue()


def refresh_readme(markdown_table: str, header: str) -> None:
    """Replace the table between README_START and README_END in benchmarks/README.md."""
    readme = HERE / "README.md"
    if not readme.exists():
        return
    text = readme.read_text(encoding="utf-8")
    if README_START not in text or README_END not in text:
        return
    before, rest = text.split(README_START, 1)
    _, after = rest.split(README_END, 1)
    atomic_write_text(readme, f"{before}{README_START}\n{header}\n\n{markdown_table}\n"
                      f"{README_END}{after}")


def run_benchmark(name: str, quick: bool) -> list[dict[str, Any]]:
    """Rows of ``benchmarks.<name>.run(quick)``; an ``<name>/error`` row if it raises."""
    try:
        module = importlib.import_module(f"benchmarks.{name}")
        return list(module.run(quick=quick))
    except Exception as exc:  # noqa: BLE001 -- one failing benchmark must not lose the others
        traceback.print_exc()
        return [{"name": f"{name}/error", "value": f"{type(exc).__name__}: {exc}"[:300],
                 "unit": "", "target": "runs", "met": False}]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.split(
        "\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true",
                        help="tiny sizes, under a minute (CI, development); rough figures")
    parser.add_argument("--out", type=Path, default=HERE,
                        help="folder for RESULTS.md and results.csv (default: benchmarks/)")
    parser.add_argument("--only", nargs="+", choices=BENCHMARKS, metavar="NAME",
                        help=f"run only these benchmarks ({', '.join(BENCHMARKS)})")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(HERE.parent / "src"))  # the source tree, installed or not

    mode = "quick" if args.quick else "full"
    load_before = os.getloadavg()
    start = time.perf_counter()
    rows: list[dict[str, Any]] = []
    for name in args.only or BENCHMARKS:
        t0 = time.perf_counter()
        print(f"[benchmarks] {name} ...", file=sys.stderr, flush=True)
        rows += run_benchmark(name, args.quick)
        print(f"[benchmarks] {name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr,
              flush=True)
    seconds = time.perf_counter() - start
    info = machine(load_before)
    info["load average after (1, 5, 15 min)"] = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    if max(load_before[0], os.getloadavg()[0]) > 0.5:
        info["warning"] = ("the machine was busy (load average above 0.5): timings, the 2-job "
                           "scaling and threads_2 above all, are not representative")

    args.out.mkdir(parents=True, exist_ok=True)
    markdown = results_markdown(rows, info, mode, seconds)
    atomic_write_text(args.out / "RESULTS.md", markdown)
    atomic_write_text(args.out / "results.csv", results_csv(rows))
    if args.out.resolve() == HERE and not args.only:
        refresh_readme(table(rows), f"Latest run ({mode} mode, CPU: {info['CPU']}, "
                       f"load before: {info['load average before (1, 5, 15 min)']}):")
    print(table(rows))
    print(f"\nwrote {args.out / 'RESULTS.md'} and {args.out / 'results.csv'} in {seconds:.0f} s")
    return 1 if any(r["name"].endswith("/error") for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
