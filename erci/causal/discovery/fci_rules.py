"""FCI's final orientation rules (Zhang 2008, R1-R10) with Tetrad's knowledge rule.

causal-learn's rules call ``is_arrow_point_allowed``, which refuses an arrowhead at F on
``R <-o F`` once R -> F is forbidden, although ``F <-> R`` is compatible with "R causes
nothing"; GFCI then ends in ``F --> R`` where a hidden common cause is. These follow
Tetrad's ``FciOrient`` (7.6.3, as tetrad-port 0.3.1 ports it), whose
``isArrowheadAllowed`` allows that arrowhead, with its rule schedule: R1-R3 (and the
discriminating-path rule R4 when something changed or on the first pass) until nothing
changes, then R5 once, R6/R7 until nothing changes, R8-R10 until nothing changes.

Where Tetrad 7.6.3 has a known slip these follow Zhang instead (docs/gfci.md):
R4's collider case orients both arrowheads at the middle node; R6 needs no
non-adjacency; R9/R10 search uncovered potentially directed paths over (node,
predecessor) states, and R10 compares the right endpoints (7.6.3's never fires).
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Callable

from erci.causal.discovery.endpoints import ARROW, CIRCLE, TAIL, Knowledge, MixedGraph

SepsetFinder = Callable[[int, int], "frozenset[int] | None"]


def arrowhead_allowed(g: MixedGraph, x: int, y: int, kn: Knowledge) -> bool:
    """May the mark at ``y`` on x *-* y become an arrowhead (Tetrad's isArrowheadAllowed)?

    An arrowhead at y is refused only where it would make x --> y and x -> y is
    forbidden; with an arrowhead at x, x <-> y is compatible with the knowledge.
    """
    if not g.adjacent(x, y):
        return False
    at_y, at_x = g.mark(x, y), g.mark(y, x)
    if at_y == ARROW:
        return True
    if at_y == TAIL:
        return False
    return not (at_x == TAIL and kn.is_forbidden(x, y))


def orient_knowledge(g: MixedGraph, kn: Knowledge) -> None:
    """A forbidden x -> y leaves an arrowhead at x on any x *-* y (Tetrad's fciOrientbk)."""
    for x, y in sorted(kn.forbidden):
        if g.adjacent(x, y) and arrowhead_allowed(g, y, x, kn):
            g.set_mark(y, x, ARROW)


class FinalOrientation:
    """Apply R1-R10 to a PAG in place; ``sepset(a, b)`` finds a separating set on demand."""

    def __init__(self, kn: Knowledge, sepset: SepsetFinder, complete: bool = True, max_path_length: int = -1):
        self.kn, self.sepset, self.complete, self.max_path_length = kn, sepset, complete, max_path_length
        self.changed = False

    def run(self, g: MixedGraph) -> None:
        self.changed, first = True, True
        while self.changed:
            self.changed = False
            self.r1_r2(g)
            self.r3(g)
            if self.changed or first:
                self.r4(g)
                first = False
        if not self.complete:
            return
        self.r5(g)
        self.changed = True
        while self.changed:
            self.changed = False
            self.r6_r7(g)
        self.changed = True
        while self.changed:
            self.changed = False
            self.r8_r9_r10(g)

    def _arrow(self, g: MixedGraph, x: int, y: int) -> bool:
        if not arrowhead_allowed(g, x, y, self.kn):
            return False
        if g.mark(x, y) != ARROW:
            g.set_mark(x, y, ARROW)
            self.changed = True
        return True

    def _tail(self, g: MixedGraph, x: int, y: int) -> None:
        if g.mark(x, y) != TAIL:
            g.set_mark(x, y, TAIL)
            self.changed = True

    # R1: a *-> b o-* c, a and c not adjacent: b --> c.  R2: a --> b *-> c or a *-> b --> c, a *-o c: a *-> c.
    def r1_r2(self, g: MixedGraph) -> None:
        for b in range(g.p):
            for a, c in itertools.combinations(g.neighbours(b), 2):
                for x, z in ((a, c), (c, a)):
                    if (not g.adjacent(x, z) and g.mark(x, b) == ARROW and g.mark(z, b) == CIRCLE
                            and arrowhead_allowed(g, b, z, self.kn)):
                        g.set_mark(z, b, TAIL)
                        g.set_mark(b, z, ARROW)
                        self.changed = True
                for x, z in ((a, c), (c, a)):
                    if (g.adjacent(x, z) and g.mark(x, z) == CIRCLE and g.mark(x, b) == ARROW
                            and g.mark(b, z) == ARROW and (g.mark(b, x) == TAIL or g.mark(z, b) == TAIL)):
                        self._arrow(g, x, z)

    # R3: a *-> b <-* c, a *-o d o-* c, a and c not adjacent, d *-o b: d *-> b.
    def r3(self, g: MixedGraph) -> None:
        for b in range(g.p):
            into = [a for a in g.neighbours(b) if g.mark(a, b) == ARROW]
            for a, c in itertools.combinations(into, 2):
                if g.adjacent(a, c):
                    continue
                for d in sorted(g.adj[a] & g.adj[c] & g.adj[b]):
                    if g.mark(a, d) == CIRCLE and g.mark(c, d) == CIRCLE and g.mark(d, b) == CIRCLE:
                        self._arrow(g, d, b)

    # R4: a discriminating path <d, ..., a, b, c> for b with b o-> c (Tetrad's form).
    def r4(self, g: MixedGraph) -> None:
        for b in range(g.p):
            for a in g.neighbours(b):
                if g.mark(b, a) != ARROW:
                    continue
                for c in g.neighbours(b):
                    if (c != a and g.mark(c, b) == CIRCLE and g.mark(b, c) == ARROW
                            and g.is_directed(a, c)):
                        self._discriminate(g, a, b, c)

    def _discriminate(self, g: MixedGraph, a: int, b: int, c: int) -> None:
        """Search back from a for the path's far end d (colliders that are parents of c between)."""
        queue, seen = deque([a]), {a, b}
        previous = {a: b}
        c_parents = set(g.parents(c))
        while queue:
            t = queue.popleft()
            for d in g.neighbours(t):
                if d in seen or g.mark(d, t) != ARROW:
                    continue
                previous[d] = t
                if not g.is_def_collider(d, t, previous[t]):
                    continue
                if self.max_path_length >= 0 and _length(previous, d) > self.max_path_length:
                    seen.add(d)
                    continue
                if not g.adjacent(d, c) and d != c:
                    sep = self.sepset(d, c)
                    if sep is not None:
                        if b in sep:  # b is a non-collider on the path: b --> c
                            self._tail(g, c, b)
                            return
                        # a collider: a <-> b <-> c (arrowheads at b from both sides)
                        if arrowhead_allowed(g, c, b, self.kn) and arrowhead_allowed(g, a, b, self.kn):
                            self._arrow(g, c, b)
                            self._arrow(g, a, b)
                seen.add(d)
                if d in c_parents:
                    queue.append(d)

    # R5: a o-o b with an uncovered circle path a o-o g ... t o-o b, g not adj b, t not adj a: all ---.
    def r5(self, g: MixedGraph) -> None:
        for a in range(g.p):
            for b in g.neighbours(a):
                if g.mark(a, b) != CIRCLE or g.mark(b, a) != CIRCLE:
                    continue
                path = _uncovered_circle_path(g, a, b)
                if path:
                    for u, v in [(a, b), *itertools.pairwise(path)]:
                        self._tail(g, u, v)
                        self._tail(g, v, u)

    # R6: a --- b o-* c: b --* c.  R7: a --o b o-* c, a and c not adjacent: b --* c.
    def r6_r7(self, g: MixedGraph) -> None:
        for b in range(g.p):
            for x, z in itertools.permutations(g.neighbours(b), 2):
                if g.mark(b, x) != TAIL or g.mark(z, b) != CIRCLE:
                    continue
                if g.mark(x, b) == TAIL or (g.mark(x, b) == CIRCLE and not g.adjacent(x, z)):
                    self._tail(g, z, b)

    def r8_r9_r10(self, g: MixedGraph) -> None:
        for c in range(g.p):
            for a in g.neighbours(c):
                if (g.mark(a, c) == ARROW and g.mark(c, a) == CIRCLE
                        and not self.r8(g, a, c) and not self.r9(g, a, c)):
                    self.r10(g, a, c)

    # R8: a --> b --> c or a --o b --> c, and a o-> c: a --> c.
    def r8(self, g: MixedGraph, a: int, c: int) -> bool:
        for b in sorted(g.adj[a] & g.adj[c]):
            if g.mark(b, a) == TAIL and g.mark(a, b) != TAIL and g.is_directed(b, c):
                self._tail(g, c, a)
                return True
        return False

    # R9: a o-> c and an uncovered p.d. path <a, b, ..., c> with b not adjacent to c: a --> c.
    def r9(self, g: MixedGraph, a: int, c: int) -> bool:
        for b in g.neighbours(a):
            if b != c and not g.adjacent(b, c) and _pd_edge(g, a, b) and _uncovered_pd_path(g, a, b, c):
                self._tail(g, c, a)
                return True
        return False

    # R10: a o-> c, b --> c <-- t, uncovered p.d. paths a ~> b and a ~> t whose first
    # nodes m != w are not adjacent: a --> c.
    def r10(self, g: MixedGraph, a: int, c: int) -> None:
        into = [x for x in g.neighbours(c) if x != a and g.is_directed(x, c)]
        if len(into) < 2:
            return
        starts = [m for m in g.neighbours(a) if m != c and _pd_edge(g, a, m)]
        for b, t in itertools.combinations(into, 2):
            firsts_b = [m for m in starts if m == b or _uncovered_pd_path(g, a, m, b)]
            firsts_t = [w for w in starts if w == t or _uncovered_pd_path(g, a, w, t)]
            for m in firsts_b:
                for w in firsts_t:
                    if m != w and not g.adjacent(m, w):
                        self._tail(g, c, a)
                        return


def _length(previous: dict[int, int], d: int) -> int:
    n, cur = 0, d
    while cur in previous:
        n += 1
        cur = previous[cur]
    return n


def _pd_edge(g: MixedGraph, u: int, v: int) -> bool:
    """u *-* v can be a step of a potentially directed path u ~> v."""
    return g.mark(v, u) != ARROW and g.mark(u, v) != TAIL


def _uncovered_pd_path(g: MixedGraph, prev: int, start: int, goal: int) -> bool:
    """An uncovered potentially directed path prev, start, ..., goal (prev not on the rest)."""
    queue = deque([(start, prev)])
    seen = {(start, prev)}
    while queue:
        cur, before = queue.popleft()
        for nxt in g.neighbours(cur):
            if nxt in (before, prev) or not _pd_edge(g, cur, nxt) or g.adjacent(nxt, before):
                continue
            if nxt == goal:
                return True
            if (nxt, cur) not in seen:
                seen.add((nxt, cur))
                queue.append((nxt, cur))
    return False


def _uncovered_circle_path(g: MixedGraph, a: int, b: int) -> list[int]:
    """An uncovered o-o path a, g, ..., t, b (>= 3 edges) with g not adj b and t not adj a."""
    def circle(u: int, v: int) -> bool:
        return g.mark(u, v) == CIRCLE and g.mark(v, u) == CIRCLE

    starts = [x for x in g.neighbours(a) if x != b and circle(a, x) and not g.adjacent(x, b)]
    for first in starts:
        queue = deque([(first, a, (a, first))])
        seen = {(first, a)}
        while queue:
            cur, before, path = queue.popleft()
            for nxt in g.neighbours(cur):
                if nxt in path or not circle(cur, nxt) or g.adjacent(nxt, before):
                    continue
                if nxt == b:
                    if len(path) >= 3 and not g.adjacent(cur, a):
                        return [*path, b]
                    continue
                if (nxt, cur) not in seen:
                    seen.add((nxt, cur))
                    queue.append((nxt, cur, (*path, nxt)))
    return []
