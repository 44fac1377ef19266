"""Analysis commands that find no runs say which command to run instead, in one line."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from erci.analysis.runs import REFERENCE, no_runs_error
from tests.conftest import ROOT

CLIS = {"tables": ["--out", "{tmp}/t"], "plots": ["--tables", "{tmp}/t", "--out", "{tmp}/f"],
        "verdict": ["--out", "{tmp}/v"], "compare": ["--reference", str(ROOT / REFERENCE / "raw" / "quick")]}


def _cli(module: str, runs: Path, tmp: Path) -> subprocess.CompletedProcess:
    args = [a.format(tmp=tmp) for a in CLIS[module]]
    return subprocess.run([sys.executable, "-m", f"erci.analysis.{module}", "--runs", str(runs), *args],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("module", sorted(CLIS))
def test_missing_runs_name_the_directory_and_what_to_run(module, tmp_path):
    runs = tmp_path / "results" / "raw" / "quick"  # a fresh clone's RESULTS: nothing trained yet
    proc = _cli(module, runs, tmp_path)
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert f"--runs {runs}: no such directory" in proc.stderr
    assert f"`make reproduce-table1 PROFILE=quick RESULTS={tmp_path / 'results'}`" in proc.stderr
    if module == "compare":  # the reference compared with itself says nothing
        assert "RUNS=" not in proc.stderr
    else:
        target = "verdict" if module == "verdict" else "tables plots"
        assert f"`make {target} PROFILE=quick RUNS=results/reference/raw/quick`" in proc.stderr


def test_empty_run_root_gets_the_same_hint(tmp_path):
    runs = tmp_path / "results" / "raw" / "quick"
    runs.mkdir(parents=True)
    proc = _cli("tables", runs, tmp_path)
    assert proc.returncode != 0 and "Traceback" not in proc.stderr
    assert f"--runs {runs}: no runs (episodes.csv) under it; train its runs with" in proc.stderr


def test_hint_follows_the_layout():
    # the default RESULTS needs no RESULTS= in the command
    assert no_runs_error(Path("results/raw/quick"), "no such directory") == (
        "error: --runs results/raw/quick: no such directory; train its runs with "
        "`make reproduce-table1 PROFILE=quick`, or read the committed ones with "
        "`make tables plots PROFILE=quick RUNS=results/reference/raw/quick`")
    # a profile the reference does not hold, and the reference's own path: nothing committed to offer
    assert "RUNS=" not in no_runs_error(Path("results/raw/nosuch"), "no such directory")
    committed = no_runs_error(ROOT / REFERENCE / "raw" / "quick", "no runs (episodes.csv) under it")
    assert "RUNS=" not in committed and "PROFILE=quick" in committed
    # no <results>/raw/<profile> in the path: the layout a run root has
    hint = no_runs_error(Path("/tmp/x"), "no such directory")
    assert "give the root of a profile's runs, e.g. results/raw/quick" in hint


def test_make_reads_runs_and_writes_outside_the_reference():
    proc = subprocess.run(["make", "-n", "tables", "plots", "verdict", "RUNS=results/reference/raw/quick"],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    cmds = [line for line in proc.stdout.splitlines() if "-m erci.analysis." in line]
    assert len(cmds) == 3 and all("--runs results/reference/raw/quick " in c for c in cmds)
    outs = [c.split(" --out ", 1)[1].split()[0] for c in cmds]
    assert outs == ["results/tables/quick", "results/figures/quick", "results/tables/quick/verdict"]
