"""`make update-reference` replaces one profile's committed reference with finished runs,
copying only the files the reference keeps."""

from __future__ import annotations

from pathlib import Path

import pytest

from erci.analysis.reference import ReferenceError, add, main, update


def _run(root: Path, cell: str, finished: bool = True) -> Path:
    d = root / cell
    d.mkdir(parents=True)
    (d / "episodes.csv").write_text(f"episode,return\n0,{len(cell)}\n")
    (d / "config.yaml").write_text(f"config: {cell}\n")
    for junk in ("checkpoint.pt", "final_model.pt", "train.log", ".lock"):
        (d / junk).write_text("x")
    if finished:
        (d / "summary.json").write_text("{}")
    return d


def test_update_copies_the_reference_files_and_drops_old_cells(tmp_path):
    runs, ref = tmp_path / "raw" / "quick", tmp_path / "reference"
    _run(runs, "reacher/td3-uniform/seed_0")
    _run(runs, "reacher/td3-erci/seed_0")
    (runs.parent / ".hydra" / "quick").mkdir(parents=True)
    stale = ref / "raw" / "quick" / "highway" / "ddpg-per" / "seed_9"
    stale.mkdir(parents=True)
    (stale / "episodes.csv").write_text("old")
    other_profile = ref / "raw" / "paper" / "x" / "episodes.csv"
    other_profile.parent.mkdir(parents=True)
    other_profile.write_text("kept")
    tables = tmp_path / "tables"
    tables.mkdir()
    (tables / "table1.csv").write_text("t")

    n = update(runs, ref, "quick", tables=tables)
    assert n == {"runs": 2, "files": 2 * 3 + 1}
    cell = ref / "raw" / "quick" / "reacher" / "td3-erci" / "seed_0"
    assert sorted(p.name for p in cell.iterdir()) == ["config.yaml", "episodes.csv", "summary.json"]
    assert (cell / "episodes.csv").read_text() == "episode,return\n0,23\n"
    assert not stale.exists() and other_profile.read_text() == "kept"
    assert (ref / "tables" / "quick" / "table1.csv").read_text() == "t"


def test_unfinished_runs_are_refused_and_nothing_changes(tmp_path, capsys):
    runs, ref = tmp_path / "raw" / "quick", tmp_path / "reference"
    _run(runs, "reacher/td3-uniform/seed_0")
    _run(runs, "reacher/td3-uniform/seed_1", finished=False)
    keep = ref / "raw" / "quick" / "a" / "episodes.csv"
    keep.parent.mkdir(parents=True)
    keep.write_text("old")
    with pytest.raises(ReferenceError, match="seed_1"):
        update(runs, ref, "quick")
    assert keep.read_text() == "old"
    assert main(["--runs", str(runs), "--reference", str(ref), "--profile", "quick"]) == 2
    assert "not finished" in capsys.readouterr().err


def test_add_keeps_committed_cells_and_leaves_unfinished_ones_out(tmp_path, capsys):
    runs, ref = tmp_path / "raw" / "paper", tmp_path / "reference"
    _run(runs, "reacher/td3-uniform/seed_0")
    _run(runs, "reacher/td3-erci/seed_0", finished=False)
    committed = ref / "raw" / "paper" / "reacher" / "ddpg-uniform" / "seed_0" / "episodes.csv"
    committed.parent.mkdir(parents=True)
    committed.write_text("kept")
    tables = ref / "tables" / "paper" / "table1.csv"
    tables.parent.mkdir(parents=True)
    tables.write_text("t")

    assert main(["--add", "--runs", str(runs), "--reference", str(ref), "--profile", "paper"]) == 0
    out = capsys.readouterr().out
    assert "added 1 finished run(s)" in out and "1 unfinished left out" in out
    cell = ref / "raw" / "paper" / "reacher" / "td3-uniform" / "seed_0"
    assert sorted(p.name for p in cell.iterdir()) == ["config.yaml", "episodes.csv", "summary.json"]
    assert not (ref / "raw" / "paper" / "reacher" / "td3-erci").exists()
    assert committed.read_text() == "kept" and tables.read_text() == "t"

    # the same cells again: nothing to add, nothing changes
    assert add(runs, ref, "paper") == {"added": [], "same": ["reacher/td3-uniform/seed_0"],
                                       "unfinished": ["reacher/td3-erci/seed_0"]}
    # the reference's own cells as the source: all the same, and no lock file left in them
    raw = ref / "raw" / "paper"
    assert add(raw, ref, "paper") == {"added": [], "same": ["reacher/td3-uniform/seed_0"],
                                      "unfinished": ["reacher/ddpg-uniform/seed_0"]}  # (it has no summary)
    assert not list(raw.rglob(".lock"))


def test_add_refuses_a_committed_cell_with_other_files_before_copying(tmp_path):
    runs, ref = tmp_path / "raw" / "paper", tmp_path / "reference"
    _run(runs, "reacher/td3-uniform/seed_0")
    _run(runs, "reacher/td3-uniform/seed_1")
    other = ref / "raw" / "paper" / "reacher" / "td3-uniform" / "seed_1"
    other.mkdir(parents=True)
    for name in ("episodes.csv", "config.yaml", "summary.json"):
        (other / name).write_text("another run")
    with pytest.raises(ReferenceError, match="seed_1"):
        add(runs, ref, "paper")
    assert not (ref / "raw" / "paper" / "reacher" / "td3-uniform" / "seed_0").exists()
    assert (other / "episodes.csv").read_text() == "another run"


def test_add_copies_each_cell_whole_or_not_at_all(tmp_path):
    runs, ref = tmp_path / "raw" / "paper", tmp_path / "reference"
    _run(runs, "reacher/td3-erci/seed_0")
    broken = _run(runs, "reacher/td3-uniform/seed_0")
    (broken / "causal_records.jsonl").mkdir()  # copying it fails (a directory, not a file)
    with pytest.raises(ReferenceError, match=r"td3-uniform/seed_0.*nothing of it was added.*td3-erci/seed_0"):
        add(runs, ref, "paper")
    raw = ref / "raw" / "paper" / "reacher"
    assert sorted(p.name for p in raw.iterdir()) == ["td3-erci"]  # the cell before it, whole; no .partial


def test_add_leaves_out_a_run_a_process_is_training_and_refuses_a_run_directory(tmp_path):
    from erci.run.lock import run_lock

    runs, ref = tmp_path / "raw" / "paper", tmp_path / "reference"
    busy = _run(runs, "reacher/td3-erci/seed_0")
    _run(runs, "reacher/td3-uniform/seed_0")
    with run_lock(busy):  # e.g. retrained with overwrite=true right now
        res = add(runs, ref, "paper")
    assert res["added"] == ["reacher/td3-uniform/seed_0"] and res["unfinished"] == ["reacher/td3-erci/seed_0"]
    assert not (ref / "raw" / "paper" / "reacher" / "td3-erci").exists()
    with pytest.raises(ReferenceError, match="is a run directory"):
        add(busy, ref, "paper")


def test_add_with_tables_replaces_only_the_profiles_tables(tmp_path):
    runs, ref = tmp_path / "raw" / "paper", tmp_path / "reference"
    _run(runs, "reacher/td3-uniform/seed_0")
    old = ref / "tables" / "paper" / "stale.csv"
    old.parent.mkdir(parents=True)
    old.write_text("old")
    quick = ref / "tables" / "quick" / "table1.csv"
    quick.parent.mkdir(parents=True)
    quick.write_text("q")
    tables = tmp_path / "built"
    tables.mkdir()
    (tables / "table1.csv").write_text("t")
    (tables / "verdict").mkdir()
    (tables / "verdict" / "verdict.md").write_text("v")
    with pytest.raises(ReferenceError, match="figures directory"):  # checked before anything is copied
        add(runs, ref, "paper", tables=tables, figures=tmp_path / "missing")
    assert not (ref / "raw" / "paper").exists()
    res = add(runs, ref, "paper", tables=tables)
    assert res["added"] == ["reacher/td3-uniform/seed_0"]
    assert sorted(p.name for p in (ref / "tables" / "paper").iterdir()) == ["table1.csv", "verdict"]
    assert (ref / "tables" / "paper" / "verdict" / "verdict.md").read_text() == "v"
    assert quick.read_text() == "q"
