"""Tables 2 and 3 from the paper's own Table 1, and tables from a partial sweep."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from erci.analysis.tables import (
    PAIRS_T2,
    PAIRS_T3,
    PAPER_T2,
    PAPER_T3,
    PAPER_TABLE1,
    load_paper_table1,
    main,
    relative_changes,
)
from tests.conftest import ROOT

PAPER_T1 = PAPER_TABLE1


@pytest.mark.parametrize("pairs,printed", [(PAIRS_T2, PAPER_T2), (PAIRS_T3, PAPER_T3)])
def test_paper_tables_2_3_reproduced_from_paper_table1(pairs, printed):
    t1 = pd.read_csv(PAPER_T1)
    ours = relative_changes(t1, pairs).set_index("model")
    for model, vals in printed.items():
        # Table 1 is printed in integers, so the relative changes carry its rounding:
        assert ours.loc[model, "ACS"] == pytest.approx(vals["ACS"], abs=0.5)  # large numbers
        assert ours.loc[model, "AS"] == pytest.approx(vals["AS"], abs=2.0)    # two-digit scores
        assert ours.loc[model, "BS"] == pytest.approx(vals["BS"], abs=2.0)
        # The printed SAS signs contradict the paper's own Table 1: magnitude only.
        assert abs(ours.loc[model, "SAS"]) == pytest.approx(abs(vals["SAS"]), abs=2.5)
        assert ours.loc[model, "AS_n_envs"] == 5


def test_paper_table1_ships_inside_the_package():
    assert PAPER_T1.is_relative_to(ROOT / "erci")
    t1 = load_paper_table1()
    assert len(t1) == 160  # 8 models x 5 envs x 4 metrics
    assert t1.set_index(["model", "env", "metric"]).loc[("DDPG", "highway", "ACS"), "value"] == 11835


def test_missing_paper_table1_is_an_error(tmp_path):
    with pytest.raises(FileNotFoundError, match="paper's Table 1 is missing"):
        load_paper_table1(tmp_path / "absent.csv")
    with pytest.raises(SystemExit, match="paper's Table 1 is missing"):
        main(["--runs", str(tmp_path), "--out", str(tmp_path / "t"), "--paper", str(tmp_path / "absent.csv")])


def test_cli_from_table1_writes_three_formats(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "erci.analysis.tables", "--table1", str(PAPER_T1),
                           "--out", str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    for name in ("table2", "table3"):
        for ext in ("csv", "md", "tex"):
            assert (tmp_path / f"{name}.{ext}").stat().st_size > 100
    assert "+7.85%" in (tmp_path / "table2.md").read_text()


def _fake_run(root: Path, env: str, algo: str, buffer: str, seed: int, level: float, complete: bool = True) -> None:
    d = root / "quick" / env / f"{algo}-{buffer}" / f"seed_{seed}"
    d.mkdir(parents=True)
    rng = np.random.default_rng(seed)
    ret = level + np.linspace(0, 5, 30) + rng.normal(size=30)
    pd.DataFrame({"episode": range(30), "env_steps": np.arange(1, 31) * 40, "return": ret,
                  "length": 40, "wall_time": np.arange(30.0)}).to_csv(d / "episodes.csv", index=False)
    if complete:
        (d / "summary.json").write_text("{}")


def test_partial_sweep_reports_missing_cells(tmp_path, capsys):
    root = tmp_path / "raw"
    for env in ("highway", "intersection", "racetrack", "reacher", "humanoid"):
        for algo in ("ddpg", "td3"):
            for buffer in ("uniform", "erci", "per", "perci"):
                for seed in (0, 1):
                    if (env, algo, buffer, seed) in {("reacher", "td3", "erci", 1), ("humanoid", "ddpg", "per", 0),
                                                     ("humanoid", "ddpg", "per", 1)}:
                        continue
                    level = 10.0 + (3.0 if buffer in ("erci", "perci") else 0.0)
                    _fake_run(root, env, algo, buffer, seed, level,
                              complete=(env, algo, buffer, seed) != ("highway", "ddpg", "uniform", 1))
    out = tmp_path / "tables"
    assert main(["--runs", str(root / "quick"), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "4 of 80 cells are missing" in err
    for cell in ("TD3-ERCI reacher seed 1", "DDPG-PER humanoid seed 0", "DDPG-PER humanoid seed 1",
                 "DDPG highway seed 1"):
        assert f"missing: {cell}" in err
    t1 = pd.read_csv(out / "table1.csv")
    cell = t1[(t1.model == "TD3-ERCI") & (t1.env == "reacher") & (t1.metric == "AS")].iloc[0]
    assert cell["n_seeds"] == 1 and cell["n_expected"] == 2
    md = (out / "table1.md").read_text()
    assert "†" in md and "—" in md
    t2 = pd.read_csv(out / "table2.csv")
    # ERCI runs were planted 3 points above their baselines (base level ~12.5): AS up ~24 %
    assert t2.set_index("model").loc["DDPG-ERCI", "AS"] == pytest.approx(100 * 3 / 12.5, abs=3)
    assert bool(t2.set_index("model").loc["DDPG-ERCI", "AS_significant"])
    t3 = pd.read_csv(out / "table3.csv").set_index("model")
    assert t3.loc["DDPG-PERCI", "AS_n_envs"] == 4  # humanoid's DDPG-PER is missing entirely
