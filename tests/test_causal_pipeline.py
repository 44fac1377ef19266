"""TSCF extraction, the episode pipeline on planted effects, degenerate input, and the CLI."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
from sklearn.metrics import adjusted_rand_score

from erci.causal.pipeline import Episode, analyse_episodes, group_episodes
from erci.causal.tscf.segment import extract_tscfs, fill_unlabelled, segments_of
from erci.config import CausalConfig
from tests.conftest import ROOT

PARAMS = dataclasses.asdict(CausalConfig())
MEANS = np.array([[0.8, 0.0], [-0.8, 0.5], [0.0, -0.9], [0.5, 0.9]])


def planted(n_episodes: int, rng: np.random.Generator, n_regimes: int = 4):
    """Episodes made of 2-4 action regimes of random lengths; returns series and truth."""
    series, truth = [], []
    for _ in range(n_episodes):
        regimes = rng.permutation(n_regimes)[:rng.integers(2, n_regimes + 1)]
        parts, lab = [], []
        for r in regimes:
            n = int(rng.integers(8, 20))
            parts.append(MEANS[r] + 0.1 * rng.normal(size=(n, 2)))
            lab += [r] * n
        series.append(np.concatenate(parts))
        truth.append(np.array(lab))
    return series, truth


def test_fill_unlabelled_and_segments():
    assert fill_unlabelled(np.array([-1, 2, 2, 0, -1, -1])).tolist() == [2, 2, 2, 0, 0, 0]
    segs = segments_of([np.array([1, 1, 0, 0, 0, 1])])
    assert [(s.start, s.stop, s.ticc_label) for s in segs] == [(0, 2, 1), (2, 5, 0), (5, 6, 1)]


@pytest.mark.parametrize(("n_regimes", "impl"), [(3, "numba"), (4, "numba"), (3, "tslearn")])
def test_tscfs_recover_planted_regimes(n_regimes: int, impl: str):
    rng = np.random.default_rng(n_regimes)
    series, truth = planted(50, rng, n_regimes)
    res = extract_tscfs(series, clusters=n_regimes, n_tscf=n_regimes, dtw_impl=impl, rng=np.random.default_rng(1))
    ari = adjusted_rand_score(np.concatenate(truth), np.concatenate(res.labels))
    assert ari >= 0.9
    assert res.presence().shape == (50, res.n_tscf)


def test_tscfs_are_numbered_in_temporal_order():
    rng = np.random.default_rng(7)
    # regime 2 always first, then 0, then 1
    series = [np.concatenate([MEANS[r] + 0.05 * rng.normal(size=(int(rng.integers(8, 15)), 2)) for r in (2, 0, 1)])
              for _ in range(30)]
    res = extract_tscfs(series, clusters=3, n_tscf=3, rng=np.random.default_rng(0))
    assert res.labels[0][0] == 0 and res.labels[0][-1] == 2
    assert np.all(np.diff(res.labels[0]) >= 0)


def planted_effect_episodes(rng: np.random.Generator, n: int = 80) -> list[Episode]:
    """Episodes whose return rises by 5 when regime 3 ("the manoeuvre") occurs."""
    out, slot = [], 0
    for _ in range(n):
        has = rng.random() < 0.5
        regimes = [0, 3, 1] if has else [0, 1]
        acts = np.concatenate([MEANS[r] + 0.05 * rng.normal(size=(12, 2)) for r in regimes])
        ret = 5.0 * has + rng.normal()
        out.append(Episode(acts, ret, np.arange(slot, slot + len(acts))))
        slot += len(acts)
    return out


def test_pipeline_gives_the_planted_factor_its_effect():
    rng = np.random.default_rng(0)
    eps = planted_effect_episodes(rng)
    params = {**PARAMS, "ticc_clusters": 3, "n_tscf": 3}
    a = analyse_episodes(eps, params, np.random.default_rng(1))
    assert a.ok, a.record.get("fallback")
    rates = {t["name"]: t["presence_rate"] for t in a.record["tscfs"]}
    manoeuvre = min(rates, key=lambda k: abs(rates[k] - 0.5))
    assert a.tscf_strength[manoeuvre] == pytest.approx(5.0, abs=0.8)
    # transitions inside the manoeuvre carry its strength, the rest (always present) 0
    with_m = next(i for i, e in enumerate(eps) if len(e.actions) == 36)
    assert np.allclose(a.strengths_by_episode[with_m][12:24], a.tscf_strength[manoeuvre])
    assert np.allclose(a.strengths_by_episode[with_m][:12], 0.0)


def test_group_episodes_orders_steps():
    slots = np.array([5, 6, 7, 8, 9])
    eps = np.array([1, 0, 1, 0, 1])
    steps = np.array([2, 1, 0, 0, 1])
    acts = np.arange(5, dtype=float)[:, None]
    rew = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    out = group_episodes(slots, eps, steps, acts, rew)
    assert [e.slots.tolist() for e in out] == [[8, 6], [7, 9, 5]]
    assert [e.ret for e in out] == [6.0, 9.0]


@pytest.mark.parametrize("case", ["few", "constant_returns", "constant_actions", "one_tscf"])
def test_degenerate_input_falls_back_without_nan(case: str):
    rng = np.random.default_rng(0)
    eps = planted_effect_episodes(rng, 40)
    if case == "few":
        eps = eps[:3]
    elif case == "constant_returns":
        eps = [dataclasses.replace(e, ret=1.0) for e in eps]
    elif case == "constant_actions":
        eps = [dataclasses.replace(e, actions=np.ones_like(e.actions)) for e in eps]
    elif case == "one_tscf":
        eps = [dataclasses.replace(e, actions=0.01 * rng.normal(size=e.actions.shape)) for e in eps]
    a = analyse_episodes(eps, {**PARAMS, "ticc_clusters": 2, "n_tscf": 2}, np.random.default_rng(0))
    if a.ok:  # "one_tscf" may still split noise into two factors; then nothing may be NaN
        assert all(np.isfinite(s).all() for s in a.strengths_by_episode)
    else:
        assert a.record["fallback"]
        assert case != "one_tscf" or "TSCF" in a.record["fallback"] or "information" in a.record["fallback"]


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "erci.causal", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)


def test_cli_gfci_and_effects(tmp_path):
    import pandas as pd

    rng = np.random.default_rng(0)
    n = 4000
    f1 = (rng.random(n) < 0.5).astype(float)
    f2 = (rng.random(n) < 0.2 + 0.5 * f1).astype(float)
    f3 = (rng.random(n) < 0.5).astype(float)
    r = 2 * f1 + 3 * f2 + 1.0 * f3 + rng.normal(size=n)
    path = tmp_path / "data.csv"
    pd.DataFrame({"F1": f1, "F2": f2, "F3": f3, "R": r}).to_csv(path, index=False)
    g = _cli("gfci", str(path))
    assert g.returncode == 0, g.stderr
    lines = g.stdout.strip().splitlines()
    assert all(any(k in ln for k in (" o-> ", " --> ", " <-> ", " o-o ", " --- ")) for ln in lines)
    assert any("F3" in ln and "R" in ln for ln in lines)
    e = _cli("effects", str(path), "--outcome", "R")
    assert e.returncode == 0, e.stderr
    taus = {ln.split("(")[1].split(" ->")[0]: float(ln.split("=")[1]) for ln in e.stdout.splitlines()
            if ln.startswith("tau(")}
    assert set(taus) == {"F1", "F2", "F3"}
    assert taus["F1"] == pytest.approx(3.5, abs=0.25)
    assert taus["F3"] == pytest.approx(1.0, abs=0.15)


def test_cli_errors_name_the_problem(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("A,B\n1,x\n2,y\n")
    p = _cli("gfci", str(bad))
    assert p.returncode != 0 and "non-numeric" in p.stderr and "B" in p.stderr
    p = _cli("gfci", str(tmp_path / "missing.csv"))
    assert p.returncode != 0 and "no such file" in p.stderr
    ok = tmp_path / "ok.csv"
    ok.write_text("A,B\n" + "\n".join(f"{i},{i % 3}" for i in range(20)))
    p = _cli("effects", str(ok), "--outcome", "Z")
    assert p.returncode != 0 and "'Z'" in p.stderr
    p = _cli("gfci", str(ok), "--order", "A,C")
    assert p.returncode != 0 and "--order" in p.stderr


def test_collinear_presence_columns_are_aliased_not_fatal():
    from erci.causal.pipeline import independent_columns

    rng = np.random.default_rng(0)
    a = (rng.random(12) < 0.5).astype(float)
    b = (rng.random(12) < 0.5).astype(float)
    x = np.column_stack([a, a, 1 - a, b, np.clip(a + b, 0, 1) * 0 + a * b])
    r = rng.normal(size=12)
    kept, aliases = independent_columns(x, [0, 1, 2, 3, 4], r)
    assert kept[:1] == [0] and 1 not in kept and 2 not in kept
    assert aliases[1] == (0, 1) and aliases[2] == (0, -1)
    trial = np.column_stack([x[:, kept], r])
    assert np.linalg.matrix_rank(trial - trial.mean(0)) == trial.shape[1]
