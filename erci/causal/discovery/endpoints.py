"""A small mixed graph with endpoint marks, and "forbidden edge" background knowledge.

Shared by the GES search (a CPDAG: tails and arrowheads) and the FCI orientation rules
(a PAG: tails, arrowheads and circles). Nodes are column indices. ``mark(a, b)`` is the
mark at ``b`` on the edge a *-* b (Tetrad's ``getEndpoint(a, b)``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

NONE, TAIL, ARROW, CIRCLE = 0, 1, 2, 3


@dataclass(frozen=True)
class Knowledge:
    """Background knowledge: the direct edges ``a -> b`` that may not be in the graph."""

    forbidden: frozenset[tuple[int, int]] = field(default_factory=frozenset)

    @classmethod
    def sinks(cls, sinks: list[int], p: int) -> Knowledge:
        """``s`` causes nothing: every edge out of ``s`` is forbidden."""
        return cls(frozenset((s, j) for s in sinks for j in range(p) if j != s))

    def is_forbidden(self, a: int, b: int) -> bool:
        return (a, b) in self.forbidden

    @property
    def empty(self) -> bool:
        return not self.forbidden


class MixedGraph:
    """Adjacency sets plus a mark matrix; ``m[a][b]`` is the mark at b on edge a-b."""

    def __init__(self, p: int):
        self.p = p
        self.m = [[NONE] * p for _ in range(p)]
        self.adj: list[set[int]] = [set() for _ in range(p)]

    def copy(self) -> MixedGraph:
        g = MixedGraph(self.p)
        g.m = [row[:] for row in self.m]
        g.adj = [set(s) for s in self.adj]
        return g

    def add(self, a: int, b: int, mark_at_a: int, mark_at_b: int) -> None:
        self.m[b][a], self.m[a][b] = mark_at_a, mark_at_b
        self.adj[a].add(b)
        self.adj[b].add(a)

    def add_directed(self, a: int, b: int) -> None:
        self.add(a, b, TAIL, ARROW)

    def add_undirected(self, a: int, b: int) -> None:
        self.add(a, b, TAIL, TAIL)

    def remove(self, a: int, b: int) -> None:
        self.m[a][b] = self.m[b][a] = NONE
        self.adj[a].discard(b)
        self.adj[b].discard(a)

    def mark(self, a: int, b: int) -> int:
        return self.m[a][b]

    def set_mark(self, a: int, b: int, mark: int) -> None:
        """Set the mark at ``b`` on the existing edge a *-* b."""
        self.m[a][b] = mark

    def adjacent(self, a: int, b: int) -> bool:
        return b in self.adj[a]

    def neighbours(self, a: int) -> list[int]:
        return sorted(self.adj[a])

    def edges(self) -> list[tuple[int, int]]:
        return [(a, b) for a in range(self.p) for b in sorted(self.adj[a]) if a < b]

    def is_directed(self, a: int, b: int) -> bool:
        """a --> b."""
        return self.m[a][b] == ARROW and self.m[b][a] == TAIL

    def is_undirected(self, a: int, b: int) -> bool:
        return b in self.adj[a] and self.m[a][b] == TAIL and self.m[b][a] == TAIL

    def parents(self, b: int) -> list[int]:
        return [a for a in sorted(self.adj[b]) if self.is_directed(a, b)]

    def is_def_collider(self, a: int, b: int, c: int) -> bool:
        return (b in self.adj[a] and b in self.adj[c]
                and self.m[a][b] == ARROW and self.m[c][b] == ARROW)

    def is_clique(self, nodes: set[int] | frozenset[int]) -> bool:
        v = sorted(nodes)
        return all(v[j] in self.adj[v[i]] for i in range(len(v)) for j in range(i + 1, len(v)))

    def has_directed_path(self, a: int, b: int) -> bool:
        """A directed path a --> ... --> b of at least one edge."""
        stack, seen = [a], {a}
        while stack:
            t = stack.pop()
            for c in self.adj[t]:
                if self.is_directed(t, c):
                    if c == b:
                        return True
                    if c not in seen:
                        seen.add(c)
                        stack.append(c)
        return False
