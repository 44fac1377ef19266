"""Causal strengths by the do-operator on the resolved DAG (paper Eqs. 4-5).

Edge strength of ``X -> Y``: the *direct* effect
``E[Y | do(X=1), do(Z)] - E[Y | do(X=0), do(Z)]`` with Z the other parents of Y. In a
linear model this is the coefficient of X when Y is regressed on all its parents (with
an intercept), which is what is computed. Adjusting only for X's own parents would give
X's total effect and double-count the mediated paths that Eq. 5 adds.

Path strength = product of its edges' strengths (Eq. 4); total strength of A on R = sum
over all directed paths A ~> R (Eq. 5), i.e. A's total effect on R. A variable with no
directed path to R has strength 0.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace

import networkx as nx
import numpy as np

from erci.causal.graph import DagEdge

log = logging.getLogger(__name__)


@dataclass
class Effects:
    edges: list[DagEdge]
    total: dict[str, float]
    dropped_for_cycles: list[DagEdge]
    paths: dict[str, list[tuple[list[str], float]]]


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


def total_strengths(edges: list[DagEdge], outcome: str, variables: list[str]) -> tuple[dict[str, float], dict]:
    """Eq. 5: sum over directed paths to the outcome of the product of edge strengths."""
    g = nx.DiGraph()
    g.add_nodes_from(variables)
    for e in edges:
        g.add_edge(e.source, e.target, strength=e.strength)
    total: dict[str, float] = {}
    paths: dict[str, list[tuple[list[str], float]]] = {}
    for v in variables:
        if v == outcome:
            continue
        found = []
        if g.has_node(outcome) and nx.has_path(g, v, outcome):
            for path in nx.all_simple_paths(g, v, outcome):
                s = float(np.prod([g.edges[u, w]["strength"] for u, w in zip(path, path[1:], strict=False)]))
                found.append((path, s))
        paths[v] = found
        total[v] = float(sum(s for _, s in found))
    return total, paths


def estimate_effects(data: dict[str, np.ndarray], edges: list[DagEdge], outcome: str,
                     variables: list[str]) -> Effects:
    acyclic, dropped = break_cycles(data, edges)
    total, paths = total_strengths(acyclic, outcome, variables)
    return Effects(acyclic, total, dropped, paths)
