"""`python -m erci.explain RUN_DIR` on real runs, and its errors."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from erci.explain.report import ExplainError, load_records, write_report
from erci.explain.tracks import track_tscfs
from erci.train import train
from tests.conftest import ROOT, smoke_cfg

REACHER = ["env=reacher", "profile.episodes=26", "buffer.temp_capacity=600", "env.learning_starts=200"]


@pytest.fixture(scope="module")
def erci_run(tmp_path_factory):
    return train(smoke_cfg("buffer=erci", *REACHER, tmp=tmp_path_factory.mktemp("erci")))


def _explain(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "erci.explain", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)


def test_report_for_an_erci_run(erci_run, tmp_path):
    proc = _explain(str(erci_run), "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert "causal analyses" in proc.stdout and "report:" in proc.stdout
    md = (tmp_path / "explain.md").read_text()
    assert "## Every refresh" in md and "### Refresh 0" in md and "### Refresh 1" in md
    for fig in ("strengths.png", "timings.png"):
        data = (tmp_path / fig).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_uniform_run_has_no_causal_records(tmp_path):
    run = train(smoke_cfg("buffer=uniform", "env.max_episode_steps=50", tmp=tmp_path))
    proc = _explain(str(run))
    assert proc.returncode == 2
    assert "no causal records" in proc.stderr and "buffer=uniform" in proc.stderr


def test_not_a_run_directory(tmp_path):
    proc = _explain(str(tmp_path))
    assert proc.returncode == 2 and "is not a run directory" in proc.stderr


def test_damaged_record_names_file_and_line(erci_run, tmp_path):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(erci_run, copy)
    path = copy / "causal_records.jsonl"
    lines = path.read_text().splitlines()
    lines[1] = lines[1][: len(lines[1]) // 2]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ExplainError, match=r"causal_records.jsonl:2: corrupt record"):
        load_records(copy)
    proc = _explain(str(copy))
    assert proc.returncode == 2 and ":2: corrupt record" in proc.stderr
    with pytest.raises(ExplainError):
        write_report(copy)


def test_unreadable_config_is_named_and_the_report_still_written(erci_run, tmp_path):
    # the config only labels the report (its buffer); the records are what it explains
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(erci_run, copy)
    (copy / "config.yaml").write_text("config: {buffer: [unclosed\n")
    proc = _explain(str(copy), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert f"{copy / 'config.yaml'}: unreadable" in proc.stderr
    assert "### Refresh 0" in (tmp_path / "out" / "explain.md").read_text()


def _rec(refresh: int, cents: dict[str, np.ndarray]) -> dict:
    return {"refresh": refresh, "fallback": None,
            "tscfs": [{"name": n, "centroid": c.tolist()} for n, c in cents.items()]}


def test_tscfs_are_tracked_across_refreshes_by_centroid():
    t = np.linspace(0, 1, 20)[:, None]
    rise, fall = np.hstack([t, 0 * t]), np.hstack([1 - t, 0 * t])
    jump = np.hstack([0 * t, 5 + t])
    # refresh 1 renumbers the same two factors (and at another length); refresh 2 adds a new one
    records = [_rec(0, {"F1": rise, "F2": fall}),
               _rec(1, {"F1": fall[::2] + 0.01, "F2": rise[::2]}),
               {"refresh": 2, "fallback": "too few episodes", "tscfs": []},
               _rec(3, {"F1": rise, "F2": jump, "F3": fall})]
    tracks = track_tscfs(records)
    assert tracks[0] == {"F1": 0, "F2": 1}
    assert tracks[1] == {"F1": 1, "F2": 0}
    assert tracks[2] == {}
    assert tracks[3] == {"F1": 0, "F2": 2, "F3": 1}
