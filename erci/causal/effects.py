"""Causal strengths by the do-operator on the resolved DAG (paper Eqs. 4-5).

Edge strength of ``X -> Y``: the *direct* effect
``E[Y | do(X=1), do(Z)] - E[Y | do(X=0), do(Z)]`` with Z the other parents of Y. In a
linear model this is the coefficient of X when Y is regressed on all its parents (with
an intercept), which is what is computed. Adjusting only for X's own parents would give
X's total effect and double-count the mediated paths that Eq. 5 adds.

Path strength = product of its edges' strengths (Eq. 4); total strength of A on R = sum
over all directed paths A ~> R (Eq. 5), i.e. A's total effect on R. A variable with no
directed path to R has strength 0.

The sum over paths is not enumerated: a DAG can have exponentially many paths (a
complete DAG on 18 nodes has 131k from its first node to its last). With B the matrix
of edge strengths (B[i, j] = strength of i -> j), B is nilpotent on a DAG and the sum
over all paths of the products is ``((I - B)^-1)[A, R]``, O(p^3) for every A at once.
The record keeps only the ``k`` strongest paths of each variable (by |strength|),
found by dynamic programming in topological order, and the exact number of paths.
"""

from __future__ import annotations

import heapq
import logging
from dataclasses import dataclass, field, replace

import networkx as nx
import numpy as np

from erci.causal.discovery.graph import DagEdge

log = logging.getLogger(__name__)

TOP_PATHS = 5
"""How many of a variable's strongest paths to R the record keeps."""


@dataclass
class Effects:
    edges: list[DagEdge]
    total: dict[str, float]
    dropped_for_cycles: list[DagEdge]
    paths: dict[str, list[tuple[list[str], float]]]
    n_paths: dict[str, int] = field(default_factory=dict)


def edge_strengths(data: dict[str, np.ndarray], edges: list[DagEdge]) -> list[DagEdge]:
    """Fill in each edge's direct effect: OLS of the target on all its parents."""
    parents: dict[str, list[str]] = {}
    for e in edges:
        parents.setdefault(e.target, []).append(e.source)
    coef: dict[tuple[str, str], float] = {}
    for target, ps in parents.items():
        y = np.asarray(data[target], dtype=np.float64)
        design = np.column_stack([np.ones_like(y)] + [np.asarray(data[p], dtype=np.float64) for p in ps])
        beta, _, rank, _ = np.linalg.lstsq(design, y, rcond=None)
        if rank < design.shape[1]:
            log.warning("parents of %s are collinear (rank %d of %d): minimum-norm coefficients used",
                        target, rank, design.shape[1])
        for p, b in zip(ps, beta[1:], strict=True):
            coef[(p, target)] = float(b)
    return [replace(e, strength=coef[(e.source, e.target)]) for e in edges]


def break_cycles(data: dict[str, np.ndarray], edges: list[DagEdge]) -> tuple[list[DagEdge], list[DagEdge]]:
    """Drop the weakest edge of each directed cycle until the graph is acyclic."""
    dropped: list[DagEdge] = []
    current = edge_strengths(data, edges)
    while True:
        g = nx.DiGraph([(e.source, e.target) for e in current])
        try:
            cycle = nx.find_cycle(g)
        except nx.NetworkXNoCycle:
            return current, dropped
        in_cycle = {(u, v) for u, v in cycle}
        weakest = min((e for e in current if (e.source, e.target) in in_cycle), key=lambda e: abs(e.strength))
        log.warning("resolution rules made a cycle %s: dropping its weakest edge %s -> %s (%.3g)",
                    " -> ".join(u for u, _ in cycle), weakest.source, weakest.target, weakest.strength)
        dropped.append(weakest)
        current = edge_strengths(data, [e for e in current if e != weakest])


def total_effect_matrix(edges: list[DagEdge], variables: list[str]) -> np.ndarray:
    """T[i, j] = sum over directed paths i ~> j of the product of edge strengths (T[i, i] = 1).

    Raises ValueError when the edges contain a directed cycle (the sum is then not a
    finite sum over paths).
    """
    idx = {v: i for i, v in enumerate(variables)}
    b = np.zeros((len(variables), len(variables)))
    for e in edges:
        b[idx[e.source], idx[e.target]] += e.strength
    if not nx.is_directed_acyclic_graph(nx.DiGraph([(e.source, e.target) for e in edges])):
        raise ValueError("total effects need an acyclic graph (break_cycles first)")
    return np.linalg.solve(np.eye(len(variables)) - b, np.eye(len(variables)))


def strongest_paths(edges: list[DagEdge], outcome: str, variables: list[str], k: int = TOP_PATHS,
                    ) -> tuple[dict[str, list[tuple[list[str], float]]], dict[str, int]]:
    """The ``k`` paths to ``outcome`` of largest |strength| for every variable, and path counts.

    |product| is a product of non-negative factors, so a node's k best paths extend its
    children's k best paths: one pass in reverse topological order, O(E k log k).
    """
    g = nx.DiGraph()
    g.add_nodes_from(variables)
    for e in edges:
        g.add_edge(e.source, e.target, strength=e.strength)
    best: dict[str, list[tuple[list[str], float]]] = {v: [] for v in variables}
    count: dict[str, int] = {v: 0 for v in variables}
    if outcome not in g:
        return {v: [] for v in variables if v != outcome}, {v: 0 for v in variables if v != outcome}
    best[outcome] = [([outcome], 1.0)]
    count[outcome] = 1
    for u in reversed(list(nx.topological_sort(g))):
        if u == outcome:
            continue
        candidates = []
        for w in g.successors(u):
            s = g.edges[u, w]["strength"]
            count[u] += count[w]
            candidates.extend(([u, *path], s * ps) for path, ps in best[w])
        best[u] = heapq.nlargest(k, candidates, key=lambda c: abs(c[1]))
    paths = {v: best[v] for v in variables if v != outcome}
    return paths, {v: count[v] for v in variables if v != outcome}


def total_strengths(edges: list[DagEdge], outcome: str, variables: list[str], k: int = TOP_PATHS,
                    ) -> tuple[dict[str, float], dict[str, list[tuple[list[str], float]]]]:
    """Eq. 5: sum over directed paths to the outcome of the product of edge strengths.

    Returns each variable's total strength and its ``k`` strongest paths; a direct edge
    to the outcome is always among the listed paths (the explanation says whether a
    factor acts directly), so a list holds at most k + 1 paths.
    """
    total, paths, _ = _totals(edges, outcome, variables, k)
    return total, paths


def _totals(edges: list[DagEdge], outcome: str, variables: list[str], k: int,
            ) -> tuple[dict[str, float], dict[str, list[tuple[list[str], float]]], dict[str, int]]:
    names = list(dict.fromkeys([*variables, *(e.source for e in edges), *(e.target for e in edges), outcome]))
    t = total_effect_matrix(edges, names)
    r = names.index(outcome)
    total = {v: float(t[i, r]) for i, v in enumerate(names) if v != outcome and v in variables}
    paths, counts = strongest_paths(edges, outcome, names, k)
    direct = {e.source: e.strength for e in edges if e.target == outcome}
    out: dict[str, list[tuple[list[str], float]]] = {}
    for v in variables:
        if v == outcome:
            continue
        listed = list(paths.get(v, []))
        if v in direct and not any(len(p) == 2 for p, _ in listed):
            listed.append(([v, outcome], direct[v]))
        out[v] = listed
    return total, out, {v: counts[v] for v in variables if v != outcome}


def estimate_effects(data: dict[str, np.ndarray], edges: list[DagEdge], outcome: str,
                     variables: list[str], k: int = TOP_PATHS) -> Effects:
    """Direct effects on the acyclic resolved DAG, total strengths and the strongest paths."""
    acyclic, dropped = break_cycles(data, edges)
    total, paths, n_paths = _totals(acyclic, outcome, variables, k)
    return Effects(acyclic, total, dropped, paths, n_paths)
