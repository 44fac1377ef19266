"""ERCI as a library (docs/library.md): erci.api.CausalReplay in a loop of one's own, its
checks and warnings, its equality with what ``python -m erci.train`` builds, the example
script under scripts/examples/ trained for real, and the stable-baselines3 adapter."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math
import sys
import warnings

import numpy as np
import pytest
import torch

from erci.api import BufferConfig, CausalConfig, CausalReplay, build_replay, refresh_capacity
from erci.causal.pipeline import analyse_episodes, causal_config
from erci.causal.provider import CausalProvider
from erci.config import ConfigError
from erci.replay import ReplayBuffer, TransitionStorage, make_sampler
from erci.replay.samplers import curriculum_mu
from tests.conftest import ROOT, torch_threads
from tests.test_causal_pipeline import planted_effect_episodes
from tests.test_causal_weights import CAUSAL, provider_output

OBS = np.zeros(3, dtype=np.float32)


def fill(replay: CausalReplay, episodes: int, length: int, rng: np.random.Generator | None = None) -> None:
    """Episodes of ``length`` steps ended by truncation, actions from ``rng`` (zeros without)."""
    for _ in range(episodes):
        for t in range(length):
            a = np.zeros(1, np.float32) if rng is None else rng.uniform(-1, 1, 1).astype(np.float32)
            replay.add(OBS, a, 0.0, OBS, False, t == length - 1)


def quiet(**kw) -> CausalReplay:
    """A replay whose temporary buffer never fills in these tests (no analysis runs)."""
    return CausalReplay(3, 1, kw.pop("max_episodes", 10), temp_capacity=kw.pop("temp_capacity", 10_000),
                        capacity=kw.pop("capacity", 10_000), **kw)


# --- the run length and the temporary buffer ---------------------------------------------

def test_refresh_capacity_gives_each_refresh_enough_episodes():
    assert refresh_capacity(60, 200, 4) == 3000  # make demo's temp_capacity: 4 refreshes of 15 episodes
    assert refresh_capacity(20, 100, 2) == 1000  # the example's test run: 2 of 10
    # a run too short for 4 refreshes of min_episodes episodes gets fewer, not smaller, ones
    assert refresh_capacity(12, 100, 4) == 1000
    assert refresh_capacity(12, 100, 4, min_episodes=5) == 500
    # the warm-up kept out of the analyses (250 steps: 3 episodes begun) does not count
    assert refresh_capacity(60, 100, 4, temp_start=250) == 1400
    with pytest.raises(ValueError, match="episode_length"):
        refresh_capacity(60, 0)


def test_temp_capacity_is_derived_from_the_episode_length_or_asked_for():
    r = CausalReplay(3, 1, max_episodes=60, episode_length=200)
    assert r.temp_capacity == 3000 and r.sampler.temp.capacity == 3000
    assert CausalReplay(3, 1, 60, episode_length=200, refreshes=2).sampler.temp.capacity == 6000
    # the causal knobs' min_episodes is the floor of the derivation
    assert CausalReplay(3, 1, 12, episode_length=100, causal=CausalConfig(min_episodes=5)).temp_capacity == 500
    assert CausalReplay(3, 1, 60, temp_capacity=777).sampler.temp.capacity == 777
    with pytest.raises(ValueError, match="temp_capacity: give it"):
        CausalReplay(3, 1, 60)


def test_a_run_that_cannot_refresh_is_warned_about():
    with pytest.warns(UserWarning, match="no causal analysis will run"):
        CausalReplay(3, 1, max_episodes=20, episode_length=200, temp_capacity=100_000)
    with pytest.warns(UserWarning, match=r"holds about 5\.0 episodes .* every causal analysis would fall back"):
        CausalReplay(3, 1, max_episodes=60, episode_length=200, temp_capacity=1000)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        CausalReplay(3, 1, max_episodes=60, episode_length=200)  # the derived size: no warning
    # without an episode length it can only tell at the end of the run's last episode
    r = quiet(max_episodes=3)
    fill(r, 2, 4)
    with pytest.warns(UserWarning, match=r"last episode ended and no causal analysis ran: temp_capacity \(10000\)"):
        fill(r, 1, 4)
    # nor can it tell before then that every analysis falls back (4 episodes < min_episodes)
    r = quiet(max_episodes=8, temp_capacity=16)
    fill(r, 7, 4)
    assert r.n_fallbacks == 1
    with pytest.warns(UserWarning, match=r"every causal analysis of the run fell back \(only 4 episodes"):
        fill(r, 1, 4)


# --- progress: mu follows the episodes of add ---------------------------------------------

def test_mu_follows_the_episodes_counted_from_the_flags():
    r = quiet(max_episodes=10, eta=0.4)
    assert r.mu == 0.4
    seen = []
    for _ in range(4):
        for t in range(5):
            r.add(OBS, np.zeros(1, np.float32), 0.0, OBS, False, t == 4)
            seen.append(r.mu)
    # mu is the episode's from its first add on (paper Eq. 6, E_max = 10)
    expected = [0.4 * math.sqrt(100 - ep**2) / 10 for ep in range(4) for _ in range(5)]
    assert seen == pytest.approx(expected, abs=1e-15)
    assert seen[5] == pytest.approx(0.4 * math.sqrt(99) / 10)
    # the storage holds the episode and step of every transition, as the causal module needs
    assert r.storage.episode[:20].tolist() == [e for e in range(4) for _ in range(5)]
    assert r.storage.step[:20].tolist() == list(range(5)) * 4


def test_termination_ends_an_episode_and_cuts_the_bootstrap():
    r = quiet()
    r.add(OBS, np.zeros(1, np.float32), 1.0, OBS, True, False)
    r.add(OBS, np.zeros(1, np.float32), 1.0, OBS, False, False)
    assert r.storage.episode[:2].tolist() == [0, 1]
    assert r.storage.terminated[:2].tolist() == [1.0, 0.0]


def test_episode_numbers_given_by_the_loop_are_used():
    r = quiet(max_episodes=100)
    for ep, st in ((7, 0), (7, 1), (9, 0), (9, 5)):
        r.add(OBS, np.zeros(1, np.float32), 0.0, OBS, False, False, episode=ep, step=st)
    assert r.storage.episode[:4].tolist() == [7, 7, 9, 9]
    assert r.storage.step[:4].tolist() == [0, 1, 0, 5]
    assert r.mu == pytest.approx(curriculum_mu(0.5, 9, 100))
    r.add(OBS, np.zeros(1, np.float32), 0.0, OBS, False, False, episode=9)
    assert r.storage.step[4] == 6  # the step continues the episode's count
    with pytest.raises(ValueError, match="episode numbers must not decrease"):
        r.add(OBS, np.zeros(1, np.float32), 0.0, OBS, False, False, episode=8)


def test_set_progress_moves_mu_before_the_first_add_and_add_keeps_it():
    r = quiet(max_episodes=10)
    fill(r, 1, 3)
    r.set_progress(1)
    mu1 = r.mu
    assert mu1 == pytest.approx(0.5 * math.sqrt(99) / 10)
    r.add(OBS, np.zeros(1, np.float32), 0.0, OBS, False, False)
    assert r.mu == mu1 and r.storage.episode[3] == 1


def test_past_the_last_episode_mu_is_zero_and_said_so():
    r = quiet(max_episodes=2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        fill(r, 3, 2)
    assert [str(w.message).split(":")[0] for w in caught] == [
        "the run's last episode ended and no causal analysis ran", "episode 2 is past max_episodes (2)"]
    assert r.mu == 0.0


# --- sampling and priorities ----------------------------------------------------------------

def test_sampling_an_empty_replay_says_what_to_do():
    r = quiet()
    with pytest.raises(ValueError, match="the replay is empty; add transitions first"):
        r.sample(8)
    fill(r, 1, 5)
    batch = r.sample(8)
    assert batch.obs.shape == (8, 3) and batch.weights.tolist() == [1.0] * 8
    assert set(batch.indices.tolist()) <= set(range(5))


def test_perci_priorities_steer_the_draws():
    r = quiet(variant="perci", eta=0.0, alpha=1.0, seed=1)
    fill(r, 2, 50)
    r.update_priorities(np.arange(100), np.full(100, 1e-3))
    r.update_priorities(np.array([42]), torch.tensor([1000.0]))  # a tensor, as an agent returns it
    idx = np.concatenate([r.sample(64).indices for _ in range(10)])
    # slot 42 holds 1000 / (1000 + 99e-3) of the priority mass
    assert (idx == 42).mean() > 0.99
    with pytest.raises(ValueError, match="td_abs: 2 values for 1 indices"):
        r.update_priorities(np.array([1]), np.array([1.0, 2.0]))


def test_perci_without_priority_updates_is_warned_about():
    r = quiet(variant="perci")
    fill(r, 1, 10)
    with pytest.warns(UserWarning, match="without update_priorities"):
        for _ in range(101):
            r.sample(4)


def test_state_dict_continues_the_same_draws():
    a = quiet(max_episodes=10, seed=5)
    fill(a, 3, 10)
    state = a.state_dict()
    b = quiet(max_episodes=10, seed=99)
    b.load_state_dict(state)
    for r in (a, b):
        fill(r, 1, 10)
    assert np.array_equal(a.sample(32).indices, b.sample(32).indices)
    assert a.mu == b.mu and b.storage.episode[39] == 3


# --- the knobs reach the sampler and the causal module -----------------------------------------

def test_the_reading_switches_and_knobs_reach_the_sampler():
    r = quiet(weight_scope="refresh", stratified=False, signed_strength=True, temperature=0.5, temp_start=7,
              importance_sampling=True, strength_scale="none", strengths="shuffled", seed=4)
    s = r.sampler
    assert (s.causal.scope, s.stratified, s.causal.signed, s.causal.temperature) == ("refresh", False, True, 0.5)
    assert s.temp_start == 7 and s.importance_sampling
    assert (r.provider.strength_scale, r.provider.strengths, r.provider.seed) == ("none", "shuffled", 4)
    p = quiet(variant="perci", perci_mix="dilute", alpha=0.7, beta_start=0.3, beta_end=0.9, priority_eps=1e-3)
    assert p.sampler.combined is not None and p.sampler.mix == "dilute"
    assert (p.sampler.td.alpha, p.sampler.td.eps, p.beta) == (0.7, 1e-3, 0.3)
    fill(p, 5, 2)  # episode 4 of 10
    assert p.beta == pytest.approx(0.3 + 0.6 * 0.4)


def test_bad_values_are_refused_naming_the_key():
    with pytest.raises(ValueError, match=r"variant: must be one of \('erci', 'perci'\)"):
        quiet(variant="per")
    with pytest.raises(ConfigError, match="'buffer.eta'"):
        quiet(eta=1.5)
    with pytest.raises(ConfigError, match="'buffer.temp_capacity'.*cannot exceed buffer.capacity"):
        quiet(temp_capacity=500, capacity=100)
    with pytest.raises(ConfigError, match="'buffer.weight_scope'"):
        quiet(weight_scope="episodes")
    with pytest.raises(ConfigError, match="'causal.n_tscf'"):
        quiet(causal=CausalConfig(n_tscf=1))
    with pytest.raises(ValueError, match="max_episodes: must be >= 1"):
        quiet(max_episodes=0)
    with pytest.raises(TypeError, match=r"CausalConfig\(\*\*knobs\)"):
        quiet(causal={"n_tscf": 3})
    with pytest.raises(ConfigError, match="'buffer.temp_capacity': temporary buffer \\(1000\\) cannot exceed"):
        build_replay(BufferConfig("erci", 100, temp_capacity=1000), CausalConfig(), 3, 1)
    with pytest.raises(TypeError, match="unexpected keyword 'etta'; did you mean 'eta'"):
        quiet(etta=0.3)
    with pytest.raises(TypeError, match="'name' is set by its own argument 'variant'"):
        quiet(name="per")


def test_the_provider_takes_the_dataclass():
    storage = TransitionStorage(10, 1, 1)
    with pytest.raises(TypeError, match=r"takes an erci.config.CausalConfig, got dict"):
        CausalProvider(dataclasses.asdict(CausalConfig()), storage)
    with pytest.raises(ValueError, match="'buffer.strengths'"):
        CausalProvider(CausalConfig(), storage, strengths="random")


def test_a_mapping_of_knobs_takes_the_dataclass_defaults_and_refuses_unknown_keys():
    assert causal_config({"n_tscf": 3}) == CausalConfig(n_tscf=3)
    with pytest.raises(ValueError, match="'causal.ticc_clusterz': not a field of CausalConfig"):
        causal_config({"ticc_clusterz": 3})
    eps = planted_effect_episodes(np.random.default_rng(0))
    a = analyse_episodes(eps, CAUSAL, np.random.default_rng(1))
    b = analyse_episodes(eps, {"ticc_clusters": 3, "n_tscf": 3}, np.random.default_rng(1))
    assert a.ok and a.tscf_strength == b.tscf_strength
    strip = ("timings",)
    assert ({k: v for k, v in a.record.items() if k not in strip}
            == {k: v for k, v in b.record.items() if k not in strip})


# --- one wiring: the library's replay is the training CLI's ---------------------------------

def test_a_library_refresh_gives_the_strengths_the_trainings_provider_gives():
    """The planted-effect episodes through CausalReplay: the refresh that fills its temporary
    buffer writes exactly the |z| the provider of a training run computes from them."""
    episodes = planted_effect_episodes(np.random.default_rng(0))
    n = sum(len(e.slots) for e in episodes)
    r = CausalReplay(1, 2, max_episodes=len(episodes), temp_capacity=n, capacity=n, causal=CAUSAL, seed=3)
    obs = np.zeros(1, dtype=np.float32)
    for e in episodes:
        rewards = np.full(len(e.actions), e.ret / len(e.actions))
        for t, (a, rew) in enumerate(zip(e.actions, rewards, strict=True)):
            r.add(obs, a.astype(np.float32), rew, obs, t == len(e.actions) - 1, False)
    expected, _ = provider_output(1.0)
    assert (r.n_analyses, r.n_refreshes, r.n_fallbacks) == (1, 1, 0)
    assert r.analyses[0]["fallback"] is None and r.analyses[0]["n_episodes"] == len(episodes)
    assert np.array_equal(r.sampler.causal.strength[:n], np.abs(expected))
    assert np.abs(expected).max() > 1.0  # the planted manoeuvre's strength, not a flat refresh


def test_the_library_samples_what_train_py_builds():
    """The same transitions into CausalReplay and into the storage, sampler and provider that
    erci/train.py built before they shared one builder (make_sampler, CausalProvider, set_progress per
    episode) give the same analyses and draw the same batches, PERCI priorities included."""
    episodes, length, temp = 36, 10, 120
    lib = CausalReplay(3, 1, max_episodes=episodes, variant="perci", temp_capacity=temp, capacity=400, seed=2)
    storage = TransitionStorage(400, 3, 1)
    provider = CausalProvider(CausalConfig(), storage, None, seed=2)
    ref = ReplayBuffer(storage, make_sampler(BufferConfig("perci", 400, temp_capacity=temp), provider),
                       torch.device("cpu"))
    data, rng_lib, rng_ref = np.random.default_rng(0), np.random.default_rng(7), np.random.default_rng(7)
    for ep in range(episodes):
        ref.sampler.set_progress(ep, episodes)
        bonus = data.normal()
        for t in range(length):
            a = data.uniform(-1, 1, 1).astype(np.float32)
            rew = float(bonus + a[0] * (t < 5))
            lib.add(OBS, a, rew, OBS, False, t == length - 1)
            ref.add(OBS, a, rew, OBS, False, ep, t)
            bl, br = lib.sample(16, rng_lib), ref.sample(16, rng_ref)
            assert np.array_equal(bl.indices, br.indices) and torch.equal(bl.weights, br.weights)
            td = np.abs(np.sin(bl.indices)).astype(np.float64)
            lib.update_priorities(bl.indices, td)
            ref.update_priorities(br.indices, td)
    assert lib.n_analyses == ref.sampler.n_analyses == 3 and lib.n_refreshes >= 1
    timeless = [{k: v for k, v in rec.items() if k not in ("wall_s", "timings")}
                for rec in (lib.analyses[-1], provider.last_record)]
    assert timeless[0] == timeless[1]
    assert np.array_equal(lib.sampler.causal.strength, ref.sampler.causal.strength, equal_nan=True)
    assert lib.stats() == ref.sampler.stats(storage.size)


# --- the example, trained for real ------------------------------------------------------------

def example(name: str):
    """scripts/examples/<name>.py imported as the module ``name`` (registered in sys.modules, so
    that pickling finds the classes it defines)."""
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / "examples" / f"{name}.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


def test_the_example_trains_td3_with_real_causal_refreshes(tmp_path):
    """scripts/examples/erci_in_your_loop.py: 20 Pendulum episodes of 100 steps, two analyses
    of 10 episodes each (causal.min_episodes), neither falling back."""
    out = tmp_path / "run"
    with torch_threads(1):  # the script pins one thread; give the test process its count back
        example("erci_in_your_loop").main(
            ["--out", str(out), "--episodes", "20", "--episode-length", "100", "--refreshes", "2",
             "--learning-starts", "1500", "--batch-size", "64", "--hidden", "64"])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["temp_capacity"] == 1000 and summary["env_steps"] == 2000
    assert summary["analyses"] == 2 and summary["refreshes"] == 2 and summary["fallbacks"] == [None, None]
    records = [json.loads(line) for line in (out / "causal_records.jsonl").read_text().splitlines()]
    assert [(r["refresh"], r["n_episodes"], r["n_transitions"], r["fallback"]) for r in records] == [
        (0, 10, 1000, None), (1, 10, 1000, None)]
    assert [r["episode_ids"] for r in records] == [[0, 9], [10, 19]]
    # an analysis that ran may still find no path to the return (all z = 0); one here does
    assert any(any(v != 0 for v in r["weight_strength"].values()) for r in records)
    rows = (out / "episodes.csv").read_text().splitlines()
    header = rows[0].split(",")
    values = [dict(zip(header, row.split(","), strict=True)) for row in rows[1:]]
    assert header[:3] == ["episode", "return", "mu"] and len(values) == 20
    assert [float(v["mu"]) for v in values] == pytest.approx([round(curriculum_mu(0.5, e, 20), 4) for e in range(20)])
    # the first analysis ran in the last add of episode 9, the second in the last add of the run
    assert [int(v["causal_refreshes"]) for v in values] == [0] * 9 + [1] * 10 + [2]
    assert float(values[-1]["causal_ess"]) < 1.0  # the weights are no longer uniform


# --- stable-baselines3 ----------------------------------------------------------------------------

def test_sb3_td3_trains_through_the_erci_buffer(tmp_path):
    """SB3's own TD3 with replay_buffer_class=ERCIReplayBuffer: 20 Pendulum episodes of 100
    steps, two analyses of 10 episodes that do not fall back, mu at SB3's episodes, the
    stored episodes equal to what SB3's Monitor counted, and the buffer pickles."""
    from stable_baselines3.common.save_util import load_from_pkl

    ex = example("sb3_erci")
    with torch_threads(1):
        model, summary = ex.train("erci", episodes=20, episode_length=100, refreshes=2, learning_starts=1500,
                                  batch_size=64, hidden=32, seed=0, out=tmp_path)
    buf = model.replay_buffer
    from erci.integrations.sb3 import ERCIReplayBuffer

    assert isinstance(buf, ERCIReplayBuffer) and ex.ERCIReplayBuffer is ERCIReplayBuffer  # the package's class
    assert (summary["temp_capacity"], summary["analyses"], summary["refreshes"]) == (1000, 2, 2)
    assert summary["fallbacks"] == [None, None]
    assert [json.loads(line)["n_episodes"] for line in (tmp_path / "causal_records.jsonl").read_text().splitlines()] \
        == [10, 10]
    assert summary["final_mu"] == pytest.approx(curriculum_mu(0.5, 19, 20))
    s = buf.replay.storage
    assert buf.size() == len(buf.replay) == 2000
    assert s.episode[:2000].tolist() == [e for e in range(20) for _ in range(100)]
    assert s.step[:2000].tolist() == list(range(100)) * 20
    assert not s.terminated[:2000].any()  # Pendulum only hits its time limit: every bootstrap is kept
    per_episode = s.rewards[:2000].astype(np.float64).reshape(20, 100).sum(1)
    assert per_episode == pytest.approx(summary["returns"], abs=0.06)  # Monitor's, rounded to 0.1
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    loaded = load_from_pkl(tmp_path / "buffer.pkl")
    assert np.array_equal(loaded.replay.draw(64)[0], buf.replay.draw(64)[0])
    # the records the SB3 run left are explained as they are (no run directory around them)
    from erci.explain.report import write_report

    md = write_report(tmp_path, tmp_path / "explain").read_text()
    assert "## Refresh 1:" in md and "without a training run's config.yaml" in md


def test_sb3_buffer_refuses_what_sb3_cannot_feed():
    from gymnasium import spaces

    from erci.integrations import sb3 as ex
    box = spaces.Box(-1.0, 1.0, (3,), np.float32)
    act = spaces.Box(-1.0, 1.0, (1,), np.float32)
    with pytest.raises(ValueError, match="variant: SB3's TD3/DDPG neither weight"):
        ex.ERCIReplayBuffer(1000, box, act, max_episodes=5, temp_capacity=100, variant="perci")
    with pytest.raises(ValueError, match="n_envs: ERCIReplayBuffer takes one environment, got 2"):
        ex.ERCIReplayBuffer(1000, box, act, n_envs=2, max_episodes=5, temp_capacity=100)
    with pytest.raises(ValueError, match="observation_space: ERCIReplayBuffer stores flat Box"):
        ex.ERCIReplayBuffer(1000, spaces.Discrete(4), act, max_episodes=5, temp_capacity=100)
    # a time-limit end keeps the bootstrap and still ends the episode; a termination cuts it
    b = ex.ERCIReplayBuffer(1000, box, act, max_episodes=5, temp_capacity=100)
    o = np.zeros((1, 3), np.float32)
    for done, info in ((True, {"TimeLimit.truncated": True}), (True, {}), (False, {})):
        b.add(o, o, np.zeros((1, 1), np.float32), np.ones(1, np.float32), np.array([done]), [info])
    s = b.replay.storage
    assert s.terminated[:3].tolist() == [0.0, 1.0, 0.0] and s.episode[:3].tolist() == [0, 1, 2]


@pytest.mark.slow
def test_sb3_td3_learns_pendulum_through_the_erci_buffer():
    """The measured run of docs/library.md: SB3's TD3 with SB3's defaults and ERCI's buffer, 60
    Pendulum episodes (4 analyses of 15 episodes), seed 0. Measured: first 10 episodes -1331,
    last 10 -146.8 (SB3's own buffer: -1328, -139.5)."""
    with torch_threads(1):
        _, summary = example("sb3_erci").train("erci", episodes=60, seed=0)
    assert summary["refreshes"] == 4 and summary["fallbacks"] == [None] * 4
    assert summary["first10_return"] < -1000 and summary["last10_return"] > -400
