"""erci.analysis.compare against the committed reference, and the noise floor of Tables 2-3."""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from erci.analysis import compare, noise, tables
from erci.analysis.runs import run_metrics
from erci.run import provenance
from tests.conftest import ROOT

REFERENCE = ROOT / "results" / "reference" / "raw" / "quick"
# One environment of the reference grid (16 cells) keeps these tests to seconds.
ENV = "reacher"

pytestmark = pytest.mark.skipif(not (REFERENCE / ENV).is_dir(), reason="no committed reference runs")


def _copy(dst: Path) -> Path:
    shutil.copytree(REFERENCE / ENV, dst / ENV)
    return dst


def _rewrite(csv_path: Path, edit) -> None:
    with open(csv_path, newline="") as f:
        rows = list(csv.reader(f))
    rows = [rows[0]] + [edit(r, rows[0]) for r in rows[1:]]
    with open(csv_path, "w", newline="") as f:
        csv.writer(f).writerows(rows)


@pytest.fixture
def grids(tmp_path: Path) -> tuple[Path, Path]:
    return _copy(tmp_path / "new"), _copy(tmp_path / "ref")


def test_cells_identical_float_different_unfinished_missing(grids):
    new, ref = grids
    cell = new / ENV / "td3-erci" / "seed_0"
    col = "return"

    def last_bit(r, h):
        if r[h.index("episode")] == "37":
            r[h.index(col)] = repr(math.nextafter(float(r[h.index(col)]), math.inf))
        return r

    _rewrite(cell / "episodes.csv", last_bit)
    # wall_time is not a result: a different one leaves the cell identical
    _rewrite(new / ENV / "td3-uniform" / "seed_0" / "episodes.csv",
             lambda r, h: r[: h.index("wall_time")] + ["9.999"] + r[h.index("wall_time") + 1:])
    shutil.rmtree(new / ENV / "ddpg-per" / "seed_1")
    partial = new / ENV / "ddpg-uniform" / "seed_1"
    (partial / "summary.json").unlink()
    lines = (partial / "episodes.csv").read_text().splitlines()
    (partial / "episodes.csv").write_text("\n".join(lines[:11]) + "\n")

    results = {(c.model, c.seed): c for c in compare.compare_cells(new, ref)}
    assert len(results) == 16
    diff = results[("td3-erci", 0)]
    assert diff.status == "float-different" and diff.episode == 37 and diff.column == "return"
    assert float(diff.new) == math.nextafter(float(diff.reference), math.inf)
    assert results[("td3-uniform", 0)].status == "identical"
    assert results[("ddpg-per", 1)].status == "missing"
    assert results[("ddpg-uniform", 1)].status == "unfinished"
    assert results[("ddpg-uniform", 1)].note == "10 of 150 episodes, equal so far"
    assert sum(c.status == "identical" for c in results.values()) == 13


def test_table_entries_within_the_reference_seed_spread(grids):
    new, ref = grids
    same = compare.compare_tables(run_metrics(new), run_metrics(ref))
    assert len(same) == 16 and same["within_seed_spread"].all()
    assert np.allclose(same["new"], same["reference"], equal_nan=True)
    # TD3-ERCI's returns raised far beyond anything its seeds show: AS leaves the range
    for seed in (0, 1):
        _rewrite(new / ENV / "td3-erci" / f"seed_{seed}" / "episodes.csv",
                 lambda r, h: [*r[:2], repr(float(r[2]) + 1000.0), *r[3:]])
    moved = compare.compare_tables(run_metrics(new), run_metrics(ref)).set_index(["model", "metric"])
    row = moved.loc[("TD3-ERCI", "AS")]
    assert row["new"] > row["ref_hi"] and not row["within_seed_spread"]
    assert moved.loc[("DDPG-PERCI", "AS"), "within_seed_spread"]  # untouched entries stay inside


def test_build_line_names_what_differs(grids):
    new, ref = grids
    line = compare.build_line(new, ref)  # the committed reference records no provenance
    assert line.startswith("build: matches the reference's where both record it")
    assert "not recorded on both sides: " in line and "cpu.model_name" in line and "versions.torch" not in line
    prov = provenance.collect()
    for root, model in ((new, prov["cpu"]["model_name"]), (ref, "Other CPU")):
        for path in root.rglob("config.yaml"):
            saved = yaml.safe_load(path.read_text())
            saved["provenance"] = {**prov, "cpu": {**prov["cpu"], "model_name": model}}
            path.write_text(yaml.safe_dump(saved))
    line = compare.build_line(new, ref)
    assert line.startswith("build: DIFFERS") and f"cpu.model_name: {prov['cpu']['model_name']} != Other CPU" in line
    assert compare.build_line(new, new).startswith("build: matches the reference's — every cell")


def test_cli_reports_and_refuses_bad_paths(grids, capsys):
    new, ref = grids
    assert compare.main(["--runs", str(new), "--reference", str(ref), "--strict"]) == 0
    out = capsys.readouterr().out
    assert "cells: 16 identical" in out and "16 of 16 entries fall within" in out
    assert compare.main(["--runs", str(new / "nope"), "--reference", str(ref)]) == 2
    assert f"--runs {new / 'nope'}: no such directory" in capsys.readouterr().err
    shutil.rmtree(new / ENV / "td3-per" / "seed_0")
    assert compare.main(["--runs", str(new), "--reference", str(ref), "--strict"]) == 1


def test_seed_splits():
    assert noise.seed_splits([0, 1]) == [([0], [1])]
    assert len(noise.seed_splits([0, 1, 2, 3])) == 3
    assert len(noise.seed_splits([0, 1, 2, 3, 4])) == 10
    assert noise.seed_splits([3]) == []
    for a, b in noise.seed_splits(list(range(10)), max_splits=7):
        assert not set(a) & set(b) and len(a) == len(b) == 5


def test_noise_floor_from_seed_halves_and_hardware(grids):
    new, ref = grids
    per_run = run_metrics(ref)
    table = noise.noise_table(per_run).set_index(["model", "metric"])
    # the floor at 2 seeds: the entry from seed 0's runs against the entry from seed 1's
    by_seed = [tables.relative_changes(tables.table1_from_runs(per_run[per_run["seed"] == s], [s], None)[0],
                                       tables.PAIRS_T2).set_index("model") for s in (0, 1)]
    expect = abs(by_seed[0].loc["TD3-ERCI", "AS"] - by_seed[1].loc["TD3-ERCI", "AS"])
    assert table.loc[("TD3-ERCI", "AS"), "seed_halves"] == pytest.approx(expect)
    assert table.loc[("TD3-ERCI", "AS"), "n_splits"] == 1 and expect > 0
    # a second run of the grid elsewhere: its difference joins the floor when larger
    _rewrite(new / ENV / "td3-erci" / "seed_0" / "episodes.csv",
             lambda r, h: [*r[:2], repr(float(r[2]) * 0.5), *r[3:]])
    hw = noise.noise_table(per_run, other=run_metrics(new)).set_index(["model", "metric"])
    row = hw.loc[("TD3-ERCI", "AS")]
    assert row["hardware"] > 0 and row["floor"] == max(row["hardware"], row["seed_halves"])
    assert hw.loc[("DDPG-PERCI", "AS"), "hardware"] == 0
    floor = noise.table_noise_floor(per_run)
    assert floor("TD3-ERCI", "AS") == pytest.approx(expect)
    assert floor("no such model", "AS") is None
    # the hook Tables 2-3 call
    assert tables._noise_floor(per_run)("TD3-ERCI", "AS") == pytest.approx(expect)


def test_no_noise_floor_from_one_seed(grids):
    _, ref = grids
    per_run = run_metrics(ref)
    one = noise.noise_table(per_run[per_run["seed"] == 0])
    assert one["floor"].isna().all() and (one["n_splits"] == 0).all()
