"""Uniform experience replay of {s, a, r_a, s'} (§3.2.2, Fig. 2)."""

from __future__ import annotations

import numpy as np
import pytest

from shipcolav.agent.replay import BYTES_PER_TRANSITION, ReplayBuffer


def frame(value: int) -> np.ndarray:
    return np.full((84, 84, 3), value % 256, dtype=np.uint8)


def filled(capacity: int, n: int, seed: int = 0) -> ReplayBuffer:
    buf = ReplayBuffer(capacity, np.random.default_rng(seed))
    for i in range(n):  # transition i: s = i, s' = i + 100, a = i % 7, r = 10 i
        buf.add(frame(i), i % 7, 10.0 * i, frame(i + 100), terminated=(i % 2 == 0))
    return buf


def test_storage_is_preallocated_uint8_and_its_cost_documented():
    buf = ReplayBuffer(50, np.random.default_rng(0))
    assert buf.obs.shape == buf.next_obs.shape == (50, 84, 84, 3)
    assert buf.obs.dtype == buf.next_obs.dtype == np.uint8
    assert (buf.actions.dtype, buf.rewards.dtype, buf.terminated.dtype) == (
        np.int64, np.float32, np.bool_
    )
    assert BYTES_PER_TRANSITION == 2 * 84 * 84 * 3 + 8 + 4 + 1 == 42_349
    assert buf.nbytes == 50 * BYTES_PER_TRANSITION
    assert len(buf) == 0


def test_a_sample_keeps_each_transition_together():
    batch = filled(20, 12).sample(64)
    i = batch.obs[:, 0, 0, 0].astype(int)
    assert np.all(batch.next_obs[:, 0, 0, 0] == i + 100)
    assert np.all(batch.actions == i % 7)
    assert np.all(batch.rewards == 10.0 * i)
    assert np.all(batch.terminated == (i % 2 == 0))
    assert batch.obs.shape == (64, 84, 84, 3)


def test_the_oldest_transitions_are_overwritten():
    buf = filled(3, 5)
    assert len(buf) == 3
    seen = set(buf.sample(200).obs[:, 0, 0, 0].tolist())
    assert seen == {2, 3, 4}


def test_sampling_follows_the_given_generator():
    a, b, c = filled(30, 30, seed=1), filled(30, 30, seed=1), filled(30, 30, seed=2)
    for _ in range(3):
        sa, sb, sc = a.sample(16), b.sample(16), c.sample(16)
        assert np.array_equal(sa.obs, sb.obs)
    assert not np.array_equal(sa.actions, sc.actions)


def test_sampling_is_uniform():
    counts = np.bincount(filled(10, 10).sample(20_000).obs[:, 0, 0, 0], minlength=10)
    assert counts.min() > 1_800 and counts.max() < 2_200  # 2,000 expected, sd ~42


def test_a_batch_is_a_copy_and_empty_buffers_refuse_to_sample():
    buf = filled(4, 4)
    batch = buf.sample(8)
    buf.obs[:] = 0
    assert batch.obs.max() > 0
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(4, np.random.default_rng(0)).sample(1)
    with pytest.raises(ValueError, match="0"):
        ReplayBuffer(0, np.random.default_rng(0))
