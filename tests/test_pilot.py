"""The Racetrack pilot's analysis (issue 41): cap share and cost per cell from the cells'
own files, a verdict on Racetrack, its rows in Tables 2-3 and its column in the README's
answer table. The committed quick Racetrack cells (capped at 100 steps by the quick
profile) stand in for the pilot's, which are the same kind of run."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest
import yaml

from erci.analysis import pilot, snippets, tables
from erci.analysis.runs import load_episodes

ROOT = Path(__file__).resolve().parents[1]
QUICK = ROOT / "results" / "reference" / "raw" / "quick"


def _pilot_runs(root: Path, env: str = "racetrack", arms: tuple[str, ...] = ("ddpg-uniform", "ddpg-erci")) -> Path:
    runs = root / "runs" / "quick"
    for arm in arms:
        shutil.copytree(QUICK / env / arm, runs / env / arm)
    return runs


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("pilot")
    runs = _pilot_runs(tmp)
    out = tmp / "tables"
    assert pilot.main(["--runs", str(runs), "--out", str(out), "--no-figures"]) == 0
    return runs, out


def test_cap_share_and_cost_come_from_each_cell(built):
    runs, out = built
    cells = pd.read_csv(out / "cells.csv")
    assert len(cells) == 4 and set(cells["arm"]) == {"ddpg-uniform", "ddpg-erci"}
    for r in cells.itertuples():
        df = load_episodes(runs / "racetrack" / r.arm / f"seed_{r.seed}")
        assert r.cap == 100
        assert r.cap_hits == int((df["length"] >= 100).sum())
        assert r.cap_share == pytest.approx(r.cap_hits / len(df))
        assert r.wall_h == pytest.approx(df["wall_time"].iloc[-1] / 3600)
        assert r.ms_per_step == pytest.approx(1000 * df["wall_time"].iloc[-1] / df["env_steps"].iloc[-1])
    assert cells["cap_hits"].sum() > 0  # DDPG-ERCI seed 1 keeps to the track to the cap
    text = (out / "summary.md").read_text()
    assert "episodes capped at 100 steps" in text and "The capped grid (40 cells" in text


def test_the_pilot_verdict_covers_racetrack(built):
    _, out = built
    v = pd.read_csv(out / "verdict" / "verdict.csv")
    row = v[(v["claim"] == "DDPG-ERCI vs DDPG") & (v["scope"] == "racetrack")].iloc[0]
    assert (row["seeds_A"], row["seeds_B"]) == (2, 2)
    assert row["label"].startswith("undecided")  # two seeds decide nothing
    impr = pd.read_csv(out / "verdict" / "improvements.csv")
    assert list(impr["claim"]) == ["DDPG-ERCI vs DDPG"]


def test_tables_2_3_gain_the_pilot_rows_apart_from_the_average(built, tmp_path):
    _, out = built
    plain, with_pilot = tmp_path / "plain", tmp_path / "pilot"
    base = ["--runs", str(QUICK / "reacher"), "--seeds", "0,1"]
    assert tables.main([*base, "--out", str(plain)]) == 0
    assert tables.main([*base, "--out", str(with_pilot), "--pilot", str(out)]) == 0
    t2 = (with_pilot / "table2.md").read_text()
    impr = pd.read_csv(out / "verdict" / "improvements.csv").iloc[0]
    assert f"| Racetrack pilot (cap 100; 2 / 2 seeds; interval: a range) | {tables.fmt_pct(impr['AS'])} %" in t2
    assert "| Racetrack pilot (cap 100) | not run |" in t2  # TD3: no such pair in the pilot
    assert "| Racetrack pilot (cap 100) | not run |" in (with_pilot / "table3.md").read_text()
    # the averaged rows are the same with or without the pilot
    assert pd.read_csv(plain / "table2.csv").equals(pd.read_csv(with_pilot / "table2.csv"))
    with pytest.raises(SystemExit, match="--pilot .*no verdict/improvements.csv"):
        tables.main([*base, "--out", str(tmp_path / "x"), "--pilot", str(tmp_path)])


def test_the_answer_table_gains_a_pilot_column(built, tmp_path):
    _, out = built
    ref = tmp_path / "reference"
    (ref / "tables" / "paper" / "verdict").mkdir(parents=True)
    shutil.copy(ROOT / snippets.PAPER_VERDICT, ref / "tables" / "paper" / "verdict" / "verdict.csv")
    plain = snippets.verdict_table(ref)
    assert "pilot" not in plain
    shutil.copytree(out / "verdict", ref / "tables" / "racetrack_pilot" / "verdict")
    table = snippets.verdict_table(ref).splitlines()
    assert table[0].endswith("| all four | Racetrack (pilot, capped) |")
    ddpg = next(ln for ln in table if ln.startswith("| DDPG-ERCI vs DDPG |"))
    assert ddpg.count("|") == table[0].count("|") and "undecided" in ddpg.split("|")[-2]
    td3 = next(ln for ln in table if ln.startswith("| TD3-ERCI vs TD3 |"))
    assert td3.split("|")[-2].strip() == "—"


def test_bad_pilot_input_is_refused_naming_it(tmp_path):
    with pytest.raises(SystemExit, match="no such directory"):
        pilot.main(["--runs", str(tmp_path / "none"), "--out", str(tmp_path / "o")])
    other = _pilot_runs(tmp_path / "a", env="reacher", arms=("ddpg-uniform",))
    with pytest.raises(SystemExit, match="the pilot is Racetrack's; found \\['reacher'\\]"):
        pilot.main(["--runs", str(other), "--out", str(tmp_path / "o")])
    runs = _pilot_runs(tmp_path / "b", arms=("ddpg-uniform",))
    cfg_path = runs / "racetrack" / "ddpg-uniform" / "seed_0" / "config.yaml"
    cfg = yaml.safe_load(cfg_path.read_text())
    (cfg.get("config", cfg))["env"].pop("max_episode_steps")
    cfg_path.write_text(yaml.safe_dump(cfg))
    with pytest.raises(SystemExit, match="ddpg-uniform seed 0: no env.max_episode_steps recorded"):
        pilot.main(["--runs", str(runs), "--out", str(tmp_path / "o")])
