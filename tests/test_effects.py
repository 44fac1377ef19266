"""Eq. 5 in O(p^3): the total strength equals the sum over enumerated paths; the record stays bounded."""

from __future__ import annotations

import itertools

import networkx as nx
import numpy as np
import pytest

from erci.causal.discovery.graph import ARROW, CIRCLE, DagEdge, PagEdge
from erci.causal.discovery.pag import RULE_LATENT, precedence_from_order, resolve_pag
from erci.causal.effects import TOP_PATHS, estimate_effects, strongest_paths, total_strengths


def random_dag(seed: int, p: int = 8, density: float = 0.5) -> tuple[list[DagEdge], list[str]]:
    rng = np.random.default_rng(seed)
    names = [f"F{i}" for i in range(p - 1)] + ["R"]
    edges = [DagEdge(names[i], names[j], "", float(rng.normal()))
             for i, j in itertools.combinations(range(p), 2) if rng.random() < density]
    return edges, names


def enumerate_paths(edges: list[DagEdge], outcome: str, v: str) -> list[tuple[list[str], float]]:
    g = nx.DiGraph()
    for e in edges:
        g.add_edge(e.source, e.target, strength=e.strength)
    if v not in g or outcome not in g:
        return []
    return [(path, float(np.prod([g.edges[a, b]["strength"] for a, b in itertools.pairwise(path)])))
            for path in nx.all_simple_paths(g, v, outcome)]


@pytest.mark.parametrize("seed", range(6))
def test_total_equals_sum_over_enumerated_paths(seed: int):
    edges, names = random_dag(seed)
    total, paths = total_strengths(edges, "R", names)
    _, counts = strongest_paths(edges, "R", names)
    for v in names[:-1]:
        found = enumerate_paths(edges, "R", v)
        assert total[v] == pytest.approx(sum(s for _, s in found), abs=1e-12)
        assert counts[v] == len(found)
        want = sorted(found, key=lambda ps: -abs(ps[1]))[:TOP_PATHS]
        # the k strongest come first; a direct edge outside them may follow
        assert [abs(s) for _, s in paths[v][:len(want)]] == pytest.approx([abs(s) for _, s in want])
        strength_of = {tuple(q): s for q, s in found}
        for path, s in paths[v]:
            assert s == pytest.approx(strength_of[tuple(path)])
        if any(len(p) == 2 for p, _ in found):
            assert any(len(p) == 2 for p, _ in paths[v]), "the direct edge is always listed"
        assert len(paths[v]) <= TOP_PATHS + 1


def test_complete_dag_on_40_nodes_is_exact_and_bounded():
    # 2^38 paths from the first node to the last: the closed form s (1 + s)^(p - 2).
    p, s = 40, 0.3
    names = [f"F{i}" for i in range(p - 1)] + ["R"]
    edges = [DagEdge(names[i], names[j], "", s) for i, j in itertools.combinations(range(p), 2)]
    total, paths = total_strengths(edges, "R", names)
    assert total["F0"] == pytest.approx(s * (1 + s) ** (p - 2), rel=1e-9)
    assert total["F38"] == pytest.approx(s)
    assert all(len(v) <= TOP_PATHS + 1 for v in paths.values())
    assert paths["F0"][0] == (["F0", "R"], pytest.approx(s))  # the strongest path is the direct one


def test_unreachable_variable_has_zero_strength_and_no_paths():
    edges = [DagEdge("A", "B", "", 2.0), DagEdge("C", "R", "", 1.0)]
    total, paths = total_strengths(edges, "R", ["A", "B", "C", "D", "R"])
    assert total == {"A": 0.0, "B": 0.0, "C": 1.0, "D": 0.0}
    assert paths["A"] == [] and paths["C"] == [(["C", "R"], 1.0)]


def test_estimate_effects_counts_paths():
    rng = np.random.default_rng(0)
    a = rng.normal(size=500)
    b = a + rng.normal(size=500)
    r = a + b + rng.normal(size=500)
    eff = estimate_effects({"A": a, "B": b, "R": r}, [DagEdge("A", "B", ""), DagEdge("A", "R", ""),
                                                      DagEdge("B", "R", "")], "R", ["A", "B", "R"])
    assert eff.n_paths == {"A": 2, "B": 1}
    assert eff.total["A"] == pytest.approx(2.0, abs=0.15)


def test_bidirected_edge_at_the_outcome_carries_no_strength():
    pag = [PagEdge("F1", "R", ARROW, ARROW), PagEdge("F2", "R", CIRCLE, ARROW), PagEdge("R", "F3", ARROW, ARROW)]
    res = resolve_pag(pag, "R", precedence_from_order(["F1", "F2", "F3", "R"]), ["F1", "F2", "F3", "R"])
    assert [(e.source, e.target) for e in res.edges] == [("F2", "R")]
    assert sorted(str(e) for e in res.latent) == ["F1 <-> R", "R <-> F3"]
    assert RULE_LATENT


def test_cli_effects_on_a_wide_csv(tmp_path, capsys):
    # 60 columns, a dense random DAG among them: discovery and strengths complete within the
    # test's ordinary run, every column gets its tau and the printed record stays small.
    import pandas as pd

    from erci.causal.__main__ import main

    rng = np.random.default_rng(0)
    p, n = 60, 400
    x = np.zeros((n, p))
    for j in range(p):
        x[:, j] = rng.normal(size=n)
        for i in range(j):
            if rng.random() < 3.0 / p:
                x[:, j] += rng.choice([-1.0, 1.0]) * rng.uniform(0.4, 0.9) * x[:, i]
    names = [f"F{i}" for i in range(p - 1)] + ["R"]
    path = tmp_path / "wide.csv"
    pd.DataFrame(x, columns=names).to_csv(path, index=False)
    assert main(["effects", str(path), "--outcome", "R"]) == 0
    taus = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("tau(")]
    assert len(taus) == p - 1
    assert any(float(t.split("=")[1]) != 0.0 for t in taus)
