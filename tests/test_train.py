"""Runs are reproducible, resumable after a kill, and refuse to mix results."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from erci.checkpoint import CheckpointError
from erci.train import CHECKPOINT, SUMMARY, train
from tests.conftest import ROOT, read_episodes, run_cli, signal_after_rows, smoke_cfg

# Short Pendulum episodes keep these end-to-end runs to a few seconds.
FAST = ["env=pendulum", "profile=smoke", "profile.episodes=8", "profile.checkpoint_every=2",
        "env.max_episode_steps=40", "env.learning_starts=40", "logging.progress_bar=false"]
RUN = Path("smoke/pendulum/td3-uniform/seed_0")


def test_seeded_run_is_repeatable(tmp_path):
    a = train(smoke_cfg(*FAST[1:], tmp=tmp_path / "a"))
    b = train(smoke_cfg(*FAST[1:], tmp=tmp_path / "b"))
    rows_a, rows_b = read_episodes(a / "episodes.csv"), read_episodes(b / "episodes.csv")
    assert len(rows_a) == 8 and rows_a == rows_b
    assert (a / SUMMARY).exists() and not (a / CHECKPOINT).exists()
    assert (a / "final_model.pt").exists()


def test_sigkill_then_resume_equals_uninterrupted(tmp_path):
    full = run_cli(FAST + [f"results_dir={tmp_path / 'full'}"], timeout=300)
    assert full.returncode == 0, full.stderr
    expected = read_episodes(tmp_path / "full" / RUN / "episodes.csv")

    out = tmp_path / "killed"
    csv_path = out / RUN / "episodes.csv"
    # Kill after an odd number of episodes, i.e. after rows the last checkpoint lacks.
    proc = signal_after_rows(FAST + [f"results_dir={out}"], csv_path, 5, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL, "run finished before it could be killed"
    partial = read_episodes(csv_path)
    assert 5 <= len(partial) < 8
    assert (out / RUN / CHECKPOINT).exists()

    resumed = run_cli(FAST + [f"results_dir={out}"], timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming" in resumed.stdout + resumed.stderr
    assert read_episodes(csv_path) == expected


def test_sigterm_checkpoints_and_resumes(tmp_path):
    out = tmp_path / "term"
    csv_path = out / RUN / "episodes.csv"
    proc = signal_after_rows(FAST + ["profile.checkpoint_every=100", f"results_dir={out}"], csv_path, 3,
                             signal.SIGTERM, stderr=subprocess.PIPE)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "checkpoint saved" in err
    n_done = len(read_episodes(csv_path))
    assert n_done < 8 and (out / RUN / CHECKPOINT).exists()
    resumed = run_cli(FAST + ["profile.checkpoint_every=100", f"results_dir={out}"], timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    reference = train(smoke_cfg(*FAST[1:], "profile.checkpoint_every=100", tmp=tmp_path / "ref"))
    assert read_episodes(csv_path) == read_episodes(reference / "episodes.csv")


def test_finished_run_is_not_retrained(tmp_path):
    cfg = smoke_cfg(*FAST[1:], tmp=tmp_path)
    run_dir = train(cfg)
    before = (run_dir / "episodes.csv").read_text()
    stamp = (run_dir / SUMMARY).stat().st_mtime_ns
    proc = run_cli(FAST + [f"results_dir={tmp_path}"], timeout=120)
    assert proc.returncode == 0 and "already complete" in proc.stdout + proc.stderr
    assert (run_dir / "episodes.csv").read_text() == before
    assert (run_dir / SUMMARY).stat().st_mtime_ns == stamp


def _interrupted_run(tmp_path: Path) -> Path:
    """A run left with a checkpoint, as a pre-empted job leaves it."""
    out = tmp_path / "pre"
    proc = subprocess.Popen([sys.executable, "-m", "erci.train", *FAST, f"results_dir={out}"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ckpt = out / RUN / CHECKPOINT
    deadline = time.time() + 240
    while time.time() < deadline and proc.poll() is None and not ckpt.exists():
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert ckpt.exists()
    return out


def test_mismatched_config_is_refused(tmp_path):
    out = _interrupted_run(tmp_path)
    proc = run_cli(FAST + ["algo.gamma=0.9", f"results_dir={out}"], timeout=120)
    assert proc.returncode == 2
    assert "different config" in proc.stderr and "algo.gamma" in proc.stderr


def test_corrupt_checkpoint_is_refused(tmp_path):
    out = _interrupted_run(tmp_path)
    ckpt = out / RUN / CHECKPOINT
    ckpt.write_bytes(ckpt.read_bytes()[:1000])
    cfg = smoke_cfg(*FAST[1:], tmp=out)
    with pytest.raises(CheckpointError, match="corrupt"):
        train(cfg)
    proc = run_cli(FAST + [f"results_dir={out}"], timeout=120)
    assert proc.returncode == 2 and str(ckpt) in proc.stderr


def test_run_records_config_and_versions(tmp_path):
    run_dir = train(smoke_cfg(*FAST[1:], tmp=tmp_path))
    import yaml

    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert saved["versions"]["env_id"] == "Pendulum-v1"
    assert saved["config"]["algo"]["name"] == "td3"
    assert json.loads((run_dir / SUMMARY).read_text())["episodes"] == 8
