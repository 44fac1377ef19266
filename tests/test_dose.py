"""The dose a causal sampler gives (the share of draws it redirects off its base sampler)
and the known-harm positive control (``buffer.strengths=warmup``), issue 40."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from erci.config import BufferConfig
from erci.replay import make_sampler
from erci.replay.samplers import ERCISampler, PERCISampler, WarmupWeights, curriculum_mu
from tests.providers import TableProvider, feed_episodes
from tests.test_samplers import assert_matches, fill, fill_more, frequencies, per_probs, softmax

ROOT = Path(__file__).resolve().parents[1]


def tv(p: np.ndarray, q: np.ndarray) -> float:
    return 0.5 * float(np.abs(p - q).sum())


def test_erci_dose_is_mu_times_tv_to_uniform():
    rng = np.random.default_rng(11)
    cap = 40
    table = rng.normal(0, 2.0, size=cap)
    s = ERCISampler(cap, TableProvider(table), eta=0.8, temperature=0.5, temp_capacity=20)
    size = fill(s, 10, cap)
    d = s.dose(size)
    assert d["causal_tv"] == 0.0 and d["redirected_share"] == 0.0  # nothing analysed: uniform
    size = fill_more(s, 10, 40, cap)  # two refreshes: slots 0..19 and 20..39
    s.set_progress(3, 10)
    mu = curriculum_mu(0.8, 3, 10)
    w = softmax(np.abs(table) / 0.5)
    q = np.full(size, 1 / size)
    d = s.dose(size)
    assert d["causal_tv"] == pytest.approx(tv(w, q), rel=1e-9)
    assert d["redirected_share"] == pytest.approx(mu * tv(w, q), rel=1e-9)
    # the share is what the draws show: the empirical distribution is off uniform by it
    counts = frequencies(s, size, rng)
    assert tv(counts / counts.sum(), q) == pytest.approx(d["redirected_share"], abs=0.02)
    stats = s.stats(size)
    assert stats["redirected_share"] == d["redirected_share"] and stats["causal_tv"] == d["causal_tv"]


def test_perci_dose_is_measured_against_the_td_priorities():
    rng = np.random.default_rng(12)
    cap = 50
    table = rng.normal(size=cap) * 2
    s = PERCISampler(cap, TableProvider(table), eta=0.5, temperature=1.0, temp_capacity=25,
                     alpha=0.6, beta_start=0.4, beta_end=1.0, eps=1e-6)
    size = fill(s, 50, cap)
    td = rng.exponential(size=cap)
    s.update_priorities(np.arange(cap), td)
    s.set_progress(2, 10)
    mu = curriculum_mu(0.5, 2, 10)
    q, w = per_probs(td, 0.6, 1e-6), softmax(np.abs(table))
    d = s.dose(size)
    assert d["causal_tv"] == pytest.approx(tv(w, q), rel=1e-9)
    assert d["redirected_share"] == pytest.approx(mu * tv(w, q), rel=1e-9)


def test_perci_dilute_dose_is_tv_of_the_combined_tree():
    rng = np.random.default_rng(13)
    cap = 30
    table = rng.normal(size=cap)
    s = PERCISampler(cap, TableProvider(table), eta=0.5, temperature=1.0, temp_capacity=15,
                     alpha=0.6, beta_start=0.4, beta_end=1.0, eps=1e-6, mix="dilute")
    size = fill(s, 30, cap)
    td = rng.exponential(size=cap)
    s.update_priorities(np.arange(cap), td)
    s.set_progress(1, 10)
    p = s.probs(np.arange(size), size)
    q = per_probs(td, 0.6, 1e-6)
    assert s.dose(size)["redirected_share"] == pytest.approx(tv(p, q), rel=1e-9)


def test_provider_records_keep_the_dose_after_each_refresh(tmp_path):
    """The causal records of a real analysis hold the sampler's dose right after each refresh."""
    import json

    from erci.api import CausalReplay

    records = tmp_path / "causal_records.jsonl"
    replay = CausalReplay(3, 1, max_episodes=36, temp_capacity=120, capacity=400, seed=2, records_path=records)
    feed_episodes(replay, 36)
    lines = [json.loads(x) for x in records.read_text().splitlines()]
    assert len(lines) == len(replay.analyses) == replay.n_analyses == 3
    ok = [r for r in lines if "weight_strength" in r]
    assert ok, "no analysis of the test run succeeded"
    for r in ok:
        assert 0.0 < r["redirected_share_after_refresh"] <= r["causal_tv_after_refresh"] <= 1.0
    # the last refresh's dose is the sampler's now (no add since, mu of the last episode)
    dose = replay.sampler.dose(len(replay))
    assert ok[-1]["causal_tv_after_refresh"] == pytest.approx(dose["causal_tv"])
    assert replay.analyses[-1]["causal_tv_after_refresh"] == ok[-1]["causal_tv_after_refresh"]


def test_warmup_control_puts_the_causal_half_on_the_warmup_only():
    rng = np.random.default_rng(14)
    cap, n_warm = 80, 20
    s = make_sampler(BufferConfig("erci", cap, eta=0.6, temp_capacity=10, strengths="warmup"), learning_starts=n_warm)
    size = fill(s, 60, cap)
    s.set_progress(0, 10)  # mu = eta
    w = np.zeros(size)
    w[:n_warm] = 1 / n_warm
    q = np.full(size, 1 / size)
    assert_matches(frequencies(s, size, rng), 0.4 * q + 0.6 * w)
    d = s.dose(size)
    assert d["causal_tv"] == pytest.approx(1 - n_warm / size)
    assert d["redirected_share"] == pytest.approx(0.6 * (1 - n_warm / size))
    assert s.stats(size)["causal_fraction"] == pytest.approx(n_warm / size)
    assert s.n_analyses == 0 and not s.needs_data_on_add()  # no analysis ever runs
    # after a wrap-around the overwritten warm-up slots lose their weight
    size = fill_more(s, 60, 90, cap)
    assert s.causal.tree.get(np.arange(10)).sum() == 0.0
    assert s.causal.tree.get(np.arange(10, 20)).min() == 1.0


def test_warmup_control_survives_a_checkpoint():
    a = make_sampler(BufferConfig("perci", 50, eta=0.5, temp_capacity=10, strengths="warmup"), learning_starts=5)
    fill(a, 30, 50)
    b = make_sampler(BufferConfig("perci", 50, eta=0.5, temp_capacity=10, strengths="warmup"), learning_starts=5)
    b.load_state_dict(a.state_dict())
    for i in range(30, 40):
        a.on_add(i, i + 1)
        b.on_add(i, i + 1)
    assert np.array_equal(a.causal.tree.leaves, b.causal.tree.leaves)
    assert isinstance(b.causal, WarmupWeights) and b.causal.n_seen == 40


def test_warmup_control_is_built_without_a_provider_and_refuses_one():
    warm = BufferConfig("erci", 50, temp_capacity=10, strengths="warmup")
    with pytest.raises(ValueError, match="warmup_weights"):
        make_sampler(warm, TableProvider(np.zeros(50)), learning_starts=5)
    with pytest.raises(ValueError, match="at least one warm-up"):
        make_sampler(warm, learning_starts=0)
    with pytest.raises(ValueError, match="causal-strength provider"):  # ERCI itself needs one
        make_sampler(BufferConfig("erci", 50, temp_capacity=10))


def test_warmup_control_config_and_run_directory():
    from erci.config import ConfigError, buffer_label, load_config

    cfg = load_config({"buffer": {"name": "erci", "strengths": "warmup"}})
    assert buffer_label(cfg) == "erci_warmup"
    with pytest.raises(ConfigError, match="buffer.strengths"):
        load_config({"buffer": {"name": "erci", "strengths": "warmup"}, "env": {"learning_starts": 0}})
    with pytest.raises(ConfigError, match="buffer.strengths"):
        load_config({"buffer": {"name": "per", "strengths": "warmup"}})


def test_the_dose_rebuilt_from_causal_records_equals_the_logged_one(erci_run):
    """A real ERCI run with causal refreshes logs its dose; erci.analysis.dose rebuilds the
    same numbers from its causal records and env_steps alone (how older cells get theirs):
    on the session's shared TD3-ERCI run (T 1) and on committed paper cells at T 0.25 and
    0.1, which log theirs (1000 episodes each)."""
    from pathlib import Path

    import pandas as pd

    from erci.analysis.dose import rebuild

    dose = Path(__file__).resolve().parents[1] / "results" / "reference" / "dose"
    runs = [erci_run, dose / "eta1_t0.25" / "raw" / "paper" / "reacher" / "td3-erci" / "seed_0",
            dose / "eta1_t0.1" / "raw" / "paper" / "highway" / "td3-erci" / "seed_5"]
    for run in runs:
        logged = pd.read_csv(run / "episodes.csv")
        assert logged["causal_refreshes"].max() >= 2 and logged["causal_tv"].max() > 0.05, run
        rebuilt, how = rebuild(run, logged.drop(columns=["causal_tv", "redirected_share"]))
        assert how == "rebuilt from causal_records.jsonl", run
        assert np.allclose(rebuilt["causal_tv"], logged["causal_tv"], atol=1e-12), run
        assert np.allclose(rebuilt["redirected_share"], logged["redirected_share"], atol=1e-12), run
        assert np.allclose(rebuilt["mu"], logged["mu"], atol=1e-12), run


def test_committed_cells_get_their_dose_or_the_reason_they_cannot():
    from pathlib import Path

    from erci.analysis.dose import rebuild

    root = Path(__file__).resolve().parents[1] / "results" / "reference" / "raw" / "paper" / "reacher"
    dose, how = rebuild(root / "td3-erci" / "seed_0")
    assert how == "rebuilt from causal_records.jsonl"
    assert dose["redirected_share"].iloc[0] == 0.0  # before the first refresh the weights are uniform
    assert 0.0 < dose["redirected_share"].median() < 0.5 and (dose["redirected_share"] <= dose["mu"]).all()
    flat, _ = rebuild(root.parents[0].parent.parent / "controls" / "raw" / "paper" / "highway" / "td3-erci_flat"
                      / "seed_0")
    assert flat is not None and flat["causal_tv"].max() == 0.0  # zero strengths: no reweighting at all
    none, why = rebuild(root / "td3-perci" / "seed_0")
    assert none is None and "TD priorities" in why


def test_the_public_replay_exposes_its_probabilities_and_causal_weights():
    from erci.api import CausalReplay

    for variant in ("erci", "perci"):
        replay = CausalReplay(3, 1, max_episodes=36, temp_capacity=120, capacity=400, seed=2, variant=variant)
        feed_episodes(replay, 20)
        p, w = replay.probabilities(), replay.causal_weights()
        assert p.shape == w.shape == (len(replay),) and p.sum() == pytest.approx(1) and w.sum() == pytest.approx(1)
        assert np.allclose(p, replay.sampler.probs(np.arange(len(replay)), len(replay)))  # what sample draws from
        assert replay.n_refreshes >= 1 and w.std() > 0  # a refresh made the weights non-uniform


def test_the_highway_arms_keep_the_designs_seeds():
    """The seeds group also holds issue 41's AMD reruns of Highway seeds 0-4; the dose study's
    Highway arms stay on its design's seeds 5-9, those of its TD3 baseline."""
    from erci.analysis.dose import HIGHWAY_SEEDS, runs_table

    runs = runs_table(ROOT / "results" / "reference")
    seeds_group = {int(p.name.removeprefix("seed_")) for p in
                   (ROOT / "results/reference/seeds/raw/paper/highway/td3-erci").glob("seed_*")}
    assert seeds_group - set(HIGHWAY_SEEDS)  # the filter has something to leave out
    committed = runs[(runs["env"] == "highway") & (runs["arm"] == "committed")]
    assert set(committed["seed"]) <= set(HIGHWAY_SEEDS)
    assert set(runs[(runs["env"] == "highway") & (runs["arm"] == "baseline")]["seed"]) == set(HIGHWAY_SEEDS)


def test_the_dose_tables_intervals_are_the_readings_for_the_same_runs():
    """The committed dose summary and the same-CPU readings hold two comparisons over the
    same AMD runs (Reacher TD3-ERCI and its literal reading against AMD TD3): both files
    draw the same named streams, so they give the same intervals."""
    import pandas as pd

    ref = ROOT / "results" / "reference" / "tables"
    dose = pd.read_csv(ref / "dose" / "summary.csv").set_index(["env", "arm"])
    same = pd.read_csv(ref / "readings_same_cpu" / "readings.csv")
    same = same[(same["scope"] == "reacher") & (same["B"] == "td3-uniform") & (same["cpu"] == "all")]
    for arm, a in [("committed", "td3-erci"), ("literal", "td3-erci@strength_scale_none")]:
        d, r = dose.loc[("reacher", arm)], same[same["A"] == a].iloc[0]
        assert (d.poi, d.poi_lo, d.poi_hi) == pytest.approx((r.poi, r.poi_lo, r.poi_hi)), arm
        assert (d.change_pct, d.change_lo, d.change_hi) == pytest.approx((r.AS, r.AS_lo, r.AS_hi), abs=5e-3), arm
