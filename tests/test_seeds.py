"""The registered seed rows (issue 41): one CPU type, each seed once, the count fixed."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from erci.analysis import seeds
from erci.analysis.seeds import REGISTERED, Registered, cells, progress_row

ROOT = Path(__file__).resolve().parents[1]
REF = ROOT / "results" / "reference"
AMD_TD3 = REF / "extra_seeds" / "raw" / "paper" / "highway" / "td3-uniform"
INTEL_TD3 = REF / "raw" / "paper" / "highway" / "td3-uniform" / "seed_0"


def _place(ref: Path, group: str, src: Path, seed: int) -> None:
    dest = ref / group / "raw" / "paper" / "highway" / "td3-uniform" / f"seed_{seed}"
    shutil.copytree(src, dest)


def test_committed_amd_cells_are_found_per_seed():
    found = cells(REF, "highway", "td3-uniform")
    assert set(found) >= {5, 6, 7, 8, 9}
    assert all(p.parent.name == "td3-uniform" for p in found.values())


def test_a_seed_in_two_groups_is_refused(tmp_path):
    _place(tmp_path, "seeds", AMD_TD3 / "seed_5", 5)
    _place(tmp_path, "extra_seeds", AMD_TD3 / "seed_5", 5)
    with pytest.raises(ValueError, match="seed 5: committed in both"):
        cells(tmp_path, "highway", "td3-uniform")


def test_a_cell_of_another_cpu_type_is_refused(tmp_path):
    _place(tmp_path, "seeds", INTEL_TD3, 0)
    with pytest.raises(ValueError, match="ran on Intel family 6 model 167"):
        cells(tmp_path, "highway", "td3-uniform")


def test_unfinished_cells_are_left_out(tmp_path, capsys):
    _place(tmp_path, "seeds", AMD_TD3 / "seed_6", 6)
    (tmp_path / "seeds" / "raw" / "paper" / "highway" / "td3-uniform" / "seed_6" / "summary.json").unlink()
    assert cells(tmp_path, "highway", "td3-uniform") == {}
    assert "unfinished" in capsys.readouterr().err


def test_status_is_interim_until_both_arms_reach_the_count():
    row = Registered("TD3-ERCI vs TD3", "highway", "td3-erci", "td3-uniform", 3)
    empty = pd.DataFrame()
    assert progress_row(row, [0, 1, 2, 3], [0, 1], empty)["status"] == "interim (2 of 3)"
    assert progress_row(row, [0, 1, 2], [0, 1, 2, 4], empty)["status"] == "complete"


def test_registered_counts_are_the_documented_ones():
    # docs/results-paper.md fixed these before the cells ran; raising one needs a new registration
    assert {(r.claim, r.env, r.per_arm) for r in REGISTERED} == {
        ("TD3-ERCI vs TD3", "highway", 10), ("TD3-PERCI vs TD3-PER", "humanoid", 20)}
    text = (ROOT / "docs" / "results-paper.md").read_text()
    assert "Highway TD3-ERCI vs TD3 to 10 seeds per arm" in text and "TD3-PERCI vs TD3-PER to 20 per arm" in text


def test_committed_progress_is_what_the_cells_give(tmp_path):
    assert seeds.main(["--reference", str(REF), "--out", str(tmp_path / "s"), "--no-figures"]) == 0
    fresh = pd.read_csv(tmp_path / "s" / "progress.csv")
    committed = pd.read_csv(REF / "tables" / "seeds" / "progress.csv")
    pd.testing.assert_frame_equal(fresh, committed)


def test_a_row_below_the_verdicts_minimum_shows_points_and_no_interval(tmp_path):
    # an interim row with 3 seeds per arm: a bootstrap interval over 3 seeds is too narrow
    # to show or to exclude the paper's gain (erci.analysis.power); from 5 on both show
    from erci.analysis.snippets import seed_progress

    row = {"claim": "TD3-PERCI vs TD3-PER", "env": "humanoid", "registered_per_arm": 20, "status": "interim (3 of 20)",
           "poi": 0.111, "poi_lo": 0.0, "poi_hi": 0.444, "change_pct": -31.6, "change_lo": -51.6, "change_hi": -2.06,
           "paper_gain_pct": 27.4, "label": "undecided (too few seeds: 3 and 3)"}
    path = tmp_path / "tables" / "seeds" / "progress.csv"
    path.parent.mkdir(parents=True)
    pd.DataFrame([{**row, "seeds_A": 3, "seeds_B": 3}, {**row, "seeds_A": 5, "seeds_B": 6}]).to_csv(path, index=False)
    few, five = seed_progress(tmp_path).splitlines()[2:]
    assert "| 3 / 3 | interim (3 of 20) | 0.11 | −31.6 % (too few seeds for an interval) | +27.4 % |" in few
    assert "[" not in few
    assert "| 5 / 6 | interim (3 of 20) | 0.11 [0.00, 0.44] | −31.6 % [−51.6, −2.1] |" in five
    # the README's line: counts, and a complete row's verdict as the answer table gives one
    from erci.analysis.snippets import seed_progress_sentence

    done = {**row, "seeds_A": 20, "seeds_B": 21, "status": "complete", "label": "undecided (power 0.31)"}
    pd.DataFrame([{**row, "seeds_A": 3, "seeds_B": 4}, done]).to_csv(path, index=False)
    assert seed_progress_sentence(tmp_path) == (
        "Seeds fixed in advance (issue 41; AMD seeds per arm): Humanoid TD3-PERCI vs TD3-PER 3 of 20 (interim); "
        "Humanoid TD3-PERCI vs TD3-PER 20 of 20 (done: 0.11 [0.00, 0.44]; −31.6 % (+27.4 %); undecided, power 0.31).\n")
