"""GFCI (Ogarrio, Spirtes & Ramsey 2016) composed from causal-learn's parts.

causal-learn ships GES and FCI but no GFCI. This follows Tetrad's GFci:

1. GES with the BIC score gives a CPDAG (its adjacencies and unshielded colliders).
2. Every GES adjacency x - y is removed if some subset S of the adjacents of x (or of y)
   makes x and y conditionally independent; S is recorded as their sepset.
3. All remaining edges are reoriented o-o; background knowledge is applied.
4. Unshielded triples a *-* b *-* c are oriented as colliders a *-> b <-* c when b is a
   collider in the GES graph, or when a - c was removed in step 2 and b is not in
   their sepset (GFCI's modified R0).
5. FCI's final orientation rules R1-R10 (causal-learn's implementations).

Choice of test and score: the treatments are binary presence indicators and the outcome
a continuous return. We use the linear-Gaussian pair, Fisher-z partial-correlation tests
and the BIC score, because the strengths are then estimated by linear regression on the
same variables, so discovery and estimation share one model; the linear probability
model is exact for a binary variable on binary parents only when it is additive, which
is the approximation this makes. (causal-learn reads the test from the keyword
``independence_test_method``; other keywords are silently ignored.)
"""

from __future__ import annotations

import contextlib
import io
import itertools
import logging
from dataclasses import dataclass

import numpy as np

from erci.causal.graph import ARROW, CIRCLE, TAIL, PagEdge

log = logging.getLogger(__name__)


@dataclass
class GfciResult:
    edges: list[PagEdge]
    sepsets: dict[tuple[str, str], list[str]]
    ges_edges: list[tuple[str, str, str]]  # (a, b, "-->" | "---") from the GES CPDAG


def _mark(endpoint) -> str:  # noqa: ANN001 (causal-learn Endpoint)
    from causallearn.graph.Endpoint import Endpoint

    for ep, mark in ((Endpoint.TAIL, TAIL), (Endpoint.ARROW, ARROW), (Endpoint.CIRCLE, CIRCLE)):
        if endpoint == ep:
            return mark
    raise ValueError(f"unexpected PAG endpoint {endpoint}")


def gfci(data: np.ndarray, names: list[str], alpha: float = 0.05, forbidden_parents_of: list[str] | None = None,
         depth: int = -1, max_path_length: int = -1, penalty_discount: float = 1.0) -> GfciResult:
    """Run GFCI on ``data`` (rows = samples) with column ``names``.

    ``forbidden_parents_of``: variables that cause nothing (e.g. the outcome R): no edge
    may leave them, so the mark at such a variable is always an arrowhead.
    """
    from causallearn.graph.Edge import Edge
    from causallearn.graph.Endpoint import Endpoint
    from causallearn.graph.GeneralGraph import GeneralGraph
    from causallearn.graph.GraphNode import GraphNode
    from causallearn.search.ConstraintBased import FCI
    from causallearn.search.ScoreBased.GES import ges
    from causallearn.utils.cit import CIT
    from causallearn.utils.PCUtils.BackgroundKnowledge import BackgroundKnowledge

    data = np.asarray(data, dtype=np.float64)
    n, p = data.shape
    if p != len(names):
        raise ValueError(f"{p} columns but {len(names)} names")
    sinks = set(forbidden_parents_of or [])

    # 1. GES (BIC). causal-learn prints progress; keep the caller's stdout clean.
    with contextlib.redirect_stdout(io.StringIO()):
        record = ges(data, score_func="local_score_BIC", node_names=list(names),
                     lambda_value=penalty_discount if penalty_discount != 1.0 else None)
    ges_graph = record["G"]
    g_nodes = ges_graph.get_nodes()
    name_of = {node: node.get_name() for node in g_nodes}
    idx_of = {nm: i for i, nm in enumerate(names)}
    ges_adj = {nm: set() for nm in names}
    ges_edges: list[tuple[str, str, str]] = []
    for e in ges_graph.get_graph_edges():
        a, b = name_of[e.get_node1()], name_of[e.get_node2()]
        ges_adj[a].add(b)
        ges_adj[b].add(a)
        if e.get_endpoint1() == Endpoint.TAIL and e.get_endpoint2() == Endpoint.ARROW:
            ges_edges.append((a, b, "-->"))
        elif e.get_endpoint1() == Endpoint.ARROW and e.get_endpoint2() == Endpoint.TAIL:
            ges_edges.append((b, a, "-->"))
        else:
            ges_edges.append((a, b, "---"))
    ges_parents = {nm: {s for s, t, k in ges_edges if k == "-->" and t == nm} for nm in names}

    # 2. Remove GES adjacencies that a subset of adjacents separates.
    cit = CIT(data, method="fisherz")
    adj = {nm: set(v) for nm, v in ges_adj.items()}
    sepsets: dict[tuple[str, str], list[str]] = {}
    for a, b in _pairs(ges_adj):
        found = _find_sepset(cit, idx_of, a, b, ges_adj, alpha, depth)
        if found is not None:
            adj[a].discard(b)
            adj[b].discard(a)
            sepsets[(a, b)] = sepsets[(b, a)] = found

    # 3. A fresh graph with the remaining adjacencies, all o-o.
    nodes = []
    for i, nm in enumerate(names):
        node = GraphNode(nm)
        node.add_attribute("id", i)
        nodes.append(node)
    node_of = {nm: nodes[i] for i, nm in enumerate(names)}
    graph = GeneralGraph(nodes)
    for a, b in _pairs(adj):
        graph.add_edge(Edge(node_of[a], node_of[b], Endpoint.CIRCLE, Endpoint.CIRCLE))

    bk = None
    if sinks:
        bk = BackgroundKnowledge()
        for s in sinks:
            for other in names:
                if other != s:
                    bk.add_forbidden_by_node(node_of[s], node_of[other])
        # "s causes nothing": s is no ancestor of its neighbours, so an arrowhead at s.
        for s in sinks:
            for other in adj[s]:
                _arrow_at(graph, node_of[other], node_of[s])

    # 4. GFCI's modified R0.
    for b in names:
        neighbours = sorted(adj[b])
        for a, c in itertools.combinations(neighbours, 2):
            if c in adj[a]:
                continue  # shielded
            ges_collider = a in ges_parents[b] and c in ges_parents[b]
            removed = c in ges_adj[a]
            if ges_collider or (removed and b not in sepsets.get((a, c), [b])):
                for x in (a, c):
                    if FCI.is_arrow_point_allowed(node_of[x], node_of[b], graph, bk):
                        _arrow_at(graph, node_of[x], node_of[b])

    # 5. FCI's final orientation rules, as causal-learn's fci() runs them.
    sep_idx = {(idx_of[a], idx_of[b]): {idx_of[s] for s in ss} for (a, b), ss in sepsets.items()}
    with contextlib.redirect_stdout(io.StringIO()):
        change, first = True, True
        while change:
            change = False
            change = FCI.rulesR1R2cycle(graph, bk, change, False)
            change = FCI.ruleR3(graph, sep_idx, bk, change, False)
            if change or first:
                change = FCI.ruleR4B(graph, max_path_length, data, cit, alpha, sep_idx, change, bk, False)
                first = False
            change = FCI.ruleR5(graph, change, False)
            change = FCI.ruleR6(graph, change, False)
            change = FCI.ruleR7(graph, change, False)
            change = FCI.rule8(graph, nodes, change)
            change = FCI.rule9(graph, nodes, change)
            change = FCI.rule10(graph, change)

    edges = []
    for e in graph.get_graph_edges():
        a, b = e.get_node1().get_name(), e.get_node2().get_name()
        edges.append(PagEdge(a, b, _mark(e.get_endpoint1()), _mark(e.get_endpoint2())).canonical())
    edges.sort(key=lambda e: (idx_of[e.a], idx_of[e.b]))
    return GfciResult(edges, sepsets, ges_edges)


def _pairs(adj: dict[str, set[str]]) -> list[tuple[str, str]]:
    """Each adjacency once, as a sorted name pair, in a deterministic order."""
    return sorted({(min(x, y), max(x, y)) for x, ys in adj.items() for y in ys})


def _arrow_at(graph, x, y) -> None:  # noqa: ANN001 (causal-learn types)
    """Put an arrowhead at ``y`` on the edge x *-* y, keeping the mark at ``x``."""
    from causallearn.graph.Edge import Edge
    from causallearn.graph.Endpoint import Endpoint

    edge = graph.get_edge(x, y)
    graph.remove_edge(edge)
    graph.add_edge(Edge(x, y, edge.get_proximal_endpoint(x), Endpoint.ARROW))


def _find_sepset(cit, idx_of: dict[str, int], a: str, b: str, adj: dict[str, set[str]],  # noqa: ANN001
                 alpha: float, depth: int) -> list[str] | None:
    """Smallest subset S of adj(a)\\{b} or adj(b)\\{a} with a _||_ b | S (p > alpha)."""
    pools = [sorted(adj[a] - {b}), sorted(adj[b] - {a})]
    max_size = max(len(pl) for pl in pools)
    if depth >= 0:
        max_size = min(max_size, depth)
    for size in range(max_size + 1):
        for pool in pools:
            for s in itertools.combinations(pool, size):
                if cit(idx_of[a], idx_of[b], [idx_of[x] for x in s]) > alpha:
                    return list(s)
    return None
