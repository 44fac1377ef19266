"""GFCI (Ogarrio, Spirtes & Ramsey 2016) as Tetrad's GFci runs it, with causal-learn's score and test.

causal-learn ships GES and FCI but no GFCI, and neither takes the knowledge "R causes
nothing" the way Tetrad does (docs/gfci.md). This follows Tetrad 7.6.3's GFci (the
version tetrad-port 0.3.1 ports), step by step:

1. GES with the BIC score and the knowledge (``ges.py``) gives a CPDAG.
2. For every node b and every pair a, c of b's CPDAG neighbours that are still
   adjacent, a - c is removed when a separating set is found among the current
   adjacents of a (or of c), searched on demand against the live graph (Tetrad's
   SepsetsGreedy). A variable that knowledge forbids as a parent of the tested one is
   never in a conditioning set.
3. All edges become o-o; knowledge puts an arrowhead at R on every F *-* R.
4. GFCI's R0: for every b and pair a, c of its neighbours, a *-> b <-* c when a -> b <- c
   is a collider of the CPDAG (shielded or not), or when a - c was a CPDAG adjacency
   that step 2 removed and b is not in a sepset of a and c found now. Both arrowheads
   or neither (Tetrad's colliderAllowed).
5. FCI's final rules R1-R10 (``fci_rules.py``), the discriminating-path rule asking for
   sepsets on demand.

Choice of test and score: the treatments are binary presence indicators and the outcome
a continuous return. We use the linear-Gaussian pair, Fisher-z partial-correlation tests
(causal-learn's ``CIT(data, "fisherz")``) and the BIC score (causal-learn's local score
with lambda = c / 2), because the strengths are then estimated by linear regression on
the same variables, so discovery and estimation share one model; the linear probability
model is exact for a binary variable on binary parents only when it is additive, which
is the approximation this makes.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass

import numpy as np

from erci.causal.discovery.endpoints import ARROW, CIRCLE, TAIL, Knowledge, MixedGraph
from erci.causal.discovery.fci_rules import FinalOrientation, arrowhead_allowed, orient_knowledge
from erci.causal.discovery.ges import BicScore, ges
from erci.causal.discovery.graph import PagEdge

log = logging.getLogger(__name__)

_MARKS = {TAIL: "tail", ARROW: "arrow", CIRCLE: "circle"}


@dataclass
class GfciResult:
    edges: list[PagEdge]
    sepsets: dict[tuple[str, str], list[str]]  # for the CPDAG edges step 2 removed
    ges_edges: list[tuple[str, str, str]]  # (a, b, "-->" | "---") from the GES CPDAG


class GreedySepsets:
    """Separating sets found on demand against a live graph (Tetrad's SepsetsGreedy).

    For i, k: at each size d = 0, 1, ... the subsets of adj(i) \\ {k}, then of adj(k) \\ {i},
    in index order; the first with i _||_ k | S (p > alpha) is returned. A member that
    knowledge forbids as a parent of the side it was drawn from is left out of S.
    """

    def __init__(self, graph: MixedGraph, data: np.ndarray, alpha: float, depth: int, kn: Knowledge):
        from causallearn.utils.cit import CIT

        self.graph, self.alpha, self.depth, self.kn = graph, alpha, depth, kn
        self._cit = CIT(data, method="fisherz")

    def independent(self, i: int, k: int, s: frozenset[int]) -> bool:
        return float(self._cit(i, k, sorted(s))) > self.alpha

    def __call__(self, i: int, k: int) -> frozenset[int] | None:
        pools = [(sorted(self.graph.adj[i] - {k}), i), (sorted(self.graph.adj[k] - {i}), k)]
        max_size = max(len(pool) for pool, _ in pools)
        if self.depth >= 0:
            max_size = min(max_size, self.depth)
        for size in range(max_size + 1):
            for pool, side in pools:
                if size > len(pool):
                    continue
                for subset in itertools.combinations(pool, size):
                    s = frozenset(z for z in subset if not self.kn.is_forbidden(z, side))
                    if self.independent(i, k, s):
                        return s
        return None


def gfci(data: np.ndarray, names: list[str], alpha: float = 0.05, forbidden_parents_of: list[str] | None = None,
         depth: int = -1, max_path_length: int = -1, penalty_discount: float = 1.0,
         max_degree: int | None = None, faithfulness_assumed: bool = True,
         complete_rules: bool = True) -> GfciResult:
    """Run GFCI on ``data`` (rows = samples) with column ``names``.

    ``forbidden_parents_of``: variables that cause nothing (e.g. the outcome R): no edge
    may leave them, so the mark at such a variable is always an arrowhead (``F <-> R``
    stays possible: a hidden common cause is compatible with the knowledge).
    ``penalty_discount`` is Tetrad's c (BIC penalty c k log n); ``max_degree`` caps GES's
    node degree (default ceil(ln n), as FGES); ``depth`` caps conditioning-set sizes.
    """
    data = np.asarray(data, dtype=np.float64)
    n, p = data.shape
    if p != len(names):
        raise ValueError(f"{p} columns but {len(names)} names")
    unknown = sorted(set(forbidden_parents_of or []) - set(names))
    if unknown:
        raise ValueError(f"forbidden_parents_of names unknown variables {unknown} (columns: {names})")
    idx_of = {nm: i for i, nm in enumerate(names)}
    kn = Knowledge.sinks([idx_of[s] for s in forbidden_parents_of or []], p)

    # 1. GES with the knowledge.
    cpdag = ges(BicScore(data, penalty_discount), p, kn, max_degree, faithfulness_assumed)
    ges_edges = []
    for a, b in cpdag.edges():
        if cpdag.is_directed(a, b):
            ges_edges.append((names[a], names[b], "-->"))
        elif cpdag.is_directed(b, a):
            ges_edges.append((names[b], names[a], "-->"))
        else:
            ges_edges.append((names[a], names[b], "---"))

    # 2. Remove the CPDAG adjacencies of triangles that a sepset separates.
    pag = cpdag.copy()
    sepset = GreedySepsets(pag, data, alpha, depth, kn)
    removed: dict[tuple[str, str], list[str]] = {}
    for b in range(p):
        for a, c in itertools.combinations(cpdag.neighbours(b), 2):
            if pag.adjacent(a, c) and cpdag.adjacent(a, c):
                found = sepset(a, c)
                if found is not None:
                    pag.remove(a, c)
                    removed[(names[a], names[c])] = removed[(names[c], names[a])] = [names[z] for z in sorted(found)]

    # 3. o-o everywhere, then the knowledge.
    for a, b in pag.edges():
        pag.add(a, b, CIRCLE, CIRCLE)
    orient_knowledge(pag, kn)

    # 4. GFCI's R0.
    for b in range(p):
        for a, c in itertools.combinations(pag.neighbours(b), 2):
            if cpdag.is_def_collider(a, b, c):
                _collider(pag, kn, a, b, c)
            elif cpdag.adjacent(a, c) and not pag.adjacent(a, c):
                found = sepset(a, c)
                if found is not None and b not in found:
                    _collider(pag, kn, a, b, c)

    # 5. The final orientation rules.
    FinalOrientation(kn, sepset, complete_rules, max_path_length).run(pag)

    edges = [PagEdge(names[a], names[b], _MARKS[pag.mark(b, a)], _MARKS[pag.mark(a, b)]).canonical()
             for a, b in pag.edges()]
    edges.sort(key=lambda e: (idx_of[e.a], idx_of[e.b]))
    return GfciResult(edges, removed, ges_edges)


def _collider(pag: MixedGraph, kn: Knowledge, a: int, b: int, c: int) -> None:
    """a *-> b <-* c, or nothing when knowledge refuses either arrowhead."""
    if arrowhead_allowed(pag, a, b, kn) and arrowhead_allowed(pag, c, b, kn):
        pag.set_mark(a, b, ARROW)
        pag.set_mark(c, b, ARROW)
