"""From causal strengths to replay weights: scale-free, comparable across refreshes, the
placebo's derangement, and the effective sample size that episodes.csv logs."""

from __future__ import annotations

import functools
import math
from collections import Counter

import numpy as np
import pytest

from erci.causal.provider import CausalProvider, derangement, weight_strengths
from erci.config import CausalConfig
from erci.replay.samplers import CausalWeights, ERCISampler
from erci.replay.storage import TransitionStorage
from tests.test_causal_pipeline import planted_effect_episodes

CAUSAL = CausalConfig(ticc_clusters=3, n_tscf=3)


def filled_storage(scale: float) -> TransitionStorage:
    """The planted-effect episodes in a real storage, every reward multiplied by ``scale``."""
    episodes = planted_effect_episodes(np.random.default_rng(0))
    storage = TransitionStorage(sum(len(e.slots) for e in episodes), obs_dim=1, act_dim=2)
    obs = np.zeros(1, dtype=np.float32)
    for ep, e in enumerate(episodes):
        rewards = np.full(len(e.actions), e.ret / len(e.actions))
        for step, (a, r) in enumerate(zip(e.actions, rewards, strict=True)):
            storage.add(obs, a.astype(np.float32), scale * r, obs, step == len(e.actions) - 1, ep, step)
    return storage


@functools.cache  # each analysis runs TICC: share them between tests
def provider_output(scale: float, strength_scale: str = "outcome_sd", strengths: str = "causal",
                    ) -> tuple[np.ndarray, CausalProvider]:
    kw = {"strength_scale": strength_scale, "strengths": strengths}
    storage = filled_storage(scale)
    provider = CausalProvider(CAUSAL, storage, None, seed=3, **kw)
    out = provider(np.arange(storage.size))
    assert out is not None
    return out, provider


def leaves(strengths: np.ndarray) -> np.ndarray:
    w = CausalWeights(len(strengths), temperature=1.0, signed=False)
    w.refresh(np.arange(len(strengths)), strengths, len(strengths))
    return w.tree.leaves[:len(strengths)] / w.tree.total


def test_returns_times_100_leave_the_sampling_distribution_unchanged():
    base, _ = provider_output(1.0)
    scaled, _ = provider_output(100.0)
    assert np.abs(base).max() > 0.5, "the planted manoeuvre must get a strength"
    # rewards are stored as float32: equal up to its rounding
    np.testing.assert_allclose(scaled, base, rtol=1e-6)
    np.testing.assert_allclose(leaves(scaled), leaves(base), rtol=1e-6)


def test_raw_strengths_keep_the_return_units_and_collapse():
    raw1, _ = provider_output(1.0, strength_scale="none")
    raw100, _ = provider_output(100.0, strength_scale="none")
    np.testing.assert_allclose(raw100, 100 * raw1, rtol=1e-6)
    # a softmax of return-unit strengths puts nearly all mass on the manoeuvre's steps
    ess_raw = math.exp(-(lambda p: (p * np.log(p)).sum())(leaves(raw100))) / len(raw100)
    z, _ = provider_output(100.0)
    ess_z = math.exp(-(lambda p: (p * np.log(p)).sum())(leaves(z))) / len(z)
    assert ess_raw < 0.3 < ess_z


def test_strength_is_tau_over_the_refresh_return_sd():
    z, _ = provider_output(1.0)
    raw, _ = provider_output(1.0, strength_scale="none")
    episodes = planted_effect_episodes(np.random.default_rng(0))
    sd = np.std([e.ret for e in episodes])
    np.testing.assert_allclose(z, raw / sd, rtol=1e-6)


def test_placebo_deranges_the_same_strengths_across_tscfs():
    rng = np.random.default_rng(0)
    tau = {"F1": 0.0, "F2": 4.0, "F3": -2.0, "F4": 1.0}
    z, mapping = weight_strengths(tau, 2.0, "outcome_sd", "shuffled", rng)
    assert mapping is not None and all(k != v for k, v in mapping.items())
    assert sorted(z.values()) == sorted(v / 2.0 for v in tau.values())
    assert all(z[k] == tau[mapping[k]] / 2.0 for k in tau)
    same, none = weight_strengths(tau, 2.0, "outcome_sd", "causal", rng)
    assert none is None and same == {k: v / 2.0 for k, v in tau.items()}


def test_placebo_runs_the_same_analysis_and_records_its_mapping():
    real, p_real = provider_output(1.0)
    fake, p_fake = provider_output(1.0, strengths="shuffled")
    # same multiset of per-transition values is not guaranteed (segments differ in length),
    # but the per-TSCF strengths are the real ones, moved to other TSCFs
    assert not np.allclose(real, fake)
    assert p_real.n_calls == p_fake.n_calls == 1


def test_flat_control_weights_nothing_and_samples_as_if_never_analysed():
    """strengths=zero: the same analysis, every strength 0; the sampler's tree, and so every
    draw from the same random stream, equals that of an ERCI sampler that never refreshed."""
    tau = {"F1": 0.0, "F2": 4.0, "F3": -2.0}
    z, mapping = weight_strengths(tau, 2.0, "outcome_sd", "zero", np.random.default_rng(0))
    assert z == {"F1": 0.0, "F2": 0.0, "F3": 0.0} and mapping is None
    real, p_real = provider_output(1.0)
    flat, p_flat = provider_output(1.0, strengths="zero")
    assert np.abs(real).max() > 0.5 and np.all(flat == 0.0) and p_flat.n_calls == p_real.n_calls == 1
    n = len(flat)
    refreshed = ERCISampler(n + 8, lambda idx: flat, eta=0.5, temperature=1.0, temp_capacity=n)
    never = ERCISampler(n + 8, lambda idx: pytest.fail("never called"), eta=0.5, temperature=1.0,
                        temp_capacity=n + 8)
    for i in range(n + 4):  # the flat refresh runs at the n-th add; four more land after it
        refreshed.on_add(i, min(i + 1, n + 8))
        never.on_add(i, min(i + 1, n + 8))
    assert refreshed.causal.n_refreshes == 1 and never.causal.n_refreshes == 0
    np.testing.assert_array_equal(refreshed.causal.tree.leaves, never.causal.tree.leaves)
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    for _ in range(3):
        ia, wa = refreshed.sample(64, n + 4, a)
        ib, wb = never.sample(64, n + 4, b)
        np.testing.assert_array_equal(ia, ib)
        np.testing.assert_array_equal(wa, wb)


def test_derangement_is_uniform_over_derangements():
    rng = np.random.default_rng(1)
    counts = Counter(tuple(derangement(3, rng)) for _ in range(4000))
    assert set(counts) == {(1, 2, 0), (2, 0, 1)}
    assert abs(counts[(1, 2, 0)] / 4000 - 0.5) < 0.03
    with pytest.raises(ValueError):
        derangement(1, rng)


def test_ess_stat_is_exp_entropy_over_pool_size():
    s = np.array([0.0, 0.5, 1.0, 2.0, np.nan, np.nan])
    w = CausalWeights(8, temperature=0.5, signed=False)
    for i in range(6):
        w.on_add(i)
    w.refresh(np.arange(4), s[:4], size=6)
    known = np.exp(s[:4] / 0.5 - (s[:4] / 0.5).max())
    terms = np.concatenate([known, [known.mean()] * 2])
    p = terms / terms.sum()
    h = -(p * np.log(p)).sum()
    stats = w.stats(6)
    assert stats["causal_ess"] == pytest.approx(math.exp(h) / 6)
    assert stats["causal_weight_entropy"] == pytest.approx(h / math.log(6))


def test_placebo_config_has_its_own_run_directory():
    from erci.config import ConfigError, buffer_label
    from erci.run.layout import run_directory
    from tests.conftest import compose_cfg

    placebo = compose_cfg(["buffer=erci_placebo", "algo=td3"])
    real = compose_cfg(["buffer=erci", "algo=td3"])
    assert placebo.buffer.name == "erci" and placebo.buffer.strengths == "shuffled"
    assert buffer_label(placebo) == "erci_placebo"
    assert run_directory(placebo).parent.name == "td3-erci_placebo"
    assert run_directory(real).parent.name == "td3-erci"
    flat = compose_cfg(["buffer=erci_flat", "algo=td3"])
    assert flat.buffer.name == "erci" and flat.buffer.strengths == "zero"
    assert run_directory(flat).parent.name == "td3-erci_flat"
    for control in ("shuffled", "zero"):
        with pytest.raises(ConfigError, match="buffer.strengths"):
            compose_cfg(["buffer=uniform", f"buffer.strengths={control}"])
    with pytest.raises(ConfigError, match="buffer.strength_scale"):
        compose_cfg(["buffer=erci", "buffer.strength_scale=percent"])


def test_uniform_semantics_leave_out_the_causal_settings():
    from erci.config import semantic_dict
    from erci.run.layout import config_diff
    from tests.conftest import compose_cfg

    uni = semantic_dict(compose_cfg(["buffer=uniform"]))
    per = semantic_dict(compose_cfg(["buffer=per"]))
    erci = semantic_dict(compose_cfg(["buffer=erci"]))
    assert "causal" not in uni and "eta" not in uni["buffer"] and "alpha" not in uni["buffer"]
    assert "causal" not in per and "alpha" in per["buffer"] and "strengths" not in per["buffer"]
    assert "causal" in erci and erci["buffer"]["strength_scale"] == "outcome_sd"
    # a uniform run recorded with the causal section by an older version stays compatible
    assert config_diff({**uni, "causal": {"alpha": 0.05}}, uni) == []
    # an ERCI run made before strength_scale existed is not continued under it
    old = {**erci, "buffer": {k: v for k, v in erci["buffer"].items() if k != "strength_scale"}}
    assert config_diff(old, erci) == ["buffer.strength_scale: saved '<missing>', now 'outcome_sd'"]
