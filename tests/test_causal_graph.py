"""GFCI, the PAG -> DAG rules and the do-operator strengths on data with known truth."""

from __future__ import annotations

import numpy as np
import pytest

from erci.causal.discovery.gfci import gfci
from erci.causal.discovery.graph import ARROW, CIRCLE, TAIL, DagEdge, PagEdge
from erci.causal.discovery.pag import RULE_LATENT, precedence_from_order, resolve_pag
from erci.causal.effects import estimate_effects, total_strengths
from erci.causal.table import analyse_table

N = 3000


def edges_of(data: np.ndarray, names: list[str], **kw) -> set[str]:
    return {str(e) for e in gfci(data, names, **kw).edges}


def test_unshielded_collider_and_directed_edge():
    rng = np.random.default_rng(0)
    x1, x2 = rng.normal(size=N), rng.normal(size=N)
    x3 = x1 + x2 + rng.normal(size=N)
    x4 = x3 + rng.normal(size=N)
    # True PAG of X1 -> X3 <- X2, X3 -> X4: the collider is identified, and so is X3 -> X4.
    assert edges_of(np.c_[x1, x2, x3, x4], ["X1", "X2", "X3", "X4"]) == {"X1 o-> X3", "X2 o-> X3", "X3 --> X4"}


@pytest.mark.parametrize("seed", [10, 11, 12])
def test_latent_confounder_shows_as_bidirected(seed: int):
    rng = np.random.default_rng(seed)
    lat, c, d = rng.normal(size=N), rng.normal(size=N), rng.normal(size=N)
    a = c + lat + rng.normal(size=N)
    b = d + lat + rng.normal(size=N)
    # C -> A <- L -> B <- D with L hidden: PAG C o-> A <-> B <-o D.
    assert edges_of(np.c_[c, a, b, d], ["C", "A", "B", "D"]) == {"C o-> A", "A <-> B", "D o-> B"}


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_chain_invents_no_collider(seed: int):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=N)
    b = a + rng.normal(size=N)
    c = b + rng.normal(size=N)
    d = c + rng.normal(size=N)
    assert edges_of(np.c_[a, b, c, d], list("ABCD")) == {"A o-o B", "B o-o C", "C o-o D"}


def test_outcome_causes_nothing():
    rng = np.random.default_rng(3)
    f1 = rng.integers(0, 2, N).astype(float)
    r = 2 * f1 + rng.normal(size=N)
    f2 = (rng.random(N) < 0.2 + 0.05 * r).astype(float)  # data where R "causes" F2
    pag = gfci(np.c_[f1, f2, r], ["F1", "F2", "R"], forbidden_parents_of=["R"]).edges
    for e in pag:
        if "R" in (e.a, e.b):
            mark_r = e.mark_a if e.a == "R" else e.mark_b
            assert mark_r == ARROW, f"{e}: the outcome must carry an arrowhead"


def test_resolution_rules():
    pag = [PagEdge("A", "B", CIRCLE, ARROW), PagEdge("B", "C", CIRCLE, CIRCLE), PagEdge("C", "D", ARROW, ARROW),
           PagEdge("D", "E", TAIL, TAIL), PagEdge("R", "C", CIRCLE, CIRCLE), PagEdge("B", "A", ARROW, CIRCLE)]
    prec = {("B", "C"): 0.2, ("D", "E"): 0.9}
    res = resolve_pag(pag, "R", lambda a, b: prec[(a, b)], list("ABCDER"))
    got = {(e.source, e.target) for e in res.edges}
    assert got == {("A", "B"), ("C", "B"), ("D", "E"), ("C", "R")}
    assert [str(e) for e in res.latent] == ["C <-> D"]
    assert RULE_LATENT  # the rule label exists for explanations


def test_o_o_tie_falls_back_to_variable_order():
    res = resolve_pag([PagEdge("B", "A", CIRCLE, CIRCLE)], None, lambda a, b: 0.5, ["A", "B"])
    assert [(e.source, e.target) for e in res.edges] == [("A", "B")]


def test_eq4_eq5_arithmetic_is_exact():
    edges = [DagEdge("F1", "F2", "", 0.5), DagEdge("F2", "R", "", 3.0), DagEdge("F1", "R", "", 2.0),
             DagEdge("F3", "F1", "", -1.5)]
    total, paths = total_strengths(edges, "R", ["F1", "F2", "F3", "F4", "R"])
    assert total["F1"] == pytest.approx(2 + 0.5 * 3, abs=1e-12)
    assert total["F2"] == pytest.approx(3.0, abs=1e-12)
    assert total["F3"] == pytest.approx(-1.5 * (2 + 0.5 * 3), abs=1e-12)
    assert total["F4"] == 0.0 and paths["F4"] == []


def binary_sem(seed: int, n: int = 20000):
    rng = np.random.default_rng(seed)
    z = (rng.random(n) < 0.5).astype(float)                      # observed confounder
    f1 = (rng.random(n) < 0.3 + 0.4 * z).astype(float)           # Z -> F1 (0.4)
    f2 = (rng.random(n) < 0.2 + 0.5 * f1).astype(float)          # F1 -> F2 (0.5): mediator
    r = 2.0 * f1 + 3.0 * f2 + 1.5 * z + rng.normal(size=n)       # direct effects on R
    return {"Z": z, "F1": f1, "F2": f2, "R": r}


@pytest.mark.parametrize("seed", [0, 1])
def test_strengths_match_true_total_effects_on_known_dag(seed: int):
    data = binary_sem(seed)
    dag = [DagEdge("Z", "F1", ""), DagEdge("F1", "F2", ""), DagEdge("F1", "R", ""), DagEdge("F2", "R", ""),
           DagEdge("Z", "R", "")]
    eff = estimate_effects(data, dag, "R", list(data))
    strength = {(e.source, e.target): e.strength for e in eff.edges}
    assert strength[("F1", "R")] == pytest.approx(2.0, abs=0.1)   # direct, holding F2 and Z fixed
    assert strength[("F1", "F2")] == pytest.approx(0.5, abs=0.03)
    assert eff.total["F1"] == pytest.approx(2.0 + 0.5 * 3.0, abs=0.15)  # mediated path added once
    assert eff.total["F2"] == pytest.approx(3.0, abs=0.1)
    assert eff.total["Z"] == pytest.approx(1.5 + 0.4 * 3.5, abs=0.2)   # confounder's total effect


def test_discovered_graph_recovers_total_effects():
    data = binary_sem(5)
    res = analyse_table(data, "R", precedence_from_order(list(data)), list(data))
    assert res.total["F1"] == pytest.approx(3.5, abs=0.2)
    assert res.total["F2"] == pytest.approx(3.0, abs=0.15)
    assert all(e.target != "Z" or e.source != "R" for e in res.dag)


def test_cycle_is_broken_at_its_weakest_edge():
    rng = np.random.default_rng(0)
    a = rng.normal(size=2000)
    b = 2 * a + rng.normal(size=2000)
    c = 0.1 * b + rng.normal(size=2000)
    r = c + rng.normal(size=2000)
    data = {"A": a, "B": b, "C": c, "R": r}
    edges = [DagEdge("A", "B", ""), DagEdge("B", "C", ""), DagEdge("C", "A", ""), DagEdge("C", "R", "")]
    eff = estimate_effects(data, edges, "R", list(data))
    assert len(eff.dropped_for_cycles) == 1
    weakest = eff.dropped_for_cycles[0]
    assert (weakest.source, weakest.target) in {("B", "C"), ("C", "A")}
    assert np.isfinite(list(eff.total.values())).all()
