"""GES with the linear-Gaussian BIC score and forbidden-edge knowledge, as Tetrad's FGES runs it.

causal-learn's ``ges`` takes no background knowledge, so with "R causes nothing" it can
return ``R --> F`` (or a collider ``G --> F <-- R``) that GFCI would then have to undo.
This search never inserts a forbidden edge, and keeps an edge pinned to the direction
that knowledge leaves when it turns the current DAG back into a CPDAG, as FGES does.

What follows Tetrad 7.6.3's FGES (tetrad-port 0.3.1):

- score: causal-learn's ``local_score_BIC_from_cov`` with lambda = c / 2. Tetrad's
  SEM-BIC is ``2 L - c k log n``, causal-learn's ``L - lambda (k + 1) log n``: a
  parent's score change is exactly half Tetrad's when lambda = c / 2 (the ``+ 1`` is
  the same for every parent set of a node, so it never changes a decision);
- forward phases: first only pairs whose marginal score change is positive ("effect
  edges", the faithfulness heuristic), then pairs two steps apart through a
  non-collider; each phase is followed by a backward phase; with
  ``faithfulness_assumed=False`` a third phase considers every pair;
- an Insert (x, y, T) takes the T with the best score change, and is dropped if that T
  is not valid (a clique with NA_yx, every semi-directed path y ~> x blocked, no
  forbidden edge); a Delete considers complements of size <= 4 of NA_yx;
- the node degree is capped at ceil(ln n) unless ``max_degree`` says otherwise (FGES's
  default through the score);
- after every step the graph is made a CPDAG again: edges undirected except unshielded
  colliders and edges whose reverse is forbidden, then Meek's rules R1-R4 (arrowheads
  only where knowledge allows them, no cycles).
"""

from __future__ import annotations

import itertools
import math
from collections import deque

import numpy as np

from erci.causal.discovery.endpoints import TAIL, Knowledge, MixedGraph

EFFECT, COVER, ALL = "effect edges", "cover non-colliders", "all pairs"


class BicScore:
    """Cached local BIC scores of a linear-Gaussian SEM (causal-learn's formula)."""

    def __init__(self, data: np.ndarray, penalty_discount: float = 1.0):
        from causallearn.score.LocalScoreFunction import local_score_BIC_from_cov

        if penalty_discount <= 0:
            raise ValueError(f"penalty_discount must be positive, got {penalty_discount}")
        self._f = local_score_BIC_from_cov
        self.n = data.shape[0]
        self._data = (np.cov(data, rowvar=False, ddof=1), self.n)
        self._params = {"lambda_value": penalty_discount / 2.0}
        self._cache: dict[tuple[int, frozenset[int]], float] = {}

    def local(self, y: int, parents: frozenset[int]) -> float:
        key = (y, parents)
        s = self._cache.get(key)
        if s is None:
            s = float(self._f(self._data, y, sorted(parents), self._params))
            self._cache[key] = s
        return s

    def diff(self, x: int, y: int, z: frozenset[int]) -> float:
        """Score change of adding x to y's parents z."""
        return self.local(y, z | {x}) - self.local(y, z)


def ges(score: BicScore, p: int, knowledge: Knowledge | None = None, max_degree: int | None = None,
        faithfulness_assumed: bool = True) -> MixedGraph:
    """The CPDAG (tails and arrowheads) that the FGES-style search ends in."""
    kn = knowledge or Knowledge()
    max_deg = max_degree if max_degree is not None and max_degree > 0 else math.ceil(math.log(score.n))
    g = MixedGraph(p)
    effect = {frozenset((x, y)) for x, y in itertools.combinations(range(p), 2)
              if score.diff(x, y, frozenset()) > 0 or score.diff(y, x, frozenset()) > 0}
    for mode in [EFFECT, COVER] + ([] if faithfulness_assumed else [ALL]):
        _forward(g, score, kn, max_deg, mode, effect)
        _backward(g, score, kn)
    return g


def _na_yx(g: MixedGraph, x: int, y: int) -> frozenset[int]:
    """Undirected neighbours of y that are adjacent to x."""
    return frozenset(z for z in g.adj[y] if z != x and g.is_undirected(y, z) and g.adjacent(z, x))


def _t_neighbours(g: MixedGraph, x: int, y: int) -> list[int]:
    return [z for z in sorted(g.adj[y]) if z != x and g.is_undirected(y, z) and not g.adjacent(z, x)]


def _candidates(g: MixedGraph, y: int, mode: str, effect: set[frozenset]) -> list[int]:
    if mode == EFFECT:
        return [x for x in range(g.p) if frozenset((x, y)) in effect]
    if mode == COVER:
        out = set()
        for n in g.adj[y]:
            for m in g.adj[n]:
                if m != y and not g.adjacent(y, m) and not g.is_def_collider(m, n, y):
                    out.add(m)
        return sorted(out)
    return list(range(g.p))


def _config(g: MixedGraph, x: int, y: int) -> tuple:
    return frozenset(_t_neighbours(g, x, y)), _na_yx(g, x, y), frozenset(g.parents(y))


def _best_insert(g: MixedGraph, score: BicScore, x: int, y: int) -> tuple[float, frozenset[int]]:
    na, tn, pa = _na_yx(g, x, y), _t_neighbours(g, x, y), frozenset(g.parents(y))
    best, best_t = -math.inf, frozenset()
    for size in range(len(tn) + 1):
        for t in itertools.combinations(tn, size):
            bump = score.diff(x, y, na | pa | frozenset(t))
            if bump > best:
                best, best_t = bump, frozenset(t)
    return best, best_t


def _no_semidirected_path(g: MixedGraph, start: int, goal: int, blocked: frozenset[int]) -> bool:
    """True when every semi-directed path start ~> goal passes through ``blocked``."""
    queue, seen = deque([start]), {start}
    while queue:
        t = queue.popleft()
        if t in blocked:
            continue
        if t == goal:
            return False
        for c in g.adj[t]:
            if g.mark(c, t) == TAIL and c not in seen:  # the mark at t is a tail: t --> c or t --- c
                seen.add(c)
                queue.append(c)
    return True


def _valid_insert(g: MixedGraph, kn: Knowledge, x: int, y: int, t: frozenset[int]) -> bool:
    if kn.is_forbidden(x, y) or any(kn.is_forbidden(z, y) for z in t):
        return False
    cond = t | _na_yx(g, x, y)
    return g.is_clique(cond) and _no_semidirected_path(g, y, x, cond)


def _snapshot(g: MixedGraph) -> list[tuple]:
    return [tuple(sorted((b, g.m[a][b], g.m[b][a]) for b in g.adj[a])) for a in range(g.p)]


def _changed(before: list[tuple], g: MixedGraph) -> set[int]:
    after = _snapshot(g)
    return {a for a in range(g.p) if before[a] != after[a]}


def _forward(g: MixedGraph, score: BicScore, kn: Knowledge, max_deg: int, mode: str,
             effect: set[frozenset]) -> None:
    arrows: dict[tuple[int, int], tuple[float, frozenset[int], tuple]] = {}
    dead: dict[tuple[int, int], tuple] = {}  # inserts found invalid, until their configuration changes

    def evaluate_pair(x: int, y: int) -> None:
        arrows.pop((x, y), None)
        if x == y or g.adjacent(x, y) or kn.is_forbidden(x, y):
            return
        cfg = _config(g, x, y)
        if dead.get((x, y)) == cfg:
            return
        bump, t = _best_insert(g, score, x, y)
        if bump > 0:
            arrows[(x, y)] = (bump, t, cfg)

    def evaluate(ys: set[int]) -> None:
        for y in sorted(ys):
            for key in [k for k in arrows if k[1] == y]:
                del arrows[key]
            for x in _candidates(g, y, mode, effect):
                evaluate_pair(x, y)

    evaluate(set(range(g.p)))
    while arrows:
        (x, y), (_, t, cfg) = max(arrows.items(), key=lambda kv: (kv[1][0], -kv[0][0], -kv[0][1]))
        del arrows[(x, y)]
        if g.adjacent(x, y) or len(g.adj[x]) >= max_deg or len(g.adj[y]) >= max_deg:
            continue
        if _config(g, x, y) != cfg:
            evaluate_pair(x, y)
            continue
        if not _valid_insert(g, kn, x, y, t):
            dead[(x, y)] = cfg
            continue
        before = _snapshot(g)
        g.add_directed(x, y)
        for z in t:
            g.add_directed(z, y)
        revert_to_cpdag(g, kn)
        touched = _changed(before, g) | {x, y} | (g.adj[x] & g.adj[y])
        if mode == COVER:  # a node's candidates are its neighbours' neighbours
            touched |= {n for a in touched for n in g.adj[a]}
        evaluate(touched)


def _best_delete(g: MixedGraph, score: BicScore, x: int, y: int) -> tuple[float, frozenset[int]]:
    na, pa = _na_yx(g, x, y), frozenset(g.parents(y))
    best, best_keep = -math.inf, frozenset()
    na_list = sorted(na)
    for size in range(min(4, len(na_list)) + 1):
        for keep in itertools.combinations(na_list, size):
            z = (frozenset(keep) | pa) - {x}
            bump = -score.diff(x, y, z)
            if bump > best:
                best, best_keep = bump, frozenset(keep)
    return best, na - best_keep


def _backward(g: MixedGraph, score: BicScore, kn: Knowledge) -> None:
    arrows: dict[tuple[int, int], tuple[float, frozenset[int], tuple]] = {}

    def evaluate_pair(x: int, y: int) -> None:
        arrows.pop((x, y), None)
        if not g.adjacent(x, y) or g.is_directed(y, x):
            return
        bump, h = _best_delete(g, score, x, y)
        if bump > 0:
            arrows[(x, y)] = (bump, h, (_na_yx(g, x, y), frozenset(g.parents(y))))

    def evaluate(nodes: set[int]) -> None:
        for a in sorted(nodes):
            for b in sorted(g.adj[a]):
                evaluate_pair(a, b)
                evaluate_pair(b, a)

    evaluate(set(range(g.p)))
    while arrows:
        (x, y), (_, h, cfg) = max(arrows.items(), key=lambda kv: (kv[1][0], -kv[0][0], -kv[0][1]))
        del arrows[(x, y)]
        if not g.adjacent(x, y) or g.is_directed(y, x):
            continue
        na = _na_yx(g, x, y)
        if (na, frozenset(g.parents(y))) != cfg:
            evaluate_pair(x, y)
            continue
        if not g.is_clique(na - h) or any(kn.is_forbidden(x, z) or kn.is_forbidden(y, z) for z in h):
            continue
        before = _snapshot(g)
        g.remove(x, y)
        for z in sorted(h):
            if g.is_directed(z, y) or g.is_directed(z, x):
                continue
            if g.is_undirected(y, z):
                g.remove(y, z)
                g.add_directed(y, z)
            if g.is_undirected(x, z):
                g.remove(x, z)
                g.add_directed(x, z)
        revert_to_cpdag(g, kn)
        evaluate(_changed(before, g) | {x, y} | g.adj[x] | g.adj[y])


def revert_to_cpdag(g: MixedGraph, kn: Knowledge) -> None:
    """Keep unshielded colliders and knowledge-pinned edges, undirect the rest, apply Meek R1-R4."""
    colliders = [(a, b, c) for b in range(g.p) for a, c in itertools.combinations(g.parents(b), 2)
                 if not g.adjacent(a, c)]
    for a, b in g.edges():
        for tail, head in ((a, b), (b, a)):
            if g.is_directed(tail, head) and not kn.is_forbidden(head, tail):
                g.add_undirected(tail, head)
    for a, b, c in colliders:
        if kn.is_forbidden(a, b) or kn.is_forbidden(c, b):
            continue
        for s in (a, c):
            if g.is_undirected(s, b):
                g.add_directed(s, b)
    meek(g, kn)


def _direct(g: MixedGraph, kn: Knowledge, a: int, c: int) -> bool:
    if kn.is_forbidden(a, c) or not g.is_undirected(a, c) or g.has_directed_path(c, a):
        return False
    g.add_directed(a, c)
    return True


def meek(g: MixedGraph, kn: Knowledge) -> None:
    """Meek's rules R1-R3 (and R4, which only knowledge can trigger) until nothing changes."""
    oriented = True
    while oriented:
        oriented = False
        for x, y in g.edges():
            if not g.is_undirected(x, y):
                continue
            if (_r1(g, kn, x, y) or _r1(g, kn, y, x) or _r2(g, kn, x, y) or _r3(g, kn, x, y)
                    or _r3(g, kn, y, x) or (not kn.empty and (_r4(g, kn, x, y) or _r4(g, kn, y, x)))):
                oriented = True


def _r1(g: MixedGraph, kn: Knowledge, b: int, c: int) -> bool:
    """a --> b --- c, a and c not adjacent: b --> c."""
    return any(not g.adjacent(a, c) for a in g.parents(b) if a != c) and _direct(g, kn, b, c)


def _r2(g: MixedGraph, kn: Knowledge, a: int, c: int) -> bool:
    """a --> b --> c and a --- c: a --> c (either way round)."""
    for b in sorted(g.adj[a] & g.adj[c]):
        if g.is_directed(a, b) and g.is_directed(b, c) and _direct(g, kn, a, c):
            return True
        if g.is_directed(c, b) and g.is_directed(b, a) and _direct(g, kn, c, a):
            return True
    return False


def _r3(g: MixedGraph, kn: Knowledge, d: int, a: int) -> bool:
    """d --- b --> a <-- c --- d, b and c not adjacent, d --- a: d --> a."""
    common = sorted(g.adj[a] & g.adj[d])
    for b, c in itertools.combinations(common, 2):
        if (not g.adjacent(b, c) and g.is_undirected(d, b) and g.is_undirected(d, c)
                and g.is_directed(b, a) and g.is_directed(c, a) and _direct(g, kn, d, a)):
            return True
    return False


def _r4(g: MixedGraph, kn: Knowledge, a: int, b: int) -> bool:
    """a --- b, d --> c --> b, a --- d, a adjacent to c, b and d not adjacent: a --> b."""
    for c in g.parents(b):
        for d in sorted(g.adj[a] & g.adj[c]):
            if (d != b and not g.adjacent(b, d) and g.is_directed(d, c) and g.is_undirected(a, d)
                    and _direct(g, kn, a, b)):
                return True
    return False
