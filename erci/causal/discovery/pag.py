"""PAG -> DAG resolution (paper Fig. 3, DESIGN §4, step 5).

- ``A o-> B`` (uncertain direct causality) is taken as ``A -> B``;
- ``A o-o B`` and ``A --- B`` (temporal uncertainty) are oriented by temporal order: the
  variable that more often occurs first is the cause (Granger: the future does not cause
  the past);
- ``A <-> B`` (a latent confounder) carries no causal strength: it is dropped from the
  DAG and kept in the explanation, ``F <-> R`` included (this rule comes first);
- any other edge that touches the outcome points into it.

Each resolved edge records the rule that produced it, for the explanation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from erci.causal.discovery.graph import DagEdge, PagEdge

RULE_DIRECTED = "directed in the PAG"
RULE_CIRCLE_ARROW = "o-> taken as ->"
RULE_TAIL_CIRCLE = "--o: tail at the cause"
RULE_TEMPORAL = "o-o oriented by temporal order"
RULE_UNDIRECTED = "--- oriented by temporal order"
RULE_OUTCOME = "points into the outcome"
RULE_LATENT = "<-> latent confounder: no strength"

Precedence = Callable[[str, str], float]
"""P(a occurs before b) among the samples where both occur (0.5 when unknown)."""


@dataclass
class Resolution:
    edges: list[DagEdge]
    latent: list[PagEdge]
    notes: list[str]


def precedence_from_order(order: list[str]) -> Precedence:
    """Precedence given by a fixed temporal order of the variables (the CLI's column order)."""
    pos = {name: i for i, name in enumerate(order)}
    return lambda a, b: 1.0 if pos[a] < pos[b] else 0.0


def resolve_pag(pag: list[PagEdge], outcome: str | None, precedence: Precedence,
                order: list[str]) -> Resolution:
    """Turn PAG edges into directed edges with the rule used for each."""
    pos = {name: i for i, name in enumerate(order)}
    out: list[DagEdge] = []
    latent: list[PagEdge] = []
    notes: list[str] = []
    for raw in pag:
        e = raw.canonical()
        kind = e.kind
        # A hidden common cause carries no strength, at the outcome too: F <-> R says
        # F's association with R is confounded, not that F acts on R.
        if kind == "<->":
            latent.append(e)
            continue
        if outcome is not None and outcome in (e.a, e.b):
            other = e.b if e.a == outcome else e.a
            out.append(DagEdge(other, outcome, RULE_OUTCOME))
            continue
        if kind == "-->":
            out.append(DagEdge(e.a, e.b, RULE_DIRECTED))
        elif kind == "o->":
            out.append(DagEdge(e.a, e.b, RULE_CIRCLE_ARROW))
        elif kind == "--o":
            out.append(DagEdge(e.a, e.b, RULE_TAIL_CIRCLE))
        else:  # o-o or ---
            p = precedence(e.a, e.b)
            first_is_a = p > 0.5 or (p == 0.5 and pos[e.a] < pos[e.b])
            src, dst = (e.a, e.b) if first_is_a else (e.b, e.a)
            rule = RULE_TEMPORAL if kind == "o-o" else RULE_UNDIRECTED
            out.append(DagEdge(src, dst, rule))
            notes.append(f"{e}: P({e.a} first) = {p:.2f} -> {src} -> {dst}")
    return Resolution(out, latent, notes)
