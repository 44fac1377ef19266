"""A causal refresh must not change the run's torch thread count (torch_threads)."""

from __future__ import annotations

import json

from erci.run.layout import CAUSAL_RECORDS, SUMMARY


def test_erci_run_keeps_torch_threads_after_its_refreshes(erci_run):
    # The shared run is a fresh process at torch_threads=1: the change seen without the
    # guard (torch's OpenMP pool back at every core) happened on a process's first TICC call.
    assert len((erci_run / CAUSAL_RECORDS).read_text().splitlines()) == 2  # the refreshes ran
    assert json.loads((erci_run / SUMMARY).read_text())["torch_threads"] == 1
