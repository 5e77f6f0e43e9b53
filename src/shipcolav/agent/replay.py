"""Uniform experience replay of whole decisions (§3.2, §3.2.2 and Fig. 2; Mnih et al. 2013).

One transition is the paper's {s, a, r_a, s'}: ``s`` the frame at the action's start, ``s'`` the
frame at its completion, ``r_a`` the reward summed over the action's simulation steps, plus
``terminated`` (goal, collision, off chart: no bootstrap from ``s'``). A time-limit truncation is
not stored as terminal: the state after it still has a value (Pardo et al. 2018).

Memory: frames are kept as uint8 in preallocated arrays, ``s`` and ``s'`` apart, so one transition
costs 2 x 84 x 84 x 3 = 42,336 bytes of frames + 8 (action, int64) + 4 (reward, float32) + 1
(terminated, bool) = 42,349 bytes (``BYTES_PER_TRANSITION``); the default 10,000 transitions take
about 424 MB of address space. ``numpy.zeros`` maps pages lazily, so a run only commits what it has
filled (a 5,000-decision run about 212 MB). Storing ``s'`` apart instead of reusing the next
transition's ``s`` costs 2x the frames but keeps episode boundaries and overwrites trivially right.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from shipcolav.architecture import OBS_SHAPE

BYTES_PER_TRANSITION = 2 * int(np.prod(OBS_SHAPE)) + 8 + 4 + 1


class Batch(NamedTuple):
    """A sampled minibatch; arrays of length ``batch_size`` (frames: (batch, 84, 84, 3) uint8)."""

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray


class ReplayBuffer:
    """A ring buffer of the most recent ``capacity`` transitions, sampled uniformly.

    Args:
        capacity: number of transitions kept; the oldest is overwritten first.
        rng: the generator every sample is drawn from (the run's own, for reproducibility).
        obs_shape: shape of one frame.
    """

    def __init__(
        self, capacity: int, rng: np.random.Generator, obs_shape: tuple[int, ...] = OBS_SHAPE
    ) -> None:
        if capacity < 1:
            raise ValueError(f"replay capacity must be positive, got {capacity}")
        self.capacity = capacity
        self.rng = rng
        self.obs = np.zeros((capacity, *obs_shape), dtype=np.uint8)
        self.next_obs = np.zeros((capacity, *obs_shape), dtype=np.uint8)
        self.actions = np.zeros(capacity, dtype=np.int64)
        self.rewards = np.zeros(capacity, dtype=np.float32)
        self.terminated = np.zeros(capacity, dtype=np.bool_)
        self._next = 0
        self._size = 0

    def __len__(self) -> int:
        return self._size

    @property
    def nbytes(self) -> int:
        """Bytes the buffer's arrays span when full."""
        arrays = (self.obs, self.next_obs, self.actions, self.rewards, self.terminated)
        return sum(a.nbytes for a in arrays)

    def add(
        self, obs: np.ndarray, action: int, reward: float, next_obs: np.ndarray, terminated: bool
    ) -> None:
        """Store one transition {s, a, r_a, s', terminated}, overwriting the oldest when full."""
        i = self._next
        self.obs[i] = obs
        self.next_obs[i] = next_obs
        self.actions[i] = action
        self.rewards[i] = reward
        self.terminated[i] = terminated
        self._next = (i + 1) % self.capacity
        self._size = min(self._size + 1, self.capacity)

    def sample(self, batch_size: int) -> Batch:
        """``batch_size`` transitions drawn uniformly with replacement from those stored.

        Returns copies (fancy indexing), so later ``add`` calls do not change a returned batch.
        """
        if self._size == 0:
            raise ValueError("cannot sample from an empty replay buffer")
        idx = self.rng.integers(0, self._size, size=batch_size)
        return Batch(
            self.obs[idx], self.actions[idx], self.rewards[idx], self.next_obs[idx],
            self.terminated[idx],
        )
