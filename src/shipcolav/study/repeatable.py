"""Whether a stored run can repeat bit for bit on this machine, and why not (``verify``'s rules,
its module docstring): the libraries' versions, the bf16 kernels, the machine kind of fp32 runs.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from shipcolav.runs import provenance, results
from shipcolav.study import golden

LIBRARIES = ("torch", "numpy", "gymnasium", "pygame")
"""The libraries whose versions must be the run's (config.json's ``versions``)."""

BF16_FLAGS = provenance.BF16_INSTRUCTIONS
ASSUMED_BF16_FLAG = "amx_bf16"
"""The bf16 instructions of a stored bf16 run that records no CPU (module docstring)."""


machine_label = provenance.kind_label
"""A machine kind in words (``provenance.kind_label``)."""


def _record(run: Path) -> dict[str, Any]:
    return json.loads((run / results.CONFIG_FILE).read_text(encoding="utf-8"))


def fp32_repeats_here(flags: set[str]) -> bool:
    """Whether this CPU's fp32 kernels are known to repeat the stored fp32 runs made elsewhere
    (module docstring): no golden replay of its own, and the Intel Xeon's AMX-BF16."""
    return golden.recorded("fp32") is None and ASSUMED_BF16_FLAG in flags



def repeat_obstacle(record: dict[str, Any], flags: set[str], fp32_repeats: bool = True
                    ) -> str | None:
    """Why the run of config.json ``record`` cannot repeat bit for bit here; None if it can.
    ``fp32_repeats`` False: this CPU's fp32 kernels are not known to repeat the committed runs
    (``fp32_repeats_here``), so an fp32 run made on another CPU kind cannot either; one that
    records this machine kind (``machine``) or this CPU (``cpu``) can."""
    from importlib import metadata

    for lib in LIBRARIES:
        made = (record.get("versions") or {}).get(lib)
        try:
            here = metadata.version(lib)
        except metadata.PackageNotFoundError:
            here = None
        if made is not None and made != here:
            return f"trained with {lib} {made}, this is {lib} {here}"
    cpu = record.get("cpu")
    if record["config"].get("precision", "fp32") != "bf16":
        machine = record.get("machine")
        if machine is not None and machine != provenance.machine_kind():
            return (f"fp32 run made on {machine_label(machine)}; this is "
                    f"{machine_label(provenance.machine_kind())}")
        if fp32_repeats or machine is not None or cpu == provenance.cpu_info():
            return None
        made = provenance.cpu_label(cpu) if cpu is not None else "a CPU it does not record"
        if golden.recorded("fp32") is not None:
            return (f"fp32 run made on {made}; this CPU's fp32 kernels sum otherwise than the "
                    f"committed runs' (its own golden replay is in {golden.FILE.name})")
        return (f"fp32 run made on {made}; this CPU kind "
                f"({machine_label(provenance.machine_kind())}) is not known to repeat it (the "
                "stored fp32 runs repeat on the Intel Xeon with AMX-BF16)")
    if cpu is None:
        needed, source = ASSUMED_BF16_FLAG, "made on the project's AMX-BF16 Xeon (not recorded)"
    else:
        needed = provenance.bf16_kernels(cpu) or ASSUMED_BF16_FLAG
        source = f"made on {cpu.get('model') or 'a CPU'} with {BF16_FLAGS[needed]}"
    if needed in flags:
        return None
    has = [BF16_FLAGS[f] for f in BF16_FLAGS if f in flags]
    return (f"bf16 run {source} needs {BF16_FLAGS[needed]}; this CPU has "
            + (f"{' and '.join(has)} only (other kernels, other rounding)" if has else
               "neither AMX-BF16 nor AVX512-BF16"))
