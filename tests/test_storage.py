"""Ring storage that keeps each observation once still returns exactly what was added."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from erci.replay.storage import TransitionStorage

OBS, ACT = 3, 2


class NaiveRing:
    """The obvious storage: every field of every transition, next_obs included."""

    def __init__(self, capacity: int) -> None:
        self.capacity, self.ptr, self.size = capacity, 0, 0
        self.rows: list[tuple | None] = [None] * capacity

    def add(self, *transition) -> int:
        i = self.ptr
        self.rows[i] = tuple(np.array(x, dtype=np.float32) if isinstance(x, np.ndarray) else x for x in transition)
        self.ptr, self.size = (i + 1) % self.capacity, min(self.size + 1, self.capacity)
        return i


def rollout(rng: np.random.Generator, n_steps: int, restart_midway: bool = False):
    """(obs, action, reward, next_obs, terminated, episode, step) as the training loop makes them."""
    ep, step, obs = 0, 0, rng.normal(size=OBS).astype(np.float32)
    length = int(rng.integers(1, 8))
    for _ in range(n_steps):
        nxt = rng.normal(size=OBS).astype(np.float32)
        term = step + 1 == length and rng.random() < 0.5
        yield obs, rng.normal(size=ACT).astype(np.float32), float(rng.normal()), nxt, term, ep, step
        step += 1
        if step == length:  # terminated or truncated: a new episode starts from a reset
            ep, step, length = ep + 1, 0, int(rng.integers(1, 8))
            obs = rng.normal(size=OBS).astype(np.float32)
        elif restart_midway and rng.random() < 0.1:
            obs = rng.normal(size=OBS).astype(np.float32)  # a caller that does not chain observations
        else:
            obs = nxt


def assert_same(storage: TransitionStorage, ref: NaiveRing) -> None:
    idx = np.arange(storage.size)
    b = storage.batch(idx, np.ones(idx.size), torch.device("cpu"))
    for j in idx:
        obs, act, rew, nxt, term, ep, step = ref.rows[j]
        np.testing.assert_array_equal(b.obs[j].numpy(), obs)
        np.testing.assert_array_equal(b.next_obs[j].numpy(), nxt)
        np.testing.assert_array_equal(b.actions[j].numpy(), act)
        assert b.rewards[j].item() == pytest.approx(rew, rel=1e-6) and b.terminated[j].item() == float(term)
        assert storage.episode[j] == ep and storage.step[j] == step


@pytest.mark.parametrize(("capacity", "restart"), [(1, False), (7, False), (37, False), (37, True), (500, False)])
def test_batches_equal_a_storage_that_keeps_every_next_obs(capacity: int, restart: bool):
    rng = np.random.default_rng(capacity)
    storage, ref = TransitionStorage(capacity, OBS, ACT), NaiveRing(capacity)
    for t, tr in enumerate(rollout(rng, 300, restart)):
        assert storage.add(*tr) == ref.add(*tr)
        if t % 13 == 0 or t > 290:
            assert_same(storage, ref)
    # repeated and shuffled indices as a sampler draws them
    idx = rng.integers(0, storage.size, size=64)
    b = storage.batch(idx, np.ones(64), torch.device("cpu"))
    np.testing.assert_array_equal(b.next_obs.numpy(), np.stack([ref.rows[j][3] for j in idx]))


def test_each_observation_is_stored_once():
    rng = np.random.default_rng(0)
    storage = TransitionStorage(1000, OBS, ACT)
    for tr in rollout(rng, 3000):
        storage.add(*tr)
    episodes_in_buffer = np.unique(storage.episode).size
    assert storage.final_count <= episodes_in_buffer + 1
    naive = storage.nbytes() + storage.capacity * OBS * 4 - storage.final_count * OBS * 4
    assert storage.nbytes() < naive - 0.5 * storage.capacity * OBS * 4


def test_state_round_trip_and_old_checkpoint_format():
    rng = np.random.default_rng(5)
    storage, ref = TransitionStorage(37, OBS, ACT), NaiveRing(37)
    for tr in rollout(rng, 100, restart_midway=True):
        storage.add(*tr)
        ref.add(*tr)
    state = storage.state_dict()
    restored = TransitionStorage(37, OBS, ACT)
    restored.load_state_dict(state)
    assert_same(restored, ref)
    # checkpoints written before the change carried a full next_obs array
    old = {k: v for k, v in state.items() if not k.startswith("final")}
    old["next_obs"] = torch.from_numpy(np.stack([ref.rows[j][3] for j in range(37)]))
    converted = TransitionStorage(37, OBS, ACT)
    converted.load_state_dict(old)
    assert_same(converted, ref)
    assert sorted(converted._final) == sorted(storage._final)
    # and both go on storing correctly after the resume
    for tr in rollout(np.random.default_rng(6), 20):
        for s in (restored, converted):
            s.add(*tr)
        ref.add(*tr)
    assert_same(restored, ref)
    assert_same(converted, ref)
