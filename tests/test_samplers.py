"""PER, ERCI and PERCI sample with the probabilities their formulas state."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chisquare

from erci.config import BufferConfig
from erci.replay import make_sampler
from erci.replay.samplers import (
    ERCISampler,
    PERCISampler,
    PERSampler,
    curriculum_mu,
)
from tests.providers import TableProvider

N_DRAWS = 120_000


def frequencies(sampler, size: int, rng: np.random.Generator) -> np.ndarray:
    draws = np.concatenate([sampler.sample(256, size, rng)[0] for _ in range(N_DRAWS // 256)])
    return np.bincount(draws, minlength=size)


def assert_matches(counts: np.ndarray, probs: np.ndarray) -> None:
    assert probs.sum() == pytest.approx(1.0)
    assert chisquare(counts, probs * counts.sum()).pvalue > 1e-3


def fill(sampler, n: int, capacity: int) -> int:
    size = 0
    for i in range(n):
        size = min(size + 1, capacity)
        sampler.on_add(i % capacity, size)
    return size


def per_probs(td_abs: np.ndarray, alpha: float, eps: float) -> np.ndarray:
    p = (td_abs + eps) ** alpha
    return p / p.sum()


def test_per_frequencies_after_updates_and_overwrite():
    rng = np.random.default_rng(0)
    cap = 40
    s = PERSampler(cap, alpha=0.6, beta_start=0.4, beta_end=1.0, eps=1e-6)
    size = fill(s, 30, cap)
    # fresh transitions are all at the max priority -> uniform
    assert_matches(frequencies(s, size, rng), np.full(size, 1 / size))
    td = rng.exponential(size=size) * 3
    s.update_priorities(np.arange(size), td)
    assert_matches(frequencies(s, size, rng), per_probs(td, 0.6, 1e-6))
    # wrap around: slots 0..19 are overwritten and re-enter at the max priority
    size = cap
    for i in range(30, 60):
        s.on_add(i % cap, size)
    pri = np.zeros(cap)
    pri[:size] = 1.0  # placeholder, filled below
    maxp = (td.max() + 1e-6) ** 0.6
    pri[:20] = maxp
    pri[20:30] = (td[20:30] + 1e-6) ** 0.6
    pri[30:40] = maxp
    assert_matches(frequencies(s, size, rng), pri / pri.sum())


def test_importance_weights_formula():
    rng = np.random.default_rng(1)
    cap = 50
    s = PERSampler(cap, 0.6, 0.4, 1.0, 1e-6)
    size = fill(s, cap, cap)
    td = rng.exponential(size=cap)
    s.update_priorities(np.arange(cap), td)
    s.set_progress(50, 100)
    assert s.beta == pytest.approx(0.7)
    idx, w = s.sample(256, size, rng)
    p = per_probs(td, 0.6, 1e-6)[idx]
    expect = (size * p) ** (-0.7)
    assert np.allclose(w, expect / expect.max(), rtol=1e-5)
    assert w.max() == pytest.approx(1.0)


def test_curriculum_mu_follows_eq6():
    assert curriculum_mu(0.5, 0, 1000) == pytest.approx(0.5)
    assert curriculum_mu(0.5, 1000, 1000) == 0.0
    assert curriculum_mu(0.5, 600, 1000) == pytest.approx(0.5 * math.sqrt(1000**2 - 600**2) / 1000)
    mus = [curriculum_mu(0.8, e, 200) for e in range(201)]
    assert all(a >= b for a, b in zip(mus, mus[1:], strict=False))


def softmax(x: np.ndarray) -> np.ndarray:
    z = np.exp(x - x.max())
    return z / z.sum()


def test_erci_frequencies_before_and_after_refresh():
    rng = np.random.default_rng(2)
    cap, temp = 60, 30
    table = rng.normal(0, 1.5, size=cap)
    prov = TableProvider(table)
    s = ERCISampler(cap, prov, eta=0.7, temperature=0.8, temp_capacity=temp)
    size = fill(s, 20, cap)
    assert not prov.calls
    assert_matches(frequencies(s, size, rng), np.full(size, 1 / size))  # nothing analysed yet
    size = fill_more(s, 20, 30, cap)  # the 30th transition fills the temporary buffer
    assert len(prov.calls) == 1 and np.array_equal(prov.calls[0], np.arange(30))
    s.set_progress(0, 10)  # mu = eta
    w = softmax(np.abs(table[:30]) / 0.8)
    assert_matches(frequencies(s, size, rng), (1 - 0.7) / size + 0.7 * w)
    # new, unanalysed transitions take the mean weight
    size = fill_more(s, 30, 45, cap)
    leaves = np.exp((np.abs(table[:30]) - np.abs(table[:30]).max()) / 0.8)
    allw = np.concatenate([leaves, np.full(15, leaves.mean())])
    s.set_progress(5, 10)
    mu = curriculum_mu(0.7, 5, 10)
    assert_matches(frequencies(s, size, rng), (1 - mu) / size + mu * allw / allw.sum())


def fill_more(sampler, start: int, stop: int, capacity: int) -> int:
    size = 0
    for i in range(start, stop):
        size = min(i + 1, capacity)
        sampler.on_add(i % capacity, size)
    return size


def test_erci_with_mu_zero_or_equal_strengths_is_uniform():
    rng = np.random.default_rng(3)
    cap = 32
    table = rng.normal(size=cap) * 4
    s = ERCISampler(cap, TableProvider(table), eta=0.9, temperature=1.0, temp_capacity=cap)
    size = fill(s, cap, cap)
    s.set_progress(100, 100)  # mu = 0
    assert s.mu == 0.0
    assert_matches(frequencies(s, size, rng), np.full(size, 1 / size))
    s2 = ERCISampler(cap, TableProvider(np.full(cap, 2.5)), eta=0.9, temperature=1.0, temp_capacity=cap)
    size = fill(s2, cap, cap)
    s2.set_progress(0, 100)
    assert s2.mu == pytest.approx(0.9)
    assert_matches(frequencies(s2, size, rng), np.full(size, 1 / size))


def test_erci_signed_strength_option():
    cap = 16
    table = np.linspace(-2, 2, cap)
    a = ERCISampler(cap, TableProvider(table), eta=1.0, temperature=1.0, temp_capacity=cap)
    b = ERCISampler(cap, TableProvider(table), eta=1.0, temperature=1.0, temp_capacity=cap, signed=True)
    fill(a, cap, cap)
    fill(b, cap, cap)
    assert np.allclose(a.causal.probs(np.arange(cap)), softmax(np.abs(table)))
    assert np.allclose(b.causal.probs(np.arange(cap)), softmax(table))


def test_erci_importance_sampling_uses_mixture_probability():
    rng = np.random.default_rng(4)
    cap = 24
    table = rng.normal(size=cap)
    s = ERCISampler(cap, TableProvider(table), eta=0.6, temperature=1.0, temp_capacity=cap,
                    importance_sampling=True)
    size = fill(s, cap, cap)
    s.set_progress(3, 10)
    idx, w = s.sample(256, size, rng)
    p = (1 - s.mu) / size + s.mu * softmax(np.abs(table))[idx]
    expect = (size * p) ** (-s.beta)
    assert np.allclose(w, expect / expect.max(), rtol=1e-5)


def test_perci_frequencies_and_weights():
    rng = np.random.default_rng(5)
    cap, temp = 50, 25
    table = rng.normal(size=cap) * 2
    s = PERCISampler(cap, TableProvider(table), eta=0.5, temperature=1.0, temp_capacity=temp,
                     alpha=0.6, beta_start=0.4, beta_end=1.0, eps=1e-6)
    size = fill(s, 50, cap)  # two refreshes: slots 0..24 and 25..49
    td = rng.exponential(size=cap)
    s.update_priorities(np.arange(cap), td)
    s.set_progress(2, 10)
    mu = curriculum_mu(0.5, 2, 10)
    probs = (1 - mu) * per_probs(td, 0.6, 1e-6) + mu * softmax(np.abs(table))
    assert_matches(frequencies(s, size, rng), probs)
    idx, w = s.sample(256, size, rng)
    expect = (size * probs[idx]) ** (-s.beta)
    assert np.allclose(w, expect / expect.max(), rtol=1e-5)


def test_temporary_buffer_triggers_when_full_and_lands_after_wraparound():
    cap, temp = 10, 4
    table = np.arange(100, dtype=float) + 1  # strength depends on the *global* add count
    calls: list[np.ndarray] = []
    adds: list[int] = []

    def provider(indices: np.ndarray) -> np.ndarray:
        calls.append(indices.copy())
        # the slot currently holds the transition added last to it
        return np.array([table[max(g for g in adds if g % cap == i)] for i in indices])

    s = ERCISampler(cap, provider, eta=1.0, temperature=1.0, temp_capacity=temp)
    size = 0
    for g in range(14):
        adds.append(g)
        size = min(size + 1, cap)
        s.on_add(g % cap, size)
        assert len(calls) == (g + 1) // temp, f"refresh must fire exactly when full (add {g})"
    assert [c.tolist() for c in calls] == [[0, 1, 2, 3], [4, 5, 6, 7], [8, 9, 0, 1]]
    # slots 0,1 were overwritten by adds 10, 11 and analysed again in the third refresh
    assert s.causal.strength[0] == table[10] and s.causal.strength[1] == table[11]
    assert s.causal.strength[5] == table[5]
    # slots 2, 3 were overwritten by adds 12, 13 and are not analysed yet
    assert np.isnan(s.causal.strength[2]) and np.isnan(s.causal.strength[3])
    assert s.temp.count == 2


def test_failed_analysis_keeps_mean_weight():
    cap = 8
    s = ERCISampler(cap, lambda idx: None, eta=1.0, temperature=1.0, temp_capacity=4)
    size = fill(s, 8, cap)
    assert s.failed_refreshes == 2
    assert np.allclose(s.causal.probs(np.arange(size)), 1 / size)
    assert all(np.isfinite(list(s.stats(size).values())))


def test_state_dict_round_trip_preserves_sampling():
    rng = np.random.default_rng(6)
    cap = 30
    table = rng.normal(size=cap)
    a = make_sampler(BufferConfig("perci", cap, eta=0.5, temp_capacity=10), TableProvider(table))
    size = fill(a, 25, cap)
    a.update_priorities(np.arange(size), rng.exponential(size=size))
    a.set_progress(3, 10)
    b = make_sampler(BufferConfig("perci", cap, eta=0.5, temp_capacity=10), TableProvider(table))
    b.load_state_dict(a.state_dict())
    r1, r2 = np.random.default_rng(9), np.random.default_rng(9)
    i1, w1 = a.sample(256, size, r1)
    i2, w2 = b.sample(256, size, r2)
    assert np.array_equal(i1, i2) and np.array_equal(w1, w2)
    assert b.temp.count == a.temp.count == 5
