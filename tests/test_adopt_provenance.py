"""scripts/adopt_rerun_provenance.py: a committed cell without provenance takes a rerun's
only when the two runs are the same run (every number but wall times), and keeps its own
text; a differing rerun or a cell with provenance leaves the cell byte for byte."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml

from tests.conftest import load_script

PROV = {"cpu": {"model_name": "AMD EPYC", "model": "49"}, "code": {"commit": "0123456789abcdef"}}


def _script():
    return load_script("scripts/adopt_rerun_provenance.py")


def _cell(root: Path, cell: str, returns: list[float], wall: float, provenance: dict | None) -> Path:
    d = root / "reacher" / cell / "seed_0"
    d.mkdir(parents=True)
    rows = "".join(f"{i},{50 * (i + 1)},{r},50,{wall + i}\n" for i, r in enumerate(returns))
    (d / "episodes.csv").write_text("episode,env_steps,return,length,wall_time\n" + rows)
    (d / "summary.json").write_text(json.dumps({"episodes": len(returns), "wall_time": wall}))
    cfg = {"seed": 0, **({"provenance": provenance} if provenance else {})}
    (d / "config.yaml").write_text("# the committed text\n" + yaml.safe_dump(cfg))
    return d


def _run(monkeypatch, capsys, ref: Path, new: Path, *extra: str) -> str:
    # both arguments are one environment's cells
    monkeypatch.setattr(sys, "argv", ["adopt", str(ref / "reacher"), str(new / "reacher"), "--date", "2026-12-22",
                                      *extra])
    _script().main()
    return capsys.readouterr().out


def test_an_identical_rerun_gives_its_provenance_and_others_leave_the_cell_alone(tmp_path, monkeypatch, capsys):
    ref, new = tmp_path / "ref", tmp_path / "new"
    same = _cell(ref, "td3-uniform", [-10.0, -9.5, -9.0], 100.0, None)
    _cell(new, "td3-uniform", [-10.0, -9.5, -9.0], 777.0, PROV)  # only the wall times differ
    other = _cell(ref, "td3-per", [-10.0, -9.5, -9.0], 100.0, None)
    _cell(new, "td3-per", [-10.0, -9.25, -9.0], 100.0, PROV)  # episode 1 differs
    has = _cell(ref, "ddpg-uniform", [-3.0], 1.0, {"cpu": {"model": "167"}})
    _cell(new, "ddpg-uniform", [-3.0], 2.0, PROV)
    before = {p: (p / "config.yaml").read_bytes() for p in (same, other, has)}

    out = _run(monkeypatch, capsys, ref, new)  # a dry run reports and writes nothing
    assert f"{same}: identical" in out and f"{other}: episodes differ from episode 1 on" in out
    assert f"{has}: has provenance, skipped" in out
    assert all((p / "config.yaml").read_bytes() == b for p, b in before.items())

    _run(monkeypatch, capsys, ref, new, "--write")
    text = (same / "config.yaml").read_text()
    assert text.startswith(before[same].decode())  # the cell's own text stays as it was
    cfg = yaml.safe_load(text)
    assert cfg["provenance"] == PROV and cfg["seed"] == 0
    assert "a rerun at commit 0123456 on 2026-12-22 (AMD EPYC, model 49)" in cfg["provenance_source"]
    assert (other / "config.yaml").read_bytes() == before[other]
    assert (has / "config.yaml").read_bytes() == before[has]
