"""erci.analysis.readings sets a reading's runs against the committed paper runs.

Checked on the committed Reacher TD3-ERCI cells, where the truth is known: a copy of them
as a "reading" equals the committed reading exactly, and the same copy with every return
raised beats it in every pair.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from erci.analysis import readings as R
from tests.conftest import ROOT

PAPER = ROOT / "results" / "reference" / "raw" / "paper"


def reading(tmp: Path, name: str, arm: str = "td3-erci", shift: float = 0.0) -> Path:
    root = tmp / "readings"
    dst = root / name / "raw" / "paper" / "reacher" / arm
    shutil.copytree(PAPER / "reacher" / arm, dst)
    if shift:
        for f in dst.glob("seed_*/episodes.csv"):
            df = pd.read_csv(f)
            df["return"] = df["return"] + shift
            df.to_csv(f, index=False)
    return root


def test_a_copy_of_the_committed_runs_equals_them_and_a_raised_copy_beats_them(tmp_path):
    root = reading(tmp_path, "copy")
    reading(tmp_path, "raised", shift=5.0)
    v, d = R.analyse(PAPER, root, reps=500)
    rows = v[v["scope"] == "all"].set_index(["reading", "claim"])
    same = rows.loc[("copy", "TD3-ERCI [copy] vs TD3-ERCI")]
    assert same["poi"] == 0.5 and same["AS"] == pytest.approx(0.0, abs=1e-12)
    # against the baseline the copy gives the committed verdict's P(A > B) (0.48)
    assert rows.loc[("copy", "TD3-ERCI [copy] vs TD3")]["poi"] == pytest.approx(0.48)
    raised = rows.loc[("raised", "TD3-ERCI [raised] vs TD3-ERCI")]
    assert raised["poi"] == 1.0 and raised["poi_lo"] == 1.0 and raised["outcome"] == "reproduced"
    assert raised["AS"] > 0
    # the causal diagnostics of the copy are the committed runs'
    diag = d.set_index(["reading", "arm"])
    assert diag.loc[("copy", "td3-erci")].equals(diag.loc[("committed", "td3-erci")])


def test_cli_writes_the_report_and_refuses_bad_input(tmp_path, capsys):
    root = reading(tmp_path, "copy")
    out = tmp_path / "out"
    assert R.main(["--paper", str(PAPER), "--readings", str(root), "--out", str(out), "--reps", "200"]) == 0
    text = (out / "readings.md").read_text()
    assert "| copy | TD3-ERCI [copy] vs TD3-ERCI | all | 5 / 5 | 0.50" in text
    assert (out / "readings.csv").exists() and (out / "causal.csv").exists()
    # below the minimum seed count no interval is printed, only the point estimate
    assert R.main(["--paper", str(PAPER), "--readings", str(root), "--out", str(out), "--reps", "200",
                   "--min-seeds", "6"]) == 0
    assert "| all | 5 / 5 | 0.50 (no CI: too few seeds) | +0.0 % (no CI: too few seeds) |" in \
        (out / "readings.md").read_text()
    with pytest.raises(SystemExit, match="--readings .*: no such directory"):
        R.main(["--paper", str(PAPER), "--readings", str(tmp_path / "nope"), "--out", str(out)])
    bad = reading(tmp_path / "bad", "uniform_reading", arm="td3-uniform")
    with pytest.raises(SystemExit, match="must be ERCI or PERCI runs"):
        R.main(["--paper", str(PAPER), "--readings", str(bad), "--out", str(out), "--reps", "200"])
