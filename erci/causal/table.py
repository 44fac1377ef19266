"""Causal analysis of a table of variables: GFCI PAG -> resolved DAG -> strengths.

This is the part of the module that does not care where the variables came from: the
TSCF pipeline feeds it presence indicators and returns, the CLI feeds it a user's CSV.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from erci.causal.discovery.gfci import GfciResult, gfci
from erci.causal.discovery.graph import DagEdge, PagEdge
from erci.causal.discovery.pag import Precedence, resolve_pag
from erci.causal.effects import Effects, estimate_effects


@dataclass
class TableAnalysis:
    variables: list[str]
    outcome: str
    pag: list[PagEdge]
    dag: list[DagEdge]
    latent: list[PagEdge]
    dropped_for_cycles: list[DagEdge]
    total: dict[str, float]
    paths: dict[str, list[tuple[list[str], float]]]
    notes: list[str]
    n_paths: dict[str, int] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "variables": self.variables,
            "outcome": self.outcome,
            "pag": [{**e.to_dict(), "text": str(e)} for e in self.pag],
            "dag": [e.to_dict() for e in self.dag],
            "latent": [str(e) for e in self.latent],
            "dropped_for_cycles": [e.to_dict() for e in self.dropped_for_cycles],
            "total_strength": self.total,
            # Only the strongest paths (effects.TOP_PATHS, plus a direct edge): the record
            # stays bounded however many paths the DAG has; n_paths says how many there are.
            "paths": {k: [{"path": p, "strength": s} for p, s in v] for k, v in self.paths.items()},
            "n_paths": self.n_paths,
            "notes": self.notes,
        }


def outcome_pag(data: np.ndarray, names: list[str], outcome: str | None, alpha: float = 0.05,
                penalty_discount: float = 1.0) -> GfciResult:
    """GFCI with the knowledge the pipeline uses: the outcome causes nothing (none when None)."""
    return gfci(data, names, alpha=alpha, forbidden_parents_of=[outcome] if outcome is not None else None,
                penalty_discount=penalty_discount)


def analyse_table(columns: dict[str, np.ndarray], outcome: str, precedence: Precedence, order: list[str],
                  alpha: float = 0.05, penalty_discount: float = 1.0) -> TableAnalysis:
    """Run GFCI with "the outcome causes nothing", resolve the PAG, estimate strengths."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=np.float64) for n in names])
    t0 = time.perf_counter()
    result = outcome_pag(data, names, outcome, alpha=alpha, penalty_discount=penalty_discount)
    t1 = time.perf_counter()
    res = resolve_pag(result.edges, outcome, precedence, order)
    eff: Effects = estimate_effects(columns, res.edges, outcome, names)
    t2 = time.perf_counter()
    return TableAnalysis(names, outcome, result.edges, eff.edges, res.latent, eff.dropped_for_cycles,
                         eff.total, eff.paths, res.notes, eff.n_paths,
                         {"gfci_s": t1 - t0, "strengths_s": t2 - t1})
