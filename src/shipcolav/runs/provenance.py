"""Provenance: what a run's config.json records of the code and the machine that made it, the
shipcolav version, the git commit (and whether the tree was dirty), the versions of Python and of
the libraries that matter, the CPU's model and instruction sets (``cpu``), and, since runs are
compared across CPUs, its kind (``machine``: vendor, family, model, stepping and the instruction
sets torch's kernels effectively run on, after ``ONEDNN_MAX_CPU_ISA`` and
``ATEN_CPU_CAPABILITY``).
"""

from __future__ import annotations

import os
import platform
import subprocess
from collections.abc import Mapping
from importlib import metadata
from pathlib import Path
from typing import Any

_LIBRARIES = ("torch", "numpy", "gymnasium", "pygame")


def git_commit() -> tuple[str | None, bool | None]:
    """(commit, dirty) of the git checkout holding this package, or (None, None) outside one."""
    here = Path(__file__).resolve().parent

    def git(*args: str) -> str | None:
        try:
            done = subprocess.run(
                ["git", "-C", str(here), *args], capture_output=True, text=True, timeout=10,
                check=False,
            )
        except (OSError, subprocess.SubprocessError):
            return None
        return done.stdout.strip() if done.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit is None:
        return None, None
    status = git("status", "--porcelain", "--untracked-files=no")
    return commit, (bool(status) if status is not None else None)


def environment_info() -> dict[str, Any]:
    """shipcolav version, git commit and the versions of Python and the libraries that matter."""
    from shipcolav import __version__

    versions = {"python": platform.python_version()}
    for lib in _LIBRARIES:
        try:
            versions[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            versions[lib] = None
    commit, dirty = git_commit()
    return {
        "shipcolav_version": __version__,
        "git_commit": commit,
        "git_dirty": dirty,
        "versions": versions,
        "cpu": cpu_info(),
        "machine": machine_kind(),
    }


CPU_FLAGS = ("avx2", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16")
"""The instruction sets that choose torch's CPU kernels (``cpu_info``): a run repeats bit for bit
only on kernels of the same kind (``shipcolav.study.verify``)."""


BF16_INSTRUCTIONS = {"amx_bf16": "AMX-BF16", "avx512_bf16": "AVX512-BF16"}
"""The bf16 instructions oneDNN's kernels use, in its order of preference (flag -> name): a bf16
run repeats bit for bit only where its kernels do."""


def bf16_kernels(cpu: Mapping[str, Any] | None) -> str | None:
    """The flag of ``BF16_INSTRUCTIONS`` whose kernels a CPU recorded by ``cpu_info`` runs bf16
    on (AMX-BF16 before AVX512-BF16), or None: none, or no CPU recorded."""
    flags = () if cpu is None else cpu.get("flags", ())
    return next((flag for flag in BF16_INSTRUCTIONS if flag in flags), None)


def cpu_label(cpu: Mapping[str, Any] | None) -> str:
    """A CPU recorded by ``cpu_info`` as a report names it: the model and its bf16 kernels,
    e.g. "AMD EPYC (AVX512-BF16)"; "not recorded" for a run older than the record."""
    if cpu is None:
        return "not recorded"
    kernels = bf16_kernels(cpu)
    return (f"{cpu.get('model') or 'unknown CPU'} "
            f"({BF16_INSTRUCTIONS[kernels] if kernels else 'no bf16 kernels'})")


def _first_processor(cpuinfo: str | os.PathLike) -> dict[str, str]:
    """The fields of the first processor's block of /proc/cpuinfo (empty where unreadable)."""
    try:
        text = Path(cpuinfo).read_text(encoding="utf-8", errors="replace")
    except OSError:
        return {}
    fields: dict[str, str] = {}
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if not key.strip():
            break  # the first processor's block ends
        fields.setdefault(key.strip(), value.strip())
    return fields


def cpu_identity(cpuinfo: str | os.PathLike = "/proc/cpuinfo") -> dict[str, Any]:
    """This machine's CPU as precisely as /proc/cpuinfo names it (vendor, family, model,
    stepping, model name; None where unknown): ``cpu_info``'s model name and flags do not tell
    two generations of one vendor's CPUs apart, and their kernels may sum otherwise
    (``shipcolav.study.golden``)."""
    fields = _first_processor(cpuinfo)
    return {name: fields.get(key) for key, name in (
        ("vendor_id", "vendor"), ("cpu family", "family"), ("model", "model"),
        ("stepping", "stepping"), ("model name", "model_name"))}


def cpu_info(cpuinfo: str | os.PathLike = "/proc/cpuinfo") -> dict[str, Any]:
    """This machine's CPU as config.json records it: ``model`` (the model name; None where
    unknown) and ``flags``, those of ``CPU_FLAGS`` it has (empty where /proc/cpuinfo is not
    readable)."""
    fields = _first_processor(cpuinfo)
    flags = set(fields.get("flags", "").split())
    return {"model": fields.get("model name") or platform.processor() or None,
            "flags": [flag for flag in CPU_FLAGS if flag in flags]}


ONEDNN_ISAS = ("SSE41", "AVX", "AVX2", "AVX2_VNNI", "AVX2_VNNI_2", "AVX512_CORE",
               "AVX512_CORE_VNNI", "AVX512_CORE_BF16", "AVX10_1_512", "AVX512_CORE_FP16",
               "AVX10_1_512_AMX", "AVX512_CORE_AMX", "AVX10_1_512_AMX_FP16",
               "AVX512_CORE_AMX_FP16")
"""oneDNN's instruction-set names, lowest first, as ``ONEDNN_MAX_CPU_ISA`` takes them."""

_ONEDNN_BY_FLAGS = (  # the highest of ONEDNN_ISAS a CPU's flags allow, first match wins
    ("AVX512_CORE_AMX", ("amx_tile", "amx_bf16", "avx512_bf16")),
    ("AVX512_CORE_BF16", ("avx512_bf16",)),
    ("AVX512_CORE", ("avx512f",)),
    ("AVX2", ("avx2",)),
)


def effective_isa(cpu: Mapping[str, Any] | None = None,
                  environ: Mapping[str, str] | None = None) -> dict[str, str]:
    """The instruction sets torch's kernels run on here, after the emulation variables: oneDNN's
    (the CPU's best, capped by ``ONEDNN_MAX_CPU_ISA``) and ATen's (``ATEN_CPU_CAPABILITY``, as
    torch reports it). Two machines repeat each other's runs bit for bit only where both agree
    (and the CPU is of one kind: ``cpu_identity``), so an emulated CPU is a kind of its own.
    ``cpu``: ``cpu_info``'s record (default: this machine's)."""
    environ = os.environ if environ is None else environ
    flags = set((cpu_info() if cpu is None else cpu).get("flags", ()))
    best = next((isa for isa, need in _ONEDNN_BY_FLAGS if flags.issuperset(need)), "SSE41")
    cap = environ.get("ONEDNN_MAX_CPU_ISA", "").strip().upper()
    onednn = best
    if cap in ONEDNN_ISAS and ONEDNN_ISAS.index(cap) < ONEDNN_ISAS.index(best):
        onednn = cap
    return {"onednn": onednn, "aten": _aten_capability(environ)}


def _aten_capability(environ: Mapping[str, str]) -> str:
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is a dependency
        return environ.get("ATEN_CPU_CAPABILITY", "unknown").upper()
    return str(torch.backends.cpu.get_cpu_capability())


EMULATION_VARIABLES = ("ONEDNN_MAX_CPU_ISA", "ATEN_CPU_CAPABILITY")
"""The variables that cap torch's kernels below the CPU's own (an emulated CPU)."""


def emulated(environ: Mapping[str, str] | None = None) -> list[str]:
    """The emulation variables (``EMULATION_VARIABLES``) set for this process (or ``environ``)."""
    environ = os.environ if environ is None else environ
    return [name for name in EMULATION_VARIABLES if environ.get(name)]


def kind_label(machine: Mapping[str, Any] | None) -> str:
    """A machine kind (``machine_kind``, config.json's ``machine``) in words: "AuthenticAMD
    family 23 model 1 stepping 2 (oneDNN AVX2, ATen AVX2)"."""
    if not machine:
        return "an unrecorded machine kind"
    cpu, isa = machine.get("cpu") or {}, machine.get("isa") or {}
    return (f"{cpu.get('vendor', '?')} family {cpu.get('family', '?')} model "
            f"{cpu.get('model', '?')} stepping {cpu.get('stepping', '?')} (oneDNN "
            f"{isa.get('onednn', '?')}, ATen {isa.get('aten', '?')})")


def machine_kind() -> dict[str, Any]:
    """What a CPU kind is for bit-for-bit repetition: ``cpu_identity``'s vendor, family, model
    and stepping and the ``effective_isa``."""
    cpu = cpu_identity()
    return {"cpu": {k: cpu[k] for k in ("vendor", "family", "model", "stepping")},
            "isa": effective_isa()}
