"""GFCI under "R causes nothing", as Tetrad's GFci runs it: known-truth graphs and the parts."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from erci.causal.discovery.endpoints import ARROW, CIRCLE, TAIL, Knowledge, MixedGraph
from erci.causal.discovery.fci_rules import arrowhead_allowed
from erci.causal.discovery.ges import BicScore, ges
from erci.causal.discovery.gfci import GreedySepsets, _collider, gfci
from erci.causal.discovery.graph import ARROW as PAG_ARROW

N = 3000


def pag_of(data: np.ndarray, names: list[str], **kw) -> set[str]:
    return {str(e) for e in gfci(data, names, **kw).edges}


def confounded_outcome(seed: int, n: int = N, binary: bool = False) -> np.ndarray:
    """F2 -> F1 <- L -> R <- F3 with L hidden: the PAG is F2 o-> F1 <-> R <-o F3."""
    rng = np.random.default_rng(seed)
    lat, f2, f3 = rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)
    f1 = f2 + lat + rng.normal(size=n)
    if binary:
        f2 = (f2 > 0).astype(float)
        f1 = (f2 + lat + rng.normal(size=n) > 0.5).astype(float)
    r = 1.5 * lat + f3 + rng.normal(size=n)
    return np.c_[f1, f2, f3, r]


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_hidden_common_cause_of_factor_and_outcome_is_bidirected(seed: int):
    got = pag_of(confounded_outcome(seed), ["F1", "F2", "F3", "R"], forbidden_parents_of=["R"])
    assert got == {"F2 o-> F1", "F1 <-> R", "F3 o-> R"}


@pytest.mark.parametrize("seed", [0, 1])
def test_binary_factor_confounded_with_the_outcome(seed: int):
    got = pag_of(confounded_outcome(seed, binary=True), ["F1", "F2", "F3", "R"], forbidden_parents_of=["R"])
    assert "F1 <-> R" in got and "F1 --> R" not in got


@pytest.mark.parametrize("seed", [5, 6])
def test_two_confounded_factors_and_a_direct_cause(seed: int):
    # A -> F1 <- L1 -> R <- L2 -> F2 <- B, F3 -> R: both hidden causes show as <->, F3 o-> R.
    rng = np.random.default_rng(seed)
    l1, l2, a, b, f3 = (rng.normal(size=N) for _ in range(5))
    f1 = a + l1 + rng.normal(size=N)
    f2 = b + l2 + rng.normal(size=N)
    r = l1 + l2 + f3 + rng.normal(size=N)
    got = pag_of(np.c_[a, f1, b, f2, f3, r], ["A", "F1", "B", "F2", "F3", "R"], forbidden_parents_of=["R"])
    assert got == {"A o-> F1", "F1 <-> R", "B o-> F2", "F2 <-> R", "F3 o-> R"}


def test_discriminating_path_orients_the_tail():
    # D -> A <- L -> B, A -> R, B -> R (L hidden): <D, A, B, R> discriminates B, which is
    # in a sepset of D and R (never adjacent in GES, so found on demand): B --> R.
    rng = np.random.default_rng(0)
    d, lat = rng.normal(size=N), rng.normal(size=N)
    a = d + lat + rng.normal(size=N)
    b = lat + rng.normal(size=N)
    r = a + b + rng.normal(size=N)
    got = pag_of(np.c_[d, a, b, r], ["D", "A", "B", "R"], forbidden_parents_of=["R"])
    assert got == {"D o-> A", "B o-> A", "A --> R", "B --> R"}


def test_knowledge_enters_ges():
    # Data in which R "causes" F2: causal-learn's GES orients R --> F2; ours never lets R be a parent.
    rng = np.random.default_rng(3)
    f1 = rng.normal(size=N)
    r = 2 * f1 + rng.normal(size=N)
    f2 = r + rng.normal(size=N)
    g3 = f2 + rng.normal(size=N)
    res = gfci(np.c_[f1, f2, g3, r], ["F1", "F2", "G3", "R"], forbidden_parents_of=["R"])
    assert res.ges_edges and all(src != "R" for src, _, _ in res.ges_edges)
    assert any("R" in (e.a, e.b) for e in res.edges)
    assert all((e.mark_b if e.b == "R" else e.mark_a) == PAG_ARROW for e in res.edges if "R" in (e.a, e.b))


def test_the_outcome_is_never_conditioned_on():
    # F1 <- R -> F2: only {R} separates F1 and F2, and R may not be a parent of either.
    rng = np.random.default_rng(0)
    r = rng.normal(size=N)
    f1, f2 = r + rng.normal(size=N), r + rng.normal(size=N)
    data, names = np.c_[f1, f2, r], ["F1", "F2", "R"]
    with_knowledge = gfci(data, names, forbidden_parents_of=["R"])
    assert {frozenset((e.a, e.b)) for e in with_knowledge.edges} == {
        frozenset(p) for p in itertools.combinations(names, 2)}
    assert all("R" not in s for s in with_knowledge.sepsets.values())
    without = pag_of(data, names)
    assert "F1 o-o F2" not in without and len(without) == 2  # R separates them when allowed


def test_greedy_sepsets_leave_forbidden_parents_out():
    rng = np.random.default_rng(1)
    r = rng.normal(size=N)
    data = np.c_[r + rng.normal(size=N), r + rng.normal(size=N), r]
    g = MixedGraph(3)
    for a, b in ((0, 1), (0, 2), (1, 2)):
        g.add_undirected(a, b)
    assert GreedySepsets(g, data, 0.05, -1, Knowledge())(0, 1) == frozenset({2})
    assert GreedySepsets(g, data, 0.05, -1, Knowledge.sinks([2], 3))(0, 1) is None


def test_arrowhead_allowed_follows_tetrad():
    kn = Knowledge.sinks([0], 2)  # node 0 (R) causes nothing
    g = MixedGraph(2)
    g.add(0, 1, ARROW, CIRCLE)            # R <-o F: F <-> R is compatible with the knowledge
    assert arrowhead_allowed(g, 0, 1, kn)
    g.add(0, 1, TAIL, CIRCLE)             # R --o F: an arrowhead at F would make R --> F
    assert not arrowhead_allowed(g, 0, 1, kn)
    g.add(0, 1, CIRCLE, CIRCLE)           # R o-o F: the circle at R may still become an arrowhead
    assert arrowhead_allowed(g, 0, 1, kn)
    g.add(0, 1, CIRCLE, TAIL)
    assert not arrowhead_allowed(g, 0, 1, kn)


def test_collider_is_oriented_on_both_sides_or_not_at_all():
    kn = Knowledge(frozenset({(2, 1)}))   # c -> b forbidden
    g = MixedGraph(3)
    g.add(0, 1, CIRCLE, CIRCLE)
    g.add(2, 1, TAIL, CIRCLE)             # c --o b: an arrowhead at b is refused
    _collider(g, kn, 0, 1, 2)
    assert g.mark(0, 1) == CIRCLE and g.mark(2, 1) == CIRCLE
    g.add(2, 1, CIRCLE, CIRCLE)
    _collider(g, kn, 0, 1, 2)
    assert g.mark(0, 1) == ARROW and g.mark(2, 1) == ARROW


@pytest.mark.parametrize("c", [0.5, 1.0, 2.0, 4.0])
def test_penalty_discount_is_tetrads_c(c: float):
    # Tetrad's SEM-BIC is 2 L - c k ln n: adding a parent x to y's parents z changes it by
    # -n ln(s2(y | z, x) / s2(y | z)) - c ln n. Ours is causal-learn's score at lambda = c / 2,
    # whose change is exactly half that.
    rng = np.random.default_rng(0)
    n = 500
    x = rng.normal(size=(n, 4))
    x[:, 3] += 0.3 * x[:, 0] + 0.05 * x[:, 1]
    score = BicScore(x, penalty_discount=c)

    def s2(cols: list[int]) -> float:
        design = np.c_[np.ones(n), x[:, cols]]
        resid = x[:, 3] - design @ np.linalg.lstsq(design, x[:, 3], rcond=None)[0]
        return float(resid @ resid)

    for add, z in ((0, []), (1, [0]), (2, [0, 1])):
        tetrad = -n * np.log(s2([*z, add]) / s2(z)) - c * np.log(n)
        assert 2 * score.diff(add, 3, frozenset(z)) == pytest.approx(tetrad, rel=1e-9, abs=1e-9)


def test_a_larger_penalty_never_adds_edges():
    rng = np.random.default_rng(2)
    x = rng.normal(size=(400, 6))
    for j in range(1, 6):
        x[:, j] += 0.15 * x[:, j - 1]
    counts = [len(ges(BicScore(x, c), 6).edges()) for c in (0.5, 0.99, 1.0, 1.01, 2.0, 8.0)]
    assert counts == sorted(counts, reverse=True)
    assert counts[1] == counts[2] == counts[3]  # no jump at c = 1 (lambda was c only when c != 1)
    assert counts[0] > counts[-1]


def test_cli_gfci_applies_the_pipelines_knowledge(tmp_path, capsys):
    import pandas as pd

    from erci.causal.__main__ import main

    path = tmp_path / "confounded.csv"
    pd.DataFrame(confounded_outcome(0), columns=["F1", "F2", "F3", "R"]).to_csv(path, index=False)
    assert main(["gfci", str(path), "--outcome", "R"]) == 0
    assert set(capsys.readouterr().out.strip().splitlines()) == {"F2 o-> F1", "F1 <-> R", "F3 o-> R"}
    with pytest.raises(SystemExit, match="'Z'"):
        main(["gfci", str(path), "--outcome", "Z"])
    with pytest.raises(SystemExit, match="penalty-discount"):
        main(["gfci", str(path), "--penalty-discount", "0"])
