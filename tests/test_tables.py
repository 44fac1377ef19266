"""Tables 2 and 3 from the paper's own Table 1, and tables from a partial sweep."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from erci.analysis.plots import band, paper_changes
from erci.analysis.plots import main as plots_main
from erci.analysis.tables import (
    PAIRS_T2,
    PAIRS_T3,
    PAPER_T2,
    PAPER_T3,
    PAPER_TABLE1,
    build_from_table1,
    fmt_num,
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


def test_cli_from_table1_writes_three_formats_labelled_input(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "erci.analysis.tables", "--table1", str(PAPER_T1),
                           "--out", str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    for name in ("table2", "table3"):
        for ext in ("csv", "md", "tex"):
            assert (tmp_path / f"{name}.{ext}").stat().st_size > 100
    md = (tmp_path / "table2.md").read_text()
    assert "+7.85 %" in md
    # the numbers are the input file's, not "ours"
    assert "| DDPG-ERCI vs DDPG | input | +19.83 % |" in md and "ours" not in md.lower()
    assert "Input: relative change" in md


def _fake_run(root: Path, env: str, algo: str, buffer: str, seed: int, level: float, complete: bool = True,
              slope: float = 5.0) -> None:
    d = root / "quick" / env / f"{algo}-{buffer}" / f"seed_{seed}"
    d.mkdir(parents=True)
    rng = np.random.default_rng(seed)
    ret = level + np.linspace(0, slope, 30) + rng.normal(size=30)
    pd.DataFrame({"episode": range(30), "env_steps": np.arange(1, 31) * 40, "return": ret,
                  "length": 40, "wall_time": np.arange(30.0)}).to_csv(d / "episodes.csv", index=False)
    if complete:
        (d / "summary.json").write_text("{}")


ALL_ENVS = ("highway", "intersection", "racetrack", "reacher", "humanoid")


def _grid(root: Path, seeds=(0, 1), skip=frozenset(), incomplete=frozenset(), erci_gain: float = 3.0) -> None:
    """A full fake grid; ERCI/PERCI runs sit `erci_gain` above their baselines; humanoid's
    returns fall (so every humanoid run's SAS is at its floor, the window)."""
    for env in ALL_ENVS:
        for algo in ("ddpg", "td3"):
            for buffer in ("uniform", "erci", "per", "perci"):
                for seed in seeds:
                    if (env, algo, buffer, seed) in skip:
                        continue
                    level = 10.0 + (erci_gain if buffer in ("erci", "perci") else 0.0)
                    level += 10.0 if env == "humanoid" else 0.0  # the same mean, falling
                    _fake_run(root, env, algo, buffer, seed, level,
                              complete=(env, algo, buffer, seed) not in incomplete,
                              slope=-20.0 if env == "humanoid" else 5.0)


def test_partial_sweep_reports_missing_cells(tmp_path, capsys):
    root = tmp_path / "raw"
    _grid(root, skip={("reacher", "td3", "erci", 1), ("humanoid", "ddpg", "per", 0), ("humanoid", "ddpg", "per", 1)},
          incomplete={("highway", "ddpg", "uniform", 1)})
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
    # n per cell: the cell with one seed says so, and the note gives the range of n
    assert "†n=1" in md and "—" in md and "n = 0–2 seeds per cell" in md
    assert r"$^{\dagger1}$" in (out / "table1.tex").read_text()
    t2 = pd.read_csv(out / "table2.csv")
    # ERCI runs were planted 3 points above their baselines (base level ~12.5): AS up ~24 %
    assert t2.set_index("model").loc["DDPG-ERCI", "AS"] == pytest.approx(100 * 3 / 12.5, abs=3)
    t3 = pd.read_csv(out / "table3.csv").set_index("model")
    assert t3.loc["DDPG-PERCI", "AS_n_envs"] == 4  # humanoid's DDPG-PER is missing entirely


def test_only_cells_the_runs_could_hold_are_missing(tmp_path, capsys):
    # make paper-tables builds one table per environment root: another environment's cells
    # are not missing there, and neither are those of an environment left out by --envs
    root = tmp_path / "raw"
    _grid(root, skip={("reacher", "td3", "erci", 1), ("humanoid", "ddpg", "per", 0), ("humanoid", "ddpg", "per", 1)})
    for runs, envs, count, cells in [
            (root / "quick" / "reacher", [], "1 of 16", ["TD3-ERCI reacher seed 1"]),
            (root / "quick" / "humanoid", [], "2 of 16", ["DDPG-PER humanoid seed 0", "DDPG-PER humanoid seed 1"]),
            (root / "quick", ["--envs", "reacher,highway"], "1 of 32", ["TD3-ERCI reacher seed 1"])]:
        assert main(["--runs", str(runs), "--out", str(tmp_path / "t"), *envs]) == 0
        err = capsys.readouterr().err
        assert f"warning: {count} cells are missing" in err
        assert [line.strip() for line in err.splitlines() if "missing: " in line] == [f"missing: {c}" for c in cells]
    # a profile root whose grid lacks a whole environment still reports that environment's cells
    shutil.rmtree(root / "quick" / "racetrack")
    assert main(["--runs", str(root / "quick"), "--out", str(tmp_path / "t")]) == 0
    err = capsys.readouterr().err
    assert "19 of 80 cells are missing" in err and "missing: TD3-PERCI racetrack seed 1" in err


def test_two_seeds_give_a_range_not_a_ci_and_no_significance(tmp_path):
    _grid(tmp_path / "raw")
    out = tmp_path / "tables"
    assert main(["--runs", str(tmp_path / "raw" / "quick"), "--out", str(out)]) == 0
    t2 = pd.read_csv(out / "table2.csv").set_index("model")
    # a 24 % gain planted in every cell, yet two seeds cannot make it significant
    assert t2.loc["DDPG-ERCI", "AS_lo"] > 0
    assert not t2.loc["DDPG-ERCI", "AS_significant"]
    assert t2.loc["DDPG-ERCI", "AS_n_seeds_min"] == 2
    assert t2.loc["DDPG-ERCI", "AS_interval"].startswith("bootstrap range")
    md = (out / "table2.md").read_text()
    assert "a range, not a 95 % CI" in md and " *" not in md
    assert "|  | seed interval (range, n = 2) | [" in md
    t1 = pd.read_csv(out / "table1.csv")
    assert t1["t95_lo"].isna().all()  # no t-interval from 2 values
    assert "ci_lo" not in t1 and {"min", "max", "n_seeds"} <= set(t1.columns)


def test_five_seeds_give_a_ci_and_mark_significance(tmp_path):
    _grid(tmp_path / "raw", seeds=(0, 1, 2, 3, 4))
    out = tmp_path / "tables"
    assert main(["--runs", str(tmp_path / "raw" / "quick"), "--out", str(out)]) == 0
    t2 = pd.read_csv(out / "table2.csv").set_index("model")
    assert t2.loc["DDPG-ERCI", "AS_interval"] == "bootstrap 95% CI"
    assert t2.loc["DDPG-ERCI", "AS_significant"]
    assert "95 % bootstrap CI over seeds" in (out / "table2.md").read_text()
    t1 = pd.read_csv(out / "table1.csv")
    row = t1[(t1.model == "TD3") & (t1.env == "reacher") & (t1.metric == "AS")].iloc[0]
    assert row["t95_lo"] < row["value"] < row["t95_hi"] and row["n_seeds"] == 5


def test_sas_floor_is_flagged(tmp_path):
    _grid(tmp_path / "raw")
    out = tmp_path / "tables"
    assert main(["--runs", str(tmp_path / "raw" / "quick"), "--out", str(out)]) == 0
    t1 = pd.read_csv(out / "table1.csv")
    sas = t1[t1.metric == "SAS"].set_index(["model", "env"])
    # falling returns: the first full window already reaches the run's mean
    assert (sas.xs("humanoid", level="env")["value"] == 10).all()
    assert sas.xs("humanoid", level="env")["at_floor"].all()
    assert not sas.xs("reacher", level="env")["at_floor"].any()
    assert (sas.xs("humanoid", level="env")["n_at_floor"] == 2).all()
    md = (out / "table1.md").read_text()
    sas_block = md.split("## SAS")[1].split("## ACS")[0]
    humanoid = [line.split("|")[6] for line in sas_block.splitlines() if line.startswith("| DDPG ")][0]
    assert "‡" in humanoid and "‡" not in [line.split("|")[4] for line in sas_block.splitlines()
                                           if line.startswith("| DDPG ")][0]
    t2 = pd.read_csv(out / "table2.csv").set_index("model")
    assert t2.loc["DDPG-ERCI", "SAS_n_floor_envs"] == 1
    assert "‡1" in (out / "table2.md").read_text()


def test_table1_layout_and_number_formatting(tmp_path):
    _grid(tmp_path / "raw", erci_gain=-14000.0)  # negative scores in the thousands
    out = tmp_path / "tables"
    assert main(["--runs", str(tmp_path / "raw" / "quick"), "--out", str(out)]) == 0
    md = (out / "table1.md").read_text()
    # one table per metric, models x environments
    assert [line for line in md.splitlines() if line.startswith("## ")] == ["## AS ↑", "## BS ↑", "## SAS ↓",
                                                                          "## ACS ↑"]
    header = "| model | Highway | Intersection | Racetrack | Reacher | Humanoid |"
    assert md.count(header) == 4
    assert md.count("| TD3-PERCI |") == 4
    # ours beside the paper's, proper minus signs, no thousands separators
    ddpg_highway_acs = md.split("## ACS")[1].split("| DDPG |")[1].split("|")[0]
    assert ddpg_highway_acs.strip().endswith("(11835)")
    assert not any("," in line for line in md.splitlines() if line.startswith("|"))
    erci_as = md.split("## AS")[1].split("| DDPG-ERCI |")[1].split("|")[0].strip()
    assert erci_as.startswith("−139") and "-" not in erci_as
    tex = (out / "table1.tex").read_text()
    for piece in (r"\toprule", r"\midrule", r"\bottomrule", r"\caption{", r"\label{tab:table1}",
                  r"\multicolumn{6}{l}{\textbf{SAS} $\downarrow$}", "$-$139", r"$\pm$", "{lrrrrr}"):
        assert piece in tex, piece
    body = tex.split(r"\midrule", 1)[1]
    assert not re.search(r"(?<![$\w])-\d", body)  # every minus is $-$
    assert "," not in body.split(r"\bottomrule")[0]


@pytest.mark.parametrize("value,digits,text", [(-14679.4, 0, "−14679"), (115002.0, 0, "115002"),
                                               (-0.04, 1, "0.0"), (0.734, 1, "0.7"), (float("nan"), 1, "—")])
def test_number_format(value, digits, text):
    assert fmt_num(value, digits) == text


def test_noise_floor_column_when_given(tmp_path):
    t1 = load_paper_table1()
    out = tmp_path / "t"
    build_from_table1(t1, out, label="input", noise_floor=lambda model, metric: 12.5 if metric == "AS" else None)
    md = (out / "table2.md").read_text()
    assert "|  | noise floor | ±12.5 % | — | — | — |" in md and "not evidence" in md
    assert r"$\pm$12.5" in (out / "table2.tex").read_text()


def test_paper_changes_recomputed_from_its_table1_mark_printed_disagreements():
    d = paper_changes().set_index(["model", "metric"])
    # TD3-ERCI's SAS: +7.28 % by the paper's own Table 1, printed -7.28 %
    assert d.loc[("TD3-ERCI", "SAS"), "recomputed"] == pytest.approx(7.28, abs=0.01)
    assert d.loc[("TD3-ERCI", "SAS"), "disagrees"]
    # within what rounding Table 1 to integers allows: not marked
    assert not d.loc[("DDPG-ERCI", "AS"), "disagrees"]
    assert d.loc[("DDPG-ERCI", "AS"), "rounding_lo"] < 20.70 < d.loc[("DDPG-ERCI", "AS"), "rounding_hi"]


def test_paper_changes_over_the_environments_ours_cover():
    """On a partial grid (the paper protocol's Reacher cells) the paper's bars average the
    same environments as ours; its printed values (all five) are then not compared."""
    from erci.analysis.tables import load_paper_table1

    t1 = load_paper_table1().set_index(["model", "env", "metric"])["value"]
    d = paper_changes(["reacher"]).set_index(["model", "metric"])
    want = 100 * (t1[("TD3-ERCI", "reacher", "AS")] - t1[("TD3", "reacher", "AS")]) / abs(t1[("TD3", "reacher", "AS")])
    assert d.loc[("TD3-ERCI", "AS"), "recomputed"] == pytest.approx(want)
    assert not d["disagrees"].any()
    assert d.loc[("TD3-ERCI", "AS"), "recomputed"] != pytest.approx(paper_changes().loc[
        lambda x: (x.model == "TD3-ERCI") & (x.metric == "AS"), "recomputed"].iloc[0])


def test_bands_say_what_they_are():
    rng = np.random.default_rng(0)
    two = np.array([[0.0, 1.0, 2.0], [2.0, 3.0, 6.0]])
    lo, hi, kind = band(two, rng)
    assert kind == "range over 2 seeds" and lo.tolist() == [0, 1, 2] and hi.tolist() == [2, 3, 6]
    five = rng.normal(size=(5, 40))
    lo, hi, kind = band(five, rng)
    assert kind == "95 % bootstrap CI of the mean"
    assert (lo >= five.min(0)).all() and (hi <= five.max(0)).all() and (lo < five.mean(0)).all()


def test_figures_are_rebuilt_byte_for_byte(tmp_path):
    _grid(tmp_path / "raw")
    runs, tables = tmp_path / "raw" / "quick", tmp_path / "tables"
    assert main(["--runs", str(runs), "--out", str(tables)]) == 0
    outs = []
    for k in (1, 2):
        out = tmp_path / f"fig{k}"
        assert plots_main(["--runs", str(runs), "--tables", str(tables), "--out", str(out)]) == 0
        outs.append({p.name: p.read_bytes() for p in sorted(out.iterdir())})
    assert set(outs[0]) >= {"curves_all.pdf", "curves_all.png", "improvements.pdf", "aggregate.png",
                            "curves_humanoid.pdf"}
    assert outs[0] == outs[1]
    assert b"CreationDate" not in outs[0]["improvements.pdf"]


def test_figures_draw_with_matplotlib_s_own_fonts_whatever_the_system_has():
    # a system DejaVu Sans numbers its glyphs otherwise, which changed the PDFs' bytes
    # between machines (the committed PDFs rebuild byte for byte only with these)
    import matplotlib
    from matplotlib import font_manager

    from erci.analysis.plots import bundled_fonts_only

    bundled_fonts_only()
    data = Path(matplotlib.get_data_path()).resolve()
    for weight in ("normal", "bold"):
        found = font_manager.findfont(font_manager.FontProperties(family="DejaVu Sans", weight=weight),
                                      fallback_to_default=False)
        assert Path(found).resolve().is_relative_to(data), found


def test_placebo_runs_are_listed_and_drawn_but_stay_out_of_the_paper_tables(tmp_path):
    from erci.analysis.plots import load_curves
    from erci.analysis.runs import model_name

    _grid(tmp_path / "raw")
    _fake_run(tmp_path / "raw", "reacher", "td3", "erci_placebo", 0, -1000.0)
    out = tmp_path / "tables"
    assert main(["--runs", str(tmp_path / "raw" / "quick"), "--out", str(out)]) == 0
    runs = pd.read_csv(out / "runs.csv")
    assert (runs["model"] == "TD3-ERCI-placebo").sum() == 1
    # Table 1's TD3-ERCI reacher cell is the two ERCI runs' mean, untouched by the placebo's -1000
    t1 = pd.read_csv(out / "table1.csv")
    cell = t1[(t1.model == "TD3-ERCI") & (t1.env == "reacher") & (t1.metric == "AS")]
    assert len(cell) == 1 and 10 < cell["value"].iloc[0] < 20 and cell["n_seeds"].iloc[0] == 2
    assert "TD3-ERCI-placebo" not in set(t1.model)
    # the figures draw the control beside the model it controls, under the tables' name
    curves = load_curves(tmp_path / "raw" / "quick", 10)
    assert len(curves[("reacher", "TD3-ERCI-placebo")]) == 1 and len(curves[("reacher", "TD3-ERCI")]) == 2
    with pytest.raises(ValueError, match="unknown model td3-foo"):
        model_name("td3", "foo")


def _record_env(run_dir: Path, env_id: str, fast_id: str | None, fast: bool) -> None:
    (run_dir / "config.yaml").write_text(
        f"config:\n  env:\n    id: {env_id}\n    fast: {str(fast).lower()}\n    fast_id: {fast_id or 'null'}\n")


def test_table1_names_the_environment_each_column_ran_and_flags_a_mixed_one(tmp_path, capsys):
    root = tmp_path / "raw"
    _grid(root)
    quick = root / "quick"
    for d in (quick / "highway").glob("*/seed_*"):
        _record_env(d, "highway-v0", "highway-fast-v0", fast=True)
    for d in (quick / "reacher").glob("*/seed_*"):
        _record_env(d, "Reacher-v5", None, fast=False)
    # one racetrack run on the fast id, one on the plain one: a mixed column
    _record_env(quick / "racetrack" / "td3-erci" / "seed_0", "racetrack-v0", "racetrack-fast", fast=True)
    _record_env(quick / "racetrack" / "td3-erci" / "seed_1", "racetrack-v0", "racetrack-fast", fast=False)
    # a Humanoid column where some runs record their id and some do not is not mixed; a
    # placebo run (not in Table 1) on another id changes nothing; a broken config is skipped
    _record_env(quick / "humanoid" / "td3-erci" / "seed_0", "Humanoid-v5", None, fast=False)
    _fake_run(root, "humanoid", "td3", "erci_placebo", 0, 10.0)
    _record_env(quick / "humanoid" / "td3-erci_placebo" / "seed_0", "Humanoid-v4", None, fast=False)
    (quick / "humanoid" / "td3-uniform" / "seed_1" / "config.yaml").write_text("config: [unclosed")
    out = tmp_path / "tables"
    assert main(["--runs", str(quick), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "warning: the racetrack runs trained on different environments" in err
    md = (out / "table1.md").read_text()
    assert "Highway highway-fast-v0 (16 runs)" in md and "Reacher Reacher-v5 (16 runs)" in md
    assert "Racetrack MIXED: racetrack-fast (1 run), racetrack-v0 (1 run), not recorded (14 runs)" in md
    assert "Intersection not recorded (16 runs)" in md
    assert "Humanoid Humanoid-v5 (1 run), not recorded (15 runs)" in md
    assert "warning: the humanoid runs" not in err and "config.yaml: unreadable" in err
    assert "highway-fast-v0" in (out / "table1.tex").read_text()
    runs = pd.read_csv(out / "runs.csv")
    assert set(runs.loc[runs.env == "highway", "env_id"]) == {"highway-fast-v0"}


def test_partial_grid_shows_the_papers_change_over_the_same_environments(tmp_path):
    root = tmp_path / "raw"
    for algo in ("ddpg", "td3"):
        for buffer in ("uniform", "erci", "per", "perci"):
            for seed in (0, 1):
                _fake_run(root, "reacher", algo, buffer, seed, 10.0 + (3.0 if buffer in ("erci", "perci") else 0.0))
    out = tmp_path / "tables"
    assert main(["--runs", str(root / "quick"), "--out", str(out)]) == 0
    paper = load_paper_table1().set_index(["model", "env", "metric"])["value"]
    base, new = paper[("TD3", "reacher", "AS")], paper[("TD3-ERCI", "reacher", "AS")]
    expected = 100 * (new - base) / abs(base)
    t2 = pd.read_csv(out / "table2.csv").set_index("model")
    assert t2.loc["TD3-ERCI", "paper_same_envs_AS"] == pytest.approx(expected)
    md = (out / "table2.md").read_text()
    assert expected > 0  # the paper's Reacher TD3-ERCI gain, +7.14 %
    assert "paper, same envs (its Table 1)" in md and f"+{expected:.2f} % (1 envs)" in md
    # a full grid has no such row: the printed values already cover the same environments
    _grid(tmp_path / "full")
    assert main(["--runs", str(tmp_path / "full" / "quick"), "--out", str(tmp_path / "t_full")]) == 0
    assert "same envs" not in (tmp_path / "t_full" / "table2.md").read_text()


def test_one_environments_directory_builds_that_environment_only(tmp_path):
    """The README builds the committed paper tables from paper/reacher alone."""
    _grid(tmp_path / "raw")
    out = tmp_path / "tables"
    assert main(["--runs", str(tmp_path / "raw" / "quick" / "reacher"), "--out", str(out)]) == 0
    runs = pd.read_csv(out / "runs.csv")
    assert set(runs["env"]) == {"reacher"} and set(runs["profile"]) == {"quick"} and len(runs) == 16
    t1 = pd.read_csv(out / "table1.csv")
    assert t1.loc[t1.env != "reacher", "n_seeds"].eq(0).all()
    assert t1.loc[t1.env == "reacher", "n_seeds"].eq(2).all()


def test_envs_option_builds_the_named_environments_only(tmp_path, capsys):
    """--envs leaves out an environment whose sweep is still running (the paper protocol's
    joint tables over the complete environments), in the tables and the figures alike."""
    from erci.analysis import plots
    from erci.run.layout import find_runs

    _grid(tmp_path / "raw", skip={("humanoid", "td3", "erci", 1)})
    raw = tmp_path / "raw" / "quick"
    out = tmp_path / "tables"
    assert main(["--runs", str(raw), "--out", str(out), "--envs", "reacher,highway"]) == 0
    err = capsys.readouterr().err
    # the missing humanoid cell is outside the selection: not reported, and the count is of 2 envs
    assert "missing" not in err
    runs = pd.read_csv(out / "runs.csv")
    assert set(runs["env"]) == {"reacher", "highway"} and len(runs) == 32
    t1 = pd.read_csv(out / "table1.csv")
    assert t1.loc[~t1.env.isin(["reacher", "highway"]), "n_seeds"].eq(0).all()
    t3 = pd.read_csv(out / "table3.csv").set_index("model")
    assert t3.loc["DDPG-PERCI", "AS_n_envs"] == 2
    # the same tables as from a root that holds only those two environments
    only = tmp_path / "only" / "quick"
    only.mkdir(parents=True)
    for env in ("reacher", "highway"):
        (raw / env).rename(only / env)
    assert main(["--runs", str(only), "--out", str(tmp_path / "t_only")]) == 0
    for name in ("table1.csv", "table2.csv", "table3.csv"):
        assert (out / name).read_text() == (tmp_path / "t_only" / name).read_text()
    assert len(find_runs(raw)) == 3 * 8 * 2 - 1 and find_runs(raw, ["reacher"]) == []
    curves = plots.load_curves(only, 10, ["highway"])
    assert {k[0] for k in curves} == {"highway"}
    assert plots.main(["--runs", str(only), "--tables", str(out), "--out", str(tmp_path / "f"),
                       "--envs", "highway"]) == 0
    assert (tmp_path / "f" / "curves_highway.png").exists() and not (tmp_path / "f" / "curves_reacher.png").exists()


@pytest.mark.parametrize("bad, msg", [("reacher,hopper", "unknown environment.*hopper"), (",", "empty")])
def test_envs_option_rejects_unknown_names(tmp_path, capsys, bad, msg):
    _grid(tmp_path / "raw")
    with pytest.raises(SystemExit):
        main(["--runs", str(tmp_path / "raw" / "quick"), "--out", str(tmp_path / "t"), "--envs", bad])
    err = capsys.readouterr().err
    assert re.search(msg, err) and "argument --envs" in err
    assert not (tmp_path / "t").exists()


def test_envs_option_warns_about_an_environment_with_no_runs(tmp_path, capsys):
    _grid(tmp_path / "raw")
    root = tmp_path / "raw" / "quick"
    shutil.rmtree(root / "racetrack")
    assert main(["--runs", str(root), "--out", str(tmp_path / "t"), "--envs", "reacher,racetrack"]) == 0
    assert "--envs racetrack: no runs of it" in capsys.readouterr().err
    with pytest.raises(SystemExit, match="of --envs racetrack"):
        main(["--runs", str(root), "--out", str(tmp_path / "t2"), "--envs", "racetrack"])


def _plot_run(root: Path, env: str, arm: str, seed: int, returns: np.ndarray, learning_starts: int) -> None:
    """A finished run whose episodes are 10 env steps long, with the learning_starts the
    verdict's normalisation reads its random warm-up episodes by."""
    d = root / env / arm / f"seed_{seed}"
    d.mkdir(parents=True)
    n = len(returns)
    pd.DataFrame({"episode": range(n), "env_steps": np.arange(1, n + 1) * 10, "return": returns,
                  "length": 10, "wall_time": np.arange(float(n))}).to_csv(d / "episodes.csv", index=False)
    (d / "config.yaml").write_text(f"config:\n  env:\n    learning_starts: {learning_starts}\n")
    (d / "summary.json").write_text("{}")


def _controls_tree(tmp_path: Path) -> tuple[Path, Path]:
    """A Reacher paper grid of TD3 (uniform, ERCI, placebo; 5 seeds) under raw/paper and
    the flat control (5 seeds) plus a stray uniform run under controls/raw/paper: a random
    warm-up of 5 episodes at -50, then a plateau."""
    raw, controls = tmp_path / "raw" / "paper", tmp_path / "controls" / "raw" / "paper"
    rng = np.random.default_rng(0)
    for root, arm, level in ((raw, "td3-uniform", -8.0), (raw, "td3-erci", -7.0), (raw, "td3-erci_placebo", -7.2),
                             (controls, "td3-erci_flat", -7.1), (controls, "td3-uniform", 100.0)):
        for seed in range(5):
            returns = np.r_[np.full(5, -50.0), level + rng.normal(0, 0.2, 95)]
            _plot_run(root, "reacher", arm, seed, returns, learning_starts=50)
    return raw, controls


def test_controls_beside_the_runs_are_drawn_and_scaled_as_the_verdict_scales(tmp_path):
    from erci.analysis import plots
    from erci.analysis.verdict import claims, evaluate, load_runs

    raw, controls = _controls_tree(tmp_path)
    assert plots.default_controls(raw) == controls
    assert plots.default_controls(raw / "reacher") == controls / "reacher"  # one environment's directory
    (tmp_path / "raw" / "quick").mkdir()
    assert plots.default_controls(tmp_path / "raw" / "quick") is None  # no controls/raw/quick
    assert plots.default_controls(tmp_path / "elsewhere") is None  # no raw/ part
    curves = plots.load_curves(raw, 10, controls=controls)
    # the flat control comes from the controls tree; its stray non-control run does not
    assert len(curves[("reacher", "TD3-ERCI-flat")]) == 5 and len(curves[("reacher", "TD3")]) == 5
    runs, norms = plots.normalised_runs(raw, controls=controls)
    assert sorted(set(runs["model"])) == ["TD3", "TD3-ERCI", "TD3-ERCI-flat", "TD3-ERCI-placebo"]
    # the normalisation is the verdict's over raw's runs alone: random = the warm-up's -50
    assert norms.set_index("env").loc["reacher", "random"] == pytest.approx(-50.0)
    best = load_runs(raw)[0]["AS"].max()
    flat = runs[runs["model"] == "TD3-ERCI-flat"]
    assert np.allclose(flat["norm"], (flat["AS"] + 50.0) / (best + 50.0))
    # the aggregate's IQMs are the verdict's
    table = plots.aggregate_iqms(runs, reps=200).set_index("model")
    v = evaluate(*load_runs(raw), claims(), reps=200).set_index("claim")
    assert table.loc["TD3-ERCI", "iqm"] == pytest.approx(v.loc["TD3-ERCI vs TD3", "iqm_A"])
    assert table.loc["TD3", "iqm"] == pytest.approx(v.loc["TD3-ERCI vs TD3", "iqm_B"])
    assert table.loc["TD3-ERCI-placebo", "iqm"] == pytest.approx(v.loc["TD3-ERCI vs TD3-ERCI placebo", "iqm_B"])
    assert (table["lo"] <= table["iqm"]).all() and (table["iqm"] <= table["hi"]).all()


def test_plots_cli_finds_the_controls_tree_and_can_leave_it_out(tmp_path, capsys):
    from erci.analysis import plots

    raw, controls = _controls_tree(tmp_path)
    tables = tmp_path / "tables"
    assert main(["--runs", str(raw), "--out", str(tables)]) == 0
    assert plots.main(["--runs", str(raw), "--tables", str(tables), "--out", str(tmp_path / "f")]) == 0
    assert f"controls from {controls}" in capsys.readouterr().out
    for name in ("curves_reacher", "curves_all", "aggregate"):
        assert (tmp_path / "f" / f"{name}.png").stat().st_size > 10_000
    assert plots.main(["--runs", str(raw), "--tables", str(tables), "--out", str(tmp_path / "g"),
                       "--controls", "none"]) == 0
    assert "controls from" not in capsys.readouterr().out
    with pytest.raises(SystemExit, match="--controls .*: no such directory"):
        plots.main(["--runs", str(raw), "--tables", str(tables), "--out", str(tmp_path / "h"),
                    "--controls", str(tmp_path / "nowhere")])


def test_the_plateau_panel_is_fitted_to_the_run_after_its_warm_up():
    import matplotlib.pyplot as plt

    from erci.analysis import plots

    # Reacher-like: a warm-up at -50, then a plateau rising from -9 to -6 over 1000 episodes
    rng = np.random.default_rng(0)
    runs = [np.r_[np.full(30, -50.0), np.linspace(-9, -6, 961) + rng.normal(0, 0.1, 961)] for _ in range(5)]
    curves = {("reacher", "TD3"): runs, ("reacher", "TD3-ERCI"): [r + 0.2 for r in runs]}
    fig, (whole, tail) = plt.subplots(1, 2)
    plots._draw_pair(whole, tail, curves, "reacher", "td3", 10, rng)
    start = plots.plateau_from(1000)
    assert start == 200 and tail.get_xlim() == (200, 1000)
    lo, hi = tail.get_ylim()
    assert -9.0 < lo < -8.0 and -6.0 < hi < -5.5  # the plateau fills the panel
    assert whole.get_ylim()[0] < -49  # the whole run still shows the warm-up
    plt.close(fig)


def test_whiskers_far_beyond_the_bars_are_cut_at_the_axis():
    from erci.analysis.plots import robust_limits

    # the committed paper SAS panel: bars from -25 to +45 %, one whisker at +1208 %
    bars = np.array([-1.0, 45.0, -19.0, -1.0, -25.0, 25.0, 2.0, 3.0])
    ends = np.array([-40.0, 145.0, -25.0, 1208.0, -42.0, 18.0, -25.0, 66.0])
    lo, hi = robust_limits(bars, ends)
    assert lo == -42.0 and hi == pytest.approx(45.0 + 2 * 70.0)  # 145 shown, 1208 cut
    # whiskers within reach are all shown, and zero always is
    assert robust_limits(np.array([5.0, 10.0]), np.array([2.0, 14.0])) == (0.0, 14.0)


def test_table1_says_which_cpu_each_environments_runs_ran_on():
    from erci.analysis.runs import recorded_cpu
    from erci.analysis.tables import cpus_note

    intel = {"provenance": {"cpu": {"vendor": "GenuineIntel", "family": "6", "model": "167"}}}
    amd = {"provenance": {"cpu": {"vendor": "AuthenticAMD", "family": "23", "model": "49"}}}
    assert recorded_cpu(intel) == "Intel family 6 model 167" and recorded_cpu(amd) == "AMD family 23 model 49"
    assert recorded_cpu({"config": {}}) is None  # a run made before provenance was recorded
    per_run = pd.DataFrame({"env": ["reacher", "reacher", "intersection", "intersection", "intersection"],
                            "model": ["TD3", "TD3-ERCI", "TD3", "TD3-ERCI", "TD3-ERCI-placebo"],
                            "complete": [True, True, True, True, True],
                            "cpu": [recorded_cpu(intel), None, recorded_cpu(intel), recorded_cpu(amd),
                                    recorded_cpu(amd)]})
    note = cpus_note(per_run)
    # the placebo is no Table 1 model: Intersection counts two runs
    assert "Intersection on 2 CPU models: AMD family 23 model 49 (1 run), Intel family 6 model 167 (1 run)" in note
    assert "Reacher: Intel family 6 model 167 (1 run), not recorded (1 run)" in note


def test_tables_2_3_and_the_improvements_figure_say_highway_ran_as_highway_fast_v0(tmp_path):
    # the committed Highway cells are highway-fast-v0, not the paper's highway-v0: every table
    # note and the figure's title name the id the runs recorded
    from erci.analysis.plots import ids_as_run

    out = tmp_path / "tables"
    runs = ROOT / "results" / "reference" / "raw" / "paper" / "highway"
    assert main(["--runs", str(runs), "--out", str(out)]) == 0
    for name in ("table1.md", "table2.md", "table3.md", "table2.tex"):
        assert "Highway highway-fast-v0 (40 runs)" in (out / name).read_text(), name
    assert ids_as_run(out, ["highway"]) == " (as run: highway-fast-v0)"
    assert ids_as_run(tmp_path, ["highway"]) == ""  # no runs.csv: nothing claimed


@pytest.mark.parametrize("profile", ["quick", "paper"])
def test_the_committed_improvements_figure_is_its_tables(profile, tmp_path):
    """The committed Tables 2-3 figure is what its committed tables draw (a rebuilt table
    without its redrawn figure fails here)."""
    from erci.analysis.plots import plot_improvements

    ref = Path(__file__).resolve().parents[1] / "results" / "reference"
    plot_improvements(ref / "tables" / profile, tmp_path)
    for name in ("improvements.png", "improvements.pdf"):
        assert (tmp_path / name).read_bytes() == (ref / "figures" / profile / name).read_bytes(), name
