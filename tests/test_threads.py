"""A causal refresh must not change the run's torch thread count (torch_threads)."""

from __future__ import annotations

import json

from erci.train import SUMMARY
from tests.conftest import run_cli
from tests.test_causal_training import REACHER


def test_erci_run_keeps_torch_threads_after_its_refreshes(tmp_path):
    # A fresh process: the change seen without the guard (torch's OpenMP pool back at every
    # core) happened on the first TICC call of a process only.
    res = run_cli(["algo=td3", "buffer=erci", "profile=smoke", "logging.progress_bar=false", "torch_threads=1",
                   *REACHER, f"results_dir={tmp_path}", f"hydra.run.dir={tmp_path}/hydra"])
    assert res.returncode == 0, res.stderr[-2000:]
    (summary,) = tmp_path.rglob(SUMMARY)
    (records,) = tmp_path.rglob("causal_records.jsonl")
    assert len(records.read_text().splitlines()) == 2  # the refreshes ran
    assert json.loads(summary.read_text())["torch_threads"] == 1
