"""Plain, JSON-friendly graph types shared by the GFCI, PAG-resolution and effect code."""

from __future__ import annotations

from dataclasses import asdict, dataclass

TAIL, ARROW, CIRCLE = "tail", "arrow", "circle"
_LEFT = {TAIL: "-", ARROW: "<", CIRCLE: "o"}
_RIGHT = {TAIL: "-", ARROW: ">", CIRCLE: "o"}


@dataclass(frozen=True)
class PagEdge:
    """An edge of a PAG: ``mark_a`` is the endpoint mark at ``a``, ``mark_b`` at ``b``."""

    a: str
    b: str
    mark_a: str
    mark_b: str

    def canonical(self) -> PagEdge:
        """Flip ``A <-o B`` style edges so the arrowhead (if only one) is on the right."""
        if (self.mark_a == ARROW and self.mark_b != ARROW) or (
                self.mark_a == CIRCLE and self.mark_b == TAIL):
            return PagEdge(self.b, self.a, self.mark_b, self.mark_a)
        return self

    @property
    def kind(self) -> str:
        e = self.canonical()
        return f"{_LEFT[e.mark_a]}-{_RIGHT[e.mark_b]}"

    def __str__(self) -> str:
        e = self.canonical()
        return f"{e.a} {e.kind} {e.b}"

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class DagEdge:
    """A resolved, directed edge with the rule that produced it and its strength."""

    source: str
    target: str
    rule: str
    strength: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)
