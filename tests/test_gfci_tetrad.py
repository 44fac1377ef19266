"""Agreement with Tetrad's GFci (tetrad-port) on random graphs with hidden confounders.

Runs only where tetrad-port (0.3.1, built from its sdist against Eigen 3.4; see
docs/gfci.md) is installed in some interpreter named by the environment variable
ERCI_TETRAD_PYTHON; skipped otherwise, so CI never depends on it. scripts/compare_tetrad.py reports the same
measures on more graphs.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from erci.causal.discovery.gfci import gfci
from scripts.compare_tetrad import OUTCOME, compare, erci_marks, random_graph, run_tetrad

TETRAD = os.environ.get("ERCI_TETRAD_PYTHON")


def _has_tetrad() -> bool:
    if not TETRAD:
        return False
    return subprocess.run([TETRAD, "-c", "import tetrad_port"], capture_output=True).returncode == 0


@pytest.mark.skipif(not _has_tetrad(), reason="set ERCI_TETRAD_PYTHON to a python with tetrad-port")
@pytest.mark.parametrize("binary", [False, True])
def test_agrees_with_tetrad_on_random_latent_graphs(binary: bool):
    rng = np.random.default_rng(20 + binary)
    truths = [random_graph(rng, int(rng.integers(5, 10)), 1000, binary) for _ in range(30)]
    with tempfile.TemporaryDirectory() as tmp:
        csvs = [Path(tmp) / f"g{i}.csv" for i in range(len(truths))]
        for t, c in zip(truths, csvs, strict=True):
            t.data.to_csv(c, index=False)
        ref = run_tetrad(TETRAD, csvs, 0.05, 1.0)
    rows = []
    for t, c in zip(truths, csvs, strict=True):
        res = gfci(t.data.to_numpy(), list(t.data.columns), forbidden_parents_of=[OUTCOME])
        rows.append(compare(erci_marks(res.edges), ref[str(c)]))
    agree = sum(r["endpoints_agree"] for r in rows) / sum(r["endpoints"] for r in rows)
    assert np.mean([r["f1"] for r in rows]) >= 0.98
    assert agree >= 0.95
    assert np.mean([r["r_identical"] for r in rows]) >= 0.9
