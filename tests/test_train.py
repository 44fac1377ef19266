"""Runs are reproducible, resumable after a kill, and refuse to mix results."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from erci.run.checkpoint import CheckpointError
from erci.run.layout import CHECKPOINT, SUMMARY
from erci.run.lock import RunLocked, run_lock
from erci.train import train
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


def _files(run_dir: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(run_dir.iterdir()) if p.is_file() and p.name != ".lock"}


def test_finished_run_asked_with_another_config_is_refused_then_overwritten(tmp_path):
    run_dir = train(smoke_cfg(*FAST[1:], tmp=tmp_path))
    before = _files(run_dir)
    proc = run_cli(FAST + ["algo.gamma=0.9", "algo.batch_size=64", f"results_dir={tmp_path}"], timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "different config" in proc.stderr and "algo.gamma" in proc.stderr and "algo.batch_size" in proc.stderr
    assert "overwrite=true" in proc.stderr and "already complete" not in proc.stdout + proc.stderr
    assert _files(run_dir) == before

    proc = run_cli(FAST + ["algo.gamma=0.9", "algo.batch_size=64", "overwrite=true", f"results_dir={tmp_path}"],
                   timeout=300)
    assert proc.returncode == 0, proc.stderr
    import yaml

    saved = yaml.safe_load((run_dir / "config.yaml").read_text())["config"]
    assert saved["algo"]["gamma"] == 0.9 and saved["algo"]["batch_size"] == 64 and "overwrite" not in saved
    expected = train(smoke_cfg(*FAST[1:], "algo.gamma=0.9", "algo.batch_size=64", tmp=tmp_path / "fresh"))
    assert read_episodes(run_dir / "episodes.csv") == read_episodes(expected / "episodes.csv")
    assert (run_dir / SUMMARY).exists() and not (run_dir / CHECKPOINT).exists()


def test_checkpointed_run_asked_with_another_config_names_overwrite(tmp_path):
    out = _interrupted_run(tmp_path)
    proc = run_cli(FAST + ["algo.tau=0.01", f"results_dir={out}"], timeout=120)
    assert proc.returncode == 2 and "algo.tau" in proc.stderr and "overwrite=true" in proc.stderr
    assert (out / RUN / CHECKPOINT).exists()


def test_second_process_on_a_running_run_exits_naming_the_holder(tmp_path):
    out = tmp_path / "locked"
    csv_path = out / RUN / "episodes.csv"
    args = FAST + ["profile.episodes=400", f"results_dir={out}"]
    first = subprocess.Popen([sys.executable, "-m", "erci.train", *args], cwd=ROOT,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 240
        while time.time() < deadline and first.poll() is None and not (csv_path.exists() and read_episodes(csv_path)):
            time.sleep(0.05)
        assert first.poll() is None, "the first run ended before the second started"
        second = run_cli(args, timeout=120)
        assert first.poll() is None
        assert second.returncode != 0
        assert f"pid {first.pid}" in second.stderr and str(out / RUN) in second.stderr
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait(timeout=30)
    # the lock dies with its process: a SIGKILLed run's directory can be taken at once
    with run_lock(out / RUN):
        assert (out / RUN / ".lock").read_text().split()[0] == str(os.getpid())


def test_sweep_leaves_a_locked_cell_to_its_holder_and_trains_the_others(tmp_path):
    # Two sweeps over one grid (or a sweep beside a single run) must not abort each other:
    # the locked cell fails alone, the rest of the grid trains, the exit status says so.
    out = tmp_path / "sweep"
    args = ["-m", *FAST, "seed=0,1", f"results_dir={out}", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]
    with run_lock(out / RUN):
        proc = run_cli(args, timeout=300)
    assert proc.returncode != 0
    assert f"{out / RUN} is being trained by another process (pid {os.getpid()}" in proc.stderr
    assert not (out / RUN / "episodes.csv").exists()
    other = out / RUN.parent / "seed_1"
    assert (other / "summary.json").exists() and len(read_episodes(other / "episodes.csv")) == 8


def test_lock_is_refused_in_process_while_held(tmp_path):
    with run_lock(tmp_path), pytest.raises(RunLocked, match=f"pid {os.getpid()}"):
        train(smoke_cfg(*FAST[1:]), run_dir=tmp_path)
    assert not (tmp_path / "episodes.csv").exists()


def test_failed_wandb_start_leaves_nothing_behind(tmp_path):
    import importlib.util

    if importlib.util.find_spec("wandb") is not None:
        pytest.skip("wandb is installed: this checks the refusal without it")
    proc = run_cli(FAST + ["logging.wandb=true", f"results_dir={tmp_path}"], timeout=120)
    assert proc.returncode == 2
    assert "logging.wandb" in proc.stderr and "pip install -e '.[wandb]'" in proc.stderr
    assert not (tmp_path / "smoke").exists()
