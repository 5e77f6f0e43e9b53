"""The machine check (docs/record/machine_check.md): the ``bf16`` reading's 410 runs retrained
on an AMD EPYC with AVX512-BF16 and without AMX, its transfer lines from the stored ``bf16`` base
network (made on the Xeon), so that only the CPU differs; compared with ``bf16`` by the
noise-calibrated rule once complete.

The runner refuses, in one line, a CPU of any other kind: AMX-BF16 (the kernels that made
``bf16``), no AVX512-BF16, or an emulated one (``provenance.EMULATION_VARIABLES`` set). It is the
grid's (resumable: a complete run with the expected hash is skipped).

    python -m shipcolav.study.machine_check --jobs 2
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from shipcolav import paths
from shipcolav.runs import provenance

READING = "bf16"
NAME = "avx512-bf16"
OUT = paths.PAPER_DATA / "machine_check" / NAME
"""Where the check's runs go (runs/, grid.json)."""
BASE = paths.PAPER_DATA / "readings" / READING / "base" / "model.pt"
"""The stored base network of ``bf16`` every transfer run starts from."""
REQUIRED = "avx512_bf16"
REFUSED = "amx_bf16"


def refusal(cpu: Mapping[str, Any] | None = None,
            environ: Mapping[str, str] | None = None) -> str | None:
    """Why this machine cannot train the check (one line), or None when it can."""
    cpu = provenance.cpu_info() if cpu is None else cpu
    flags = set(cpu.get("flags", ()))
    label = provenance.cpu_label(cpu)
    if REFUSED in flags:
        return (f"this CPU ({label}) has AMX-BF16, the kernels that made the bf16 reading: the "
                "check needs an AMD EPYC with AVX512-BF16 and no AMX")
    if REQUIRED not in flags:
        return (f"this CPU ({label}) has no AVX512-BF16: the check needs an AMD EPYC with "
                "AVX512-BF16 and no AMX")
    emulated = provenance.emulated(environ)
    if emulated:
        return f"{' and '.join(emulated)} set: the check runs on the CPU's own kernels"
    return None


def grid_args(jobs: int | None, out: Path = OUT, base: Path = BASE) -> Any:
    """The check's grid: ``python -m shipcolav grid --profile paper --reading bf16 --out OUT
    --base BASE [--jobs N]``."""
    from shipcolav.study.grid_command import GridArgs

    return GridArgs(profile="paper", reading=READING, out=str(out), base=str(base), jobs=jobs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=None, help="runs at once (default: cores)")
    args = parser.parse_args(argv)
    why = refusal()
    if why is not None:
        print(f"error: {why}", file=sys.stderr)
        return 2
    from shipcolav.study import grid_command

    return grid_command.run(grid_args(args.jobs))


if __name__ == "__main__":
    raise SystemExit(main())
