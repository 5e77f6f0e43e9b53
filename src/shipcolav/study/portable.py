"""The portable golden check: the learner's update and the simulator's rollout pinned within a
tolerance, so the guard guards on any CPU, including one that has no recorded bitwise replay.

The golden replay (``shipcolav.study.golden``) retrains a whole base run and compares its bytes: the
strongest check, but only where torch's kernels sum as they did when the run was made. This check
needs no recorded replay. It starts from a fixed network (``transfer.build_network``, seed 0; the
target network seed 1, so that Double DQN's choice by the online network is visible from the
first step) and fixed minibatches (``fixed_batch``: frames, actions, rewards and terminal flags
from ``numpy.random.default_rng``, integers and float32 that every CPU draws alike), and runs
``STEPS`` updates of each learner variant through the same moves ``dqn.train`` calls
(``dqn.td_update``, then the target's move after the decision, ``dqn.update_target``):

* ``reference``: the base run's configuration (Huber, max over the target network, hard sync
  every ``target_sync`` decisions; the decisions are chosen so the second update syncs);
* ``template``: the ``template`` reading's learner in fp32 (Double DQN, squared error, soft
  update by ``target_update_tau``);
* ``bf16`` and ``template-bf16``: the same in bf16, where the CPU has bf16 kernels.

Per update it records the loss and the gradient norm, and at the end a fingerprint of both
networks' weights (per tensor: sum, L2 norm and the dot product with a fixed random vector,
float64). ``compare`` checks them within a relative tolerance.

The tolerance is measured, not chosen (``measure``): the check is run under every kernel set this
CPU can be told to use (oneDNN capped at SSE4.1 and AVX2, ATen's ``default`` and ``avx2``
dispatch, numpy's SIMD features disabled), and the tolerance is ``TOLERANCE_FACTOR`` times the
largest relative difference between them (with a floor: on a CPU where two kernel sets agree bit
for bit the factor has nothing to multiply). The record stores that measurement beside the values,
and the distance of two semantic mutants, a discount of 0.98 for 0.99 and a soft-update rate
twice the template's, so a reader sees that they land outside it (a test checks it on every CPU).

The simulator's rollout has its own portable pin: ``identity.behaviour_fingerprint`` (scripted and
seeded random episodes of every case, returns within ``identity.FINGERPRINT_DIGITS`` decimals,
frames and actions exact; ``test_freeze``). ``measure`` records how far the raw returns move
between numpy's kernel sets beside that tolerance.

What the emulation leaves out: ``ONEDNN_MAX_CPU_ISA`` and ``ATEN_CPU_CAPABILITY`` reach torch's
kernels only; numpy's own dispatch is capped with ``NPY_DISABLE_CPU_FEATURES`` (``EMULATION``
sets it too), but OpenBLAS, which numpy's matrix products use, picks its kernels by
``OPENBLAS_CORETYPE`` (no simulator code calls a matrix product), and libm's transcendental
functions (``math.sin``) follow the CPU whatever the variables say.

    python -m shipcolav.study.portable --record   # measure the tolerance here, record the values
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np

from shipcolav import paths
from shipcolav.runs import atomic, provenance

FILE = paths.PAPER_DATA / "portable_golden.json"
STEPS = 3
BATCH_SEED = 2024
TOLERANCE_FACTOR = 100.0
TOLERANCE_FLOOR = 1e-5
"""The relative tolerance is max(TOLERANCE_FACTOR * the largest measured kernel difference,
TOLERANCE_FLOOR): the floor covers kernels this CPU cannot run (AVX-512, AMX)."""

EMULATION = {"ONEDNN_MAX_CPU_ISA": "AVX2", "ATEN_CPU_CAPABILITY": "avx2",
             "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}
"""A CPU without AVX-512 and bf16, emulated on any x86 CPU (CI runs the portable guard so); numpy
2.4 names its dispatch targets by group (X86_V3: AVX2 and FMA; X86_V4: AVX-512), as
``numpy.show_runtime()`` lists them."""

KERNEL_SETS: dict[str, dict[str, str]] = {
    "native": {},
    "avx2": EMULATION,
    "sse41": {"ONEDNN_MAX_CPU_ISA": "SSE41", "ATEN_CPU_CAPABILITY": "default",
              "NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4 AVX512_ICL AVX512_SPR"},
}
"""The kernel sets ``measure`` runs the check under (environment variables set before import)."""

MUTANTS = {"gamma 0.98": {"gamma": 0.98}, "tau x2": {"target_update_tau": 0.002}}
"""Configuration mutants whose distance from the recorded values ``measure`` stores."""

_BASE_RUN = paths.PAPER_DATA / "base"
_TEMPLATE_RUN = (paths.PAPER_DATA / "readings" / "template" / "runs" / "base" / "baseline"
                 / "layers=0" / "seed=0")


def variant_configs(bf16: bool | None = None) -> dict[str, Any]:
    """Variant name -> its ``DQNConfig`` (from the committed base runs' config.json); the bf16
    variants only where ``bf16`` (default: where this CPU has bf16 kernels)."""
    from shipcolav.agent.bf16 import bf16_unavailable
    from shipcolav.runs.run_config import DQNConfig

    def load(run: Any) -> Any:
        record = json.loads((run / "config.json").read_text(encoding="utf-8"))
        return DQNConfig.from_dict(record["config"])

    from shipcolav import readings

    # the variants' learners outside their readings (whose runs fix the precision)
    reference = replace(load(_BASE_RUN), reading=readings.REFERENCE, precision="fp32")
    template = replace(load(_TEMPLATE_RUN), reading=readings.REFERENCE, precision="fp32")
    configs = {"reference": reference, "template": template}
    if bf16_unavailable() is None if bf16 is None else bf16:
        configs["bf16"] = replace(reference, precision="bf16")
        configs["template-bf16"] = replace(template, precision="bf16")
    return configs


def fixed_batch(size: int, index: int) -> Any:
    """Minibatch ``index`` of the check: uint8 frames, actions, float32 rewards of the reward's
    scale (about -100 .. 100) and a quarter of the transitions terminal, from
    ``numpy.random.default_rng((BATCH_SEED, index))``."""
    from shipcolav.agent.replay import Batch
    from shipcolav.architecture import N_ACTIONS

    rng = np.random.default_rng((BATCH_SEED, index))
    frames = rng.integers(0, 256, size=(2, size, 84, 84, 3), dtype=np.uint8)
    return Batch(obs=frames[0], actions=rng.integers(0, N_ACTIONS, size=size, dtype=np.int64),
                 rewards=rng.uniform(-100.0, 100.0, size=size).astype(np.float32),
                 next_obs=frames[1], terminated=rng.random(size) < 0.25)


def _weights_fingerprint(net: Any) -> dict[str, list[float]]:
    """Per parameter: [sum, L2 norm, dot with a fixed N(0, 1) vector], in float64."""
    out = {}
    for name, param in net.named_parameters():
        values = param.detach().double().flatten().numpy()
        probe = np.random.default_rng(len(values)).standard_normal(len(values))
        out[name] = [float(values.sum()), float(np.linalg.norm(values)), float(values @ probe)]
    return out


def run_variant(cfg: Any) -> dict[str, Any]:
    """``STEPS`` updates of ``cfg``'s learner from the fixed networks on the fixed batches:
    per step the loss and the gradient norm, then the two networks' weights
    (``_weights_fingerprint``)."""
    import torch

    from shipcolav.agent import bf16, dqn, transfer

    torch.set_num_threads(1)
    q_network = transfer.build_network("baseline", "0", None, None, 0, cfg.network)
    target = transfer.build_network("baseline", "0", None, None, 1, cfg.network)
    if cfg.precision == "bf16":  # laid out as dqn.train lays them out
        q_network, target = bf16.prepare_network(q_network), bf16.prepare_network(target)
    target.requires_grad_(False)
    trainable = transfer.trainable_parameters(q_network)
    optimizer = dqn.make_optimizer(trainable, cfg)
    initial = _weights_fingerprint(q_network)
    losses, grad_norms = [], []
    for step in range(STEPS):
        decision = cfg.target_sync - 1 + step  # the second update's decision syncs a hard target
        losses.append(dqn.td_update(q_network, target, optimizer, trainable,
                                    fixed_batch(cfg.batch_size, step), cfg))
        grads = [p.grad.double().flatten() for p in trainable if p.grad is not None]
        grad_norms.append(float(torch.linalg.vector_norm(torch.cat(grads))))
        dqn.update_target(target, q_network, decision, True, cfg)
    return {"initial": initial, "loss": losses, "grad_norm": grad_norms,
            "online": _weights_fingerprint(q_network), "target": _weights_fingerprint(target)}


def values(bf16: bool | None = None, mutate: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """``run_variant`` of every variant of ``variant_configs``, each configuration changed by
    ``mutate`` (field -> value) where it has that field set."""
    out = {}
    for name, cfg in variant_configs(bf16).items():
        if mutate:
            changes = {k: v for k, v in mutate.items()
                       if k != "target_update_tau" or cfg.target_update_tau is not None}
            cfg = replace(cfg, **changes)
        out[name] = run_variant(cfg)
    return out


def _leaves(tree: Any, prefix: str = "") -> dict[str, float]:
    if isinstance(tree, Mapping):
        return {k: v for key in tree for k, v in _leaves(tree[key], f"{prefix}{key}/").items()}
    if isinstance(tree, list | tuple):
        return {k: v for i, x in enumerate(tree) for k, v in _leaves(x, f"{prefix}{i}/").items()}
    return {prefix.rstrip("/"): float(tree)}


def relative_difference(a: float, b: float, scale: float) -> float:
    """|a - b| relative to max(|a|, |b|, scale): a sum near 0 is judged on its tensor's norm."""
    return abs(a - b) / max(abs(a), abs(b), scale, 1e-30)


def differences(stored: Mapping[str, Any], current: Mapping[str, Any]) -> dict[str, float]:
    """Quantity -> relative difference between two ``values`` records, over the variants both
    hold (a weight sum or dot is scaled by its tensor's norm)."""
    out = {}
    for variant in sorted(set(stored) & set(current)):
        a, b = _leaves(stored[variant]), _leaves(current[variant])
        for key in sorted(set(a) & set(b)):
            scale = 0.0
            parts = key.split("/")
            if parts[0] in ("initial", "online", "target"):  # [sum, norm, dot]: scale by the norm
                norm_key = "/".join([*parts[:-1], "1"])
                scale = max(abs(a.get(norm_key, 0.0)), abs(b.get(norm_key, 0.0)))
            out[f"{variant}/{key}"] = relative_difference(a[key], b[key], scale)
    return out


def largest(diff: Mapping[str, float]) -> tuple[str, float]:
    """The quantity with the largest relative difference and that difference ("", 0.0 if none)."""
    return max(diff.items(), key=lambda kv: kv[1], default=("", 0.0))


def compare(stored: Mapping[str, Any], current: Mapping[str, Any], tolerance: float
            ) -> list[str]:
    """One line per quantity of the variants both hold whose relative difference from
    ``stored`` exceeds ``tolerance`` (``unrecorded`` names the variants the record lacks)."""
    lines = []
    for key, diff in differences(stored, current).items():
        if diff > tolerance:
            lines.append(f"{key}: relative difference {diff:.3g} > tolerance {tolerance:.3g}")
    return lines


def _in_subprocess(env: Mapping[str, str], code: str) -> Any:
    done = subprocess.run([sys.executable, "-c", code], env={**os.environ, **env},
                          capture_output=True, text=True, timeout=900, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"the check under {dict(env)} failed:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


_VALUES = ("import json; from shipcolav.study import portable; "
           "print(json.dumps(portable.values(bf16={bf16})))")
_RETURNS = ("import json; from shipcolav.study import portable; "
            "print(json.dumps(portable.raw_returns()))")


def raw_returns() -> dict[str, float]:
    """The unrounded return of each scripted and seeded episode of the behaviour fingerprint's
    (``identity.behaviour_fingerprint``), keyed "case/episode"."""
    from shipcolav.runs import identity

    original = identity.FINGERPRINT_DIGITS
    identity.FINGERPRINT_DIGITS = 17  # round() to 17 decimals keeps every bit of a return
    try:
        fingerprint = identity.behaviour_fingerprint()
    finally:
        identity.FINGERPRINT_DIGITS = original
    return {f"{case}/{name}": episode["return"] for case, episodes in fingerprint.items()
            for name, episode in episodes.items()}


def measure() -> dict[str, Any]:
    """The record: the values under this CPU's native kernels, the largest relative difference
    between them and each of ``KERNEL_SETS``, the tolerance that follows, the mutants' distances,
    and the rollout's measured spread beside ``identity.FINGERPRINT_DIGITS``."""
    from shipcolav.agent.bf16 import bf16_unavailable
    from shipcolav.runs import identity

    bf16 = bf16_unavailable() is None
    runs = {name: _in_subprocess(env, _VALUES.format(bf16=bf16 and name == "native"))
            for name, env in KERNEL_SETS.items()}
    kernel_differences = {name: dict(zip(("quantity", "relative"),
                                         largest(differences(runs["native"], run)), strict=True))
                          for name, run in runs.items() if name != "native"}
    worst = max(d["relative"] for d in kernel_differences.values())
    tolerance = max(TOLERANCE_FACTOR * worst, TOLERANCE_FLOOR)
    mutants = {}
    for name, change in MUTANTS.items():
        code = ("import json; from shipcolav.study import portable; "
                f"print(json.dumps(portable.values(bf16=False, mutate={change!r})))")
        quantity, distance = largest(differences(runs["native"], _in_subprocess({}, code)))
        mutants[name] = {"change": change, "quantity": quantity, "relative": distance}
    returns = {name: _in_subprocess(env, _RETURNS) for name, env in KERNEL_SETS.items()}
    spread = max(abs(returns["native"][k] - other[k]) for other in returns.values()
                 for k in returns["native"])
    return {
        "about": "shipcolav.study.portable: the learner's update pinned within a measured "
                 "tolerance (python -m shipcolav.study.portable --record)",
        "machine": provenance.machine_kind(),
        "cpu_label": provenance.cpu_label(provenance.cpu_info()),
        "steps": STEPS, "batch_seed": BATCH_SEED,
        "kernel_sets": KERNEL_SETS, "kernel_differences": kernel_differences,
        "tolerance_factor": TOLERANCE_FACTOR, "tolerance_floor": TOLERANCE_FLOOR,
        "tolerance": tolerance, "mutants": mutants,
        "rollout": {"largest_return_difference": spread,
                    "fingerprint_tolerance": 10.0 ** -identity.FINGERPRINT_DIGITS},
        "values": runs["native"],
    }


def recorded() -> dict[str, Any]:
    """The committed record (``FILE``)."""
    if not FILE.is_file():
        raise FileNotFoundError(f"{FILE} is missing: python -m shipcolav.study.portable --record")
    return json.loads(FILE.read_text(encoding="utf-8"))


def unrecorded(record: Mapping[str, Any]) -> list[str]:
    """The variants this CPU can run that ``record`` holds no values of: the bf16 ones where the
    record was made on a CPU without bf16 (record them on a bf16 CPU with ``--record``)."""
    return [name for name in variant_configs() if name not in record["values"]]


def check() -> list[str]:
    """This CPU's values of every variant the record holds and the CPU can run, against the
    record (``compare``); empty when the learner behaves as recorded."""
    record = recorded()
    current = {name: run_variant(cfg) for name, cfg in variant_configs().items()
               if name in record["values"]}
    return compare(record["values"], current, record["tolerance"])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--record", action="store_true",
                        help="measure the tolerance on this CPU and record the values")
    args = parser.parse_args(argv)
    if args.record:
        record = measure()
        atomic.write_json(FILE, record)
        print(f"recorded {FILE.name}: tolerance {record['tolerance']:.3g} "
              f"(kernel differences {record['kernel_differences']}); mutants "
              f"{ {k: round(v['relative'], 6) for k, v in record['mutants'].items()} }")
        return 0
    lines, record = check(), recorded()
    for name in unrecorded(record):
        print(f"{name}: not in the record (made on {record['cpu_label']}); not checked")
    for line in lines:
        print(line)
    print("the learner behaves as recorded" if not lines else f"{len(lines)} quantities moved")
    return 1 if lines else 0


if __name__ == "__main__":
    raise SystemExit(main())
