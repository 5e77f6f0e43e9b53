"""The machine check's runner (docs/record/machine_check.md): it trains only on an AMD EPYC with
AVX512-BF16 and no AMX, unemulated, and its grid is the ``bf16`` reading's from the stored base
network. No run is trained here."""

from __future__ import annotations

import subprocess
import sys

import pytest

from shipcolav import cli, paths
from shipcolav.study import machine_check as mc

EPYC = {"model": "AMD EPYC", "flags": ["avx2", "avx512f", "avx512_bf16"]}
XEON = {"model": "Intel(R) Xeon(R) Processor",
        "flags": ["avx2", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16"]}
AVX2 = {"model": "AMD EPYC", "flags": ["avx2"]}


def test_it_trains_only_on_avx512_bf16_without_amx_unemulated() -> None:
    assert mc.refusal(EPYC, {}) is None
    assert "AMX-BF16" in mc.refusal(XEON, {})
    assert "no AVX512-BF16" in mc.refusal(AVX2, {})
    assert "ONEDNN_MAX_CPU_ISA" in mc.refusal(EPYC, {"ONEDNN_MAX_CPU_ISA": "AVX2"})


def test_its_grid_is_the_bf16_reading_s_from_the_stored_base_network() -> None:
    command, args = cli.parse(["grid", "--profile", "paper", "--reading", "bf16", "--out",
                               str(mc.OUT), "--base", str(mc.BASE), "--jobs", "2"])
    assert command == "grid" and args == mc.grid_args(2)  # the command line the docs show
    assert args.reading == "bf16" and args.profile == "paper"
    assert args.base == str(paths.PAPER_DATA / "readings" / "bf16" / "base" / "model.pt")
    assert mc.BASE.is_file(), "the stored bf16 base network every transfer starts from"
    assert args.out == str(mc.OUT) and args.jobs == 2


def test_on_another_cpu_it_refuses_in_one_line_and_writes_nothing() -> None:
    if mc.refusal() is None:
        pytest.skip("this CPU can train the check: nothing to refuse")
    done = subprocess.run([sys.executable, "-m", "shipcolav.study.machine_check"],
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 2 and done.stderr.count("\n") == 1
    assert done.stderr.startswith("error: ")
    assert not mc.OUT.exists()
