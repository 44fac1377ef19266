"""`make reproduce-table1` trains into RESULTS (git-ignored), never into the committed
reference, builds tables and figures from the new runs and compares them with a reference;
`make update-reference` is the one way to change a reference."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.conftest import ROOT, compose_cfg

# One real cell of the Table 1 sweep (an environment of the paper: the figures need one), small enough for a test.
CELL = "env=reacher algo=td3 buffer=uniform env.max_episode_steps=20 env.learning_starts=20"


def _ignored(path: str) -> bool:
    return subprocess.run(["git", "check-ignore", "-q", path], cwd=ROOT).returncode == 0


def test_runs_go_to_an_ignored_directory_apart_from_the_reference():
    cfg = compose_cfg(["+experiment=table1"])
    assert cfg.results_dir == "results/raw"
    for user in ("results/raw/quick/reacher/td3-erci/seed_0/episodes.csv", "results/tables/quick/table1.csv",
                 "results/figures/quick/curves_all.pdf", "results/raw/.hydra/multirun.yaml"):
        assert _ignored(user), user
    for ref in ("results/reference/raw/quick/reacher/td3-erci/seed_0/episodes.csv",
                "results/reference/tables/quick/table1.csv"):
        assert not _ignored(ref), ref
    assert _ignored("results/reference/raw/quick/reacher/td3-erci/seed_0/checkpoint.pt")
    tracked = subprocess.run(["git", "ls-files", "results"], cwd=ROOT, capture_output=True, text=True).stdout.split()
    assert tracked and all(p.startswith("results/reference/") for p in tracked)
    assert not any("/.hydra/" in p or p.endswith("multirun.yaml") for p in tracked)


def _make(target: str, tmp_path, *args: str) -> subprocess.CompletedProcess:
    stamp = tmp_path / "installed"
    stamp.touch()  # newer than pyproject.toml: make uses this interpreter, builds no .venv
    return subprocess.run(["make", "--no-print-directory", target, f"PY={sys.executable}", f"STAMP={stamp}",
                           "PROFILE=smoke", "JOBS=1", f"RESULTS={tmp_path / 'mine'}",
                           f"REFERENCE={tmp_path / 'reference'}", *args],
                          cwd=ROOT, capture_output=True, text=True, timeout=900)


@pytest.mark.slow
def test_reproduce_trains_builds_compares_and_updates_the_reference_only_when_asked(tmp_path):
    reference_raw = subprocess.run(["git", "ls-files", "-s", "results/reference"], cwd=ROOT, capture_output=True,
                                   text=True).stdout
    proc = _make("reproduce-table1", tmp_path, f"OVERRIDES={CELL}")
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-3000:]
    run = tmp_path / "mine" / "raw" / "smoke" / "reacher" / "td3-uniform" / "seed_0"
    assert (run / "summary.json").exists() and "already complete" not in out
    assert (tmp_path / "mine" / "tables" / "smoke" / "table1.csv").exists()
    assert any((tmp_path / "mine" / "figures" / "smoke").glob("*.pdf"))
    assert "no committed reference for PROFILE=smoke" in out
    assert not (tmp_path / "reference").exists()

    upd = _make("update-reference", tmp_path)
    assert upd.returncode == 0, upd.stderr
    ref_run = tmp_path / "reference" / "raw" / "smoke" / "reacher" / "td3-uniform" / "seed_0"
    assert sorted(p.name for p in ref_run.iterdir()) == ["config.yaml", "episodes.csv", "summary.json"]

    again = _make("reproduce-table1", tmp_path, f"OVERRIDES={CELL}")
    assert again.returncode == 0, again.stderr[-3000:]
    assert "already complete" in again.stdout + again.stderr and "identical" in again.stdout
    # nothing of the committed reference changed: not its files, not its index entries
    assert subprocess.run(["git", "ls-files", "-s", "results/reference"], cwd=ROOT, capture_output=True,
                          text=True).stdout == reference_raw
    assert subprocess.run(["git", "diff", "--quiet", "--", "results/reference/raw"], cwd=ROOT).returncode == 0
