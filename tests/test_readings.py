"""The switches for the paper's open steps (docs/causal.md, "Readings") do what they state.

Each is checked where its effect is known exactly: sampling frequencies against the
reading's formula, which transitions an analysis sees, which TSCFs get a strength. The
defaults are checked to be the committed runs' reading, bit for bit.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest

from erci.causal.pipeline import Episode, analyse_episodes, presence_floor
from erci.config import BufferConfig, CausalConfig, ConfigError, semantic_dict
from erci.replay import make_sampler
from erci.replay.samplers import ERCISampler, PERCISampler, curriculum_mu
from erci.train import train
from tests.conftest import smoke_cfg
from tests.providers import StorageProvider, TableProvider
from tests.test_samplers import assert_matches, fill, frequencies


def softmax(x: np.ndarray) -> np.ndarray:
    e = np.exp(x - x.max())
    return e / e.sum()


# --- buffer.weight_scope ----------------------------------------------------------------

def two_refreshes(scope: str) -> tuple[ERCISampler, np.ndarray, int]:
    """40 slots, two refreshes of 20: the first with strengths up to 6, the second up to 1."""
    rng = np.random.default_rng(0)
    table = np.concatenate([rng.uniform(0, 6, 20), rng.uniform(0, 1, 20)])
    s = ERCISampler(40, TableProvider(table), eta=1.0, temperature=1.0, temp_capacity=20, weight_scope=scope)
    size = fill(s, 40, 40)
    s.set_progress(0, 10)  # mu = eta = 1: every draw from the causal tree
    return s, table, size


def test_slots_scope_is_one_softmax_over_every_analysed_slot():
    s, table, size = two_refreshes("slots")
    expect = softmax(table)
    assert np.allclose(s.causal.probs(np.arange(size)), expect)
    # the first refresh's strengths dominate: the second refresh's slots get little mass
    assert expect[20:].sum() < 0.05
    assert_matches(frequencies(s, size, np.random.default_rng(1)), expect)


def test_refresh_scope_softmaxes_each_refresh_among_its_own_slots():
    s, table, size = two_refreshes("refresh")
    expect = np.concatenate([0.5 * softmax(table[:20]), 0.5 * softmax(table[20:])])
    assert np.allclose(s.causal.probs(np.arange(size)), expect)
    assert_matches(frequencies(s, size, np.random.default_rng(1)), expect)


def test_refresh_scope_gives_unanalysed_and_reanalysed_slots_their_share():
    rng = np.random.default_rng(2)
    table = rng.uniform(0, 4, 100)
    calls: list[np.ndarray] = []

    def provider(idx: np.ndarray) -> np.ndarray:
        calls.append(idx.copy())
        return table[len(calls) * 10:len(calls) * 10 + len(idx)]

    cap = 30
    s = ERCISampler(cap, provider, eta=1.0, temperature=0.5, temp_capacity=10, weight_scope="refresh")
    fill(s, 30, cap)  # refreshes at adds 10, 20, 30
    assert len(calls) == 3
    z = [table[(g + 1) * 10:(g + 2) * 10] for g in range(3)]
    leaves = np.concatenate([10 * softmax(zg / 0.5) for zg in z])
    assert np.allclose(s.causal.tree.leaves, leaves)  # every refresh's slots: mean weight 1
    # adds 31-35 overwrite slots 0-4: unanalysed, weight 1; slots 5-9 keep theirs until the
    # next refresh, which rescales refresh 0's five live slots among themselves
    fill_range(s, 30, 35, cap)
    leaves[:5] = 1.0
    assert np.allclose(s.causal.tree.leaves, leaves)
    s.causal._recompute(cap)
    leaves[5:10] = 5 * softmax(z[0][5:] / 0.5)
    assert np.allclose(s.causal.tree.leaves, leaves)
    assert np.allclose([leaves[:5].mean(), leaves[5:10].mean(), leaves[10:20].mean(), leaves[20:].mean()], 1.0)


def fill_range(sampler, start: int, stop: int, capacity: int) -> None:
    for i in range(start, stop):
        sampler.on_add(i % capacity, min(i + 1, capacity))


def test_refresh_scope_state_round_trip():
    a, _, size = two_refreshes("refresh")
    b = ERCISampler(40, TableProvider(np.zeros(40)), eta=1.0, temperature=1.0, temp_capacity=20,
                    weight_scope="refresh")
    b.load_state_dict(a.state_dict())
    assert np.array_equal(a.causal.origin, b.causal.origin)
    i1, _ = a.sample(256, size, np.random.default_rng(3))
    i2, _ = b.sample(256, size, np.random.default_rng(3))
    assert np.array_equal(i1, i2)


# --- buffer.analyse_warmup (temp_start) -------------------------------------------------

def test_temp_start_keeps_the_warmup_out_of_every_analysis():
    prov = TableProvider(np.arange(100, dtype=float))
    s = ERCISampler(100, prov, eta=0.5, temperature=1.0, temp_capacity=20, temp_start=30)
    triggers = []
    for i in range(100):
        if s.needs_data_on_add():  # must announce exactly the add that fires the analysis
            triggers.append(i)
        s.on_add(i, i + 1)
    assert [c.tolist() for c in prov.calls] == [list(range(30, 50)), list(range(50, 70)), list(range(70, 90))]
    assert triggers == [49, 69, 89]
    assert np.isnan(s.causal.strength[:30]).all() and np.isfinite(s.causal.strength[30:90]).all()
    # a one-slot temporary buffer: no add of the warm-up may be announced as an analysis
    one = ERCISampler(10, TableProvider(np.zeros(10)), eta=0.5, temperature=1.0, temp_capacity=1, temp_start=3)
    announced = []
    for i in range(5):
        announced.append(one.needs_data_on_add())
        one.on_add(i, i + 1)
    assert announced == [False, False, False, True, True]


def test_temp_start_survives_a_checkpoint():
    def build() -> ERCISampler:
        return ERCISampler(100, TableProvider(np.arange(100, dtype=float)), eta=0.5, temperature=1.0,
                           temp_capacity=20, temp_start=30)

    a, b = build(), build()
    for i in range(25):
        a.on_add(i, i + 1)
    b.load_state_dict(a.state_dict())
    for i in range(25, 60):
        a.on_add(i, i + 1)
        b.on_add(i, i + 1)
    assert [c.tolist() for c in b.provider.calls] == [list(range(30, 50))]
    assert np.array_equal(a.causal.tree.leaves, b.causal.tree.leaves)
    # a checkpoint of the default reading has no add count, and cannot resume this one
    c = ERCISampler(100, TableProvider(np.zeros(100)), eta=0.5, temperature=1.0, temp_capacity=20)
    with pytest.raises(ValueError, match="analyse_warmup"):
        build().load_state_dict(c.state_dict())


def test_analyse_warmup_false_starts_the_temporary_buffer_at_learning_starts(tmp_path):
    providers: list[StorageProvider] = []

    def factory(cfg, storage, run_dir):
        providers.append(StorageProvider(storage))
        return providers[-1]

    # 200 transitions, learning_starts 70, temporary buffer 64: analyses at adds 134 and 198
    cfg = smoke_cfg("buffer=erci", "buffer.analyse_warmup=false", "env.max_episode_steps=100",
                    "env.learning_starts=70", tmp=tmp_path)
    run_dir = train(cfg, provider_factory=factory)
    calls = providers[0].calls
    assert [c.tolist() for c in calls] == [list(range(70, 134)), list(range(134, 198))]
    assert pd.read_csv(run_dir / "episodes.csv")["causal_refreshes"].iloc[-1] == 2


# --- buffer.stratified ------------------------------------------------------------------

def batch_counts(stratified: bool) -> tuple[np.ndarray, float]:
    """Per batch of 64 causal draws, how many land in the first half (weights 3:1)."""
    table = np.concatenate([np.full(50, np.log(3.0)), np.zeros(50)])
    s = ERCISampler(100, TableProvider(table), eta=1.0, temperature=1.0, temp_capacity=100,
                    stratified=stratified)
    size = fill(s, 100, 100)
    s.set_progress(0, 10)
    rng = np.random.default_rng(4)
    counts = np.array([(s.sample(64, size, rng)[0] < 50).sum() for _ in range(3000)])
    return counts, 0.75


@pytest.mark.parametrize("stratified", [True, False])
def test_stratified_and_iid_draws_share_the_marginal(stratified: bool):
    table = np.random.default_rng(5).normal(size=60)
    s = ERCISampler(60, TableProvider(table), eta=0.6, temperature=1.0, temp_capacity=60, stratified=stratified)
    size = fill(s, 60, 60)
    s.set_progress(0, 10)
    assert_matches(frequencies(s, size, np.random.default_rng(6)), 0.4 / size + 0.6 * softmax(np.abs(table)))


def test_iid_draws_spread_as_binomial_stratified_far_less():
    iid, p = batch_counts(False)
    strat, _ = batch_counts(True)
    assert iid.mean() == pytest.approx(64 * p, abs=0.3) and strat.mean() == pytest.approx(64 * p, abs=0.3)
    assert iid.var() == pytest.approx(64 * p * (1 - p), rel=0.1)  # binomial: 12
    assert strat.var() < 0.1 * iid.var()  # one draw per slice: the count hardly varies


# --- buffer.perci_mix -------------------------------------------------------------------

def perci(mix: str, td_scale: float = 1.0, seed: int = 7) -> tuple[PERCISampler, np.ndarray, np.ndarray, int]:
    rng = np.random.default_rng(seed)
    cap = 50
    table = rng.normal(size=cap) * 2
    s = PERCISampler(cap, TableProvider(table), eta=0.5, temperature=1.0, temp_capacity=25, alpha=0.6,
                     beta_start=0.4, beta_end=1.0, eps=1e-6, mix=mix)
    size = fill(s, 50, cap)  # two refreshes
    td = rng.exponential(size=cap) * td_scale
    s.update_priorities(np.arange(cap), td)
    s.set_progress(2, 10)
    return s, table, td, size


def test_perci_dilute_adds_max_normalised_weights_to_raw_priorities():
    s, table, td, size = perci("dilute")
    mu = curriculum_mu(0.5, 2, 10)
    w = softmax(np.abs(table))
    leaves = (1 - mu) * (td + 1e-6) ** 0.6 + mu * w / w.max()
    probs = leaves / leaves.sum()
    assert np.allclose(s.probs(np.arange(size), size), probs)
    assert_matches(frequencies(s, size, np.random.default_rng(8)), probs)
    idx, iw = s.sample(256, size, np.random.default_rng(9))
    expect = (size * probs[idx]) ** (-s.beta)
    assert np.allclose(iw, expect / expect.max(), rtol=1e-5)
    share = mu * (w / w.max()).sum() / leaves.sum()
    assert s.causal_share() == pytest.approx(share) and s.stats(size)["causal_share"] == pytest.approx(share)


def test_perci_dilute_share_falls_as_td_priorities_grow_share_mix_keeps_mu():
    small, *_ = perci("dilute", td_scale=0.01)
    large, *_ = perci("dilute", td_scale=100.0)
    shared, *_ = perci("share", td_scale=100.0)
    mu = curriculum_mu(0.5, 2, 10)
    assert large.causal_share() < 0.1 * mu < mu < 3 * small.causal_share()
    assert shared.causal_share() == mu


def test_perci_dilute_follows_new_transitions_priority_updates_and_mu():
    s, table, td, size = perci("dilute")
    s.update_priorities(np.array([3, 3, 7]), np.array([10.0, 20.0, 0.5]))  # last write wins
    s.set_progress(6, 10)
    mu = curriculum_mu(0.5, 6, 10)
    td = td.copy()
    td[3], td[7] = 20.0, 0.5
    w = softmax(np.abs(table))
    leaves = (1 - mu) * (td + 1e-6) ** 0.6 + mu * w / w.max()
    assert np.allclose(s.probs(np.arange(size), size), leaves / leaves.sum())
    b = make_sampler(BufferConfig("perci", 50, eta=0.5, temp_capacity=25, perci_mix="dilute"), TableProvider(table))
    b.load_state_dict(s.state_dict())
    i1, w1 = s.sample(256, size, np.random.default_rng(10))
    i2, w2 = b.sample(256, size, np.random.default_rng(10))
    assert np.array_equal(i1, i2) and np.array_equal(w1, w2)


# --- causal.min_presence ----------------------------------------------------------------

def test_presence_floor():
    assert presence_floor(200, 0.0) == 1
    assert presence_floor(200, 0.01) == 10  # max(10 episodes, 1 % of 200)
    assert presence_floor(200, 0.1) == 20
    assert presence_floor(45, 0.2) == 10 and presence_floor(55, 0.2) == 11


MEANS = np.array([[0.8, 0.0], [-0.8, 0.5], [0.5, 0.9]])


def rare_manoeuvre_episodes(n: int = 120, rare: int = 6) -> list[Episode]:
    """Every episode does regime 0 then 1; ``rare`` of them insert regime 2 between."""
    rng = np.random.default_rng(11)
    out, slot = [], 0
    for e in range(n):
        regimes = [0, 2, 1] if e < rare else [0, 1]
        acts = np.concatenate([MEANS[r] + 0.05 * rng.normal(size=(12, 2)) for r in regimes])
        out.append(Episode(acts, 3.0 * (e < rare) + rng.normal(), np.arange(slot, slot + len(acts))))
        slot += len(acts)
    return out


def test_min_presence_withholds_strength_from_a_rare_tscf():
    params = {**dataclasses.asdict(CausalConfig()), "ticc_clusters": 3, "n_tscf": 3}
    eps = rare_manoeuvre_episodes()
    base = analyse_episodes(eps, params, np.random.default_rng(1))
    assert base.ok, base.record.get("fallback")
    rates = {t["name"]: t["presence_rate"] for t in base.record["tscfs"]}
    rare = min(rates, key=lambda k: rates[k])
    assert rates[rare] == pytest.approx(6 / 120)
    assert abs(base.tscf_strength[rare]) > 1.0  # today: the 6 episodes give it a strength
    assert "min_presence_episodes" not in base.record
    strict = analyse_episodes(eps, {**params, "min_presence": 0.1}, np.random.default_rng(1))
    assert strict.record["min_presence_episodes"] == 12
    # every TSCF is then always present or rare: nothing is left to explain
    assert not strict.ok and "causal.min_presence" in strict.record["fallback"]
    assert rare in strict.record["excluded_tscfs"]


# --- config ---------------------------------------------------------------------------

def test_defaults_leave_the_semantic_config_as_committed_runs_have_it():
    d = semantic_dict(smoke_cfg("buffer=perci"))
    for key in ("weight_scope", "analyse_warmup", "stratified", "perci_mix"):
        assert key not in d["buffer"]
    assert "min_presence" not in d["causal"]
    d = semantic_dict(smoke_cfg("buffer=perci", "buffer.weight_scope=refresh", "buffer.perci_mix=dilute",
                                "buffer.stratified=false", "buffer.analyse_warmup=false", "causal.min_presence=0.05"))
    assert d["buffer"]["weight_scope"] == "refresh" and d["buffer"]["perci_mix"] == "dilute"
    assert d["buffer"]["stratified"] is False and d["buffer"]["analyse_warmup"] is False
    assert d["causal"]["min_presence"] == 0.05


@pytest.mark.parametrize(("override", "key"), [
    ("buffer.weight_scope=latest", "buffer.weight_scope"),
    ("buffer.perci_mix=blend", "buffer.perci_mix"),
    ("causal.min_presence=0.5", "causal.min_presence"),
    ("causal.min_presence=-0.1", "causal.min_presence"),
])
def test_bad_reading_values_name_their_key(override: str, key: str):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        smoke_cfg("buffer=perci", override)


def test_dilute_needs_perci():
    with pytest.raises(ConfigError, match=r"buffer\.perci_mix.*buffer=erci"):
        smoke_cfg("buffer=erci", "buffer.perci_mix=dilute")


def test_text_presets_set_the_argued_readings():
    e = smoke_cfg("buffer=erci_text").buffer
    assert (e.name, e.weight_scope, e.analyse_warmup, e.signed_strength, e.stratified, e.perci_mix) == \
        ("erci", "refresh", True, True, False, "share")
    p = smoke_cfg("buffer=perci_text").buffer
    assert (p.name, p.weight_scope, p.analyse_warmup, p.signed_strength, p.stratified, p.perci_mix) == \
        ("perci", "refresh", True, True, False, "dilute")


def test_perci_text_trains_in_the_real_loop(tmp_path):
    providers: list[StorageProvider] = []

    def factory(cfg, storage, run_dir):
        providers.append(StorageProvider(storage))
        return providers[-1]

    cfg = smoke_cfg("algo=td3", "buffer=perci_text", "env.max_episode_steps=100", tmp=tmp_path)
    df = pd.read_csv(train(cfg, provider_factory=factory) / "episodes.csv")
    assert len(providers[0].calls) == 3 and df["causal_refreshes"].iloc[-1] == 3
    assert np.isfinite(df["critic_loss"]).all()
    share = df["causal_share"]
    assert ((share > 0) & (share < cfg.buffer.eta)).all()
