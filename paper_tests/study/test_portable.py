"""The portable golden check (``shipcolav.study.portable``): the learner's update within a measured
tolerance on any CPU, with or without a recorded bitwise replay.

Each learner variant's ``STEPS`` updates from a fixed network on fixed minibatches must give the
recorded losses, gradient norms and weights within the record's tolerance; the tolerance is the
measured difference between kernel sets times a factor, and two configuration mutants (a discount
of 0.98, twice the soft-update rate) land outside it, here as on the CPU that recorded it. Code
mutants of the learner are killed by this check too (``test_mutants.py``). About 10 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from shipcolav.agent.bf16 import bf16_unavailable
from shipcolav.study import portable


@pytest.fixture(scope="module")
def record() -> dict:
    return portable.recorded()


def test_every_fp32_variant_updates_as_recorded_within_the_measured_tolerance(record) -> None:
    assert {"reference", "template"} <= set(record["values"])
    moved = portable.check()
    assert not moved, ("the learner's update moved beyond the measured tolerance "
                       f"({record['tolerance']:.3g}) on {portable.provenance.machine_kind()}:\n  "
                       + "\n  ".join(moved[:20]))


def test_the_bf16_variants_update_as_recorded_where_the_cpu_has_bf16(record) -> None:
    if bf16_unavailable() is not None:
        pytest.skip(f"no bf16 here: {bf16_unavailable()}")
    if portable.unrecorded(record):
        pytest.skip(f"the record, made on {record['cpu_label']}, holds no bf16 values: "
                    "record them here with python -m shipcolav.study.portable --record")
    assert not portable.check()


def test_the_tolerance_is_the_measured_kernel_difference_times_the_factor(record) -> None:
    worst = max(d["relative"] for d in record["kernel_differences"].values())
    assert set(record["kernel_differences"]) == set(portable.KERNEL_SETS) - {"native"}
    assert record["tolerance"] == max(record["tolerance_factor"] * worst,
                                      record["tolerance_floor"])
    assert record["tolerance"] < 1e-3, "a tolerance this wide would let a mutant through"


def test_a_discount_or_soft_update_mutant_lands_outside_the_tolerance(record) -> None:
    for name, mutant in record["mutants"].items():  # as measured where it was recorded
        assert mutant["relative"] > 10 * record["tolerance"], name
    for name, change in portable.MUTANTS.items():  # and here
        mutated = portable.values(bf16=False, mutate=change)
        moved = portable.compare(record["values"], mutated, record["tolerance"])
        assert moved, f"the mutant {name} is inside the tolerance on this CPU"
    same = portable.values(bf16=False)
    assert not portable.compare(record["values"], same, record["tolerance"])


def test_the_relative_difference_judges_a_weight_sum_by_its_tensor_s_norm() -> None:
    a = {"v": {"loss": [1.0], "online": {"w": [1e-9, 2.0, 0.5]}}}
    b = {"v": {"loss": [1.0 + 1e-3], "online": {"w": [2e-9, 2.0, 0.5]}}}
    diff = portable.differences(a, b)
    assert diff["v/loss/0"] == pytest.approx(1e-3 / (1 + 1e-3))
    assert diff["v/online/w/0"] == pytest.approx(1e-9 / 2.0)  # not 0.5: the sum is near 0
    assert portable.compare(a, b, 1e-4) == [
        "v/loss/0: relative difference 0.000999 > tolerance 0.0001"]


def test_the_fixed_batches_are_the_same_draw_everywhere() -> None:
    first, again, other = (portable.fixed_batch(8, i) for i in (0, 0, 1))
    for a, b in zip(first, again, strict=True):
        assert np.array_equal(a, b)
    assert not np.array_equal(first.obs, other.obs)
    assert first.obs.dtype == np.uint8 and first.obs.shape == (8, 84, 84, 3)
    assert first.terminated.any() and not first.terminated.all()


def test_the_rollout_s_kernel_spread_is_inside_the_fingerprint_tolerance(record) -> None:
    rollout = record["rollout"]
    assert rollout["largest_return_difference"] < rollout["fingerprint_tolerance"]
