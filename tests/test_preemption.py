"""Stop signals are honoured from the moment the handlers are installed, before training
starts as well as during it (the SLURM requeue path itself runs in tests/test_slurm.py)."""

from __future__ import annotations

import subprocess
import sys

from erci.run.layout import CHECKPOINT
from tests.conftest import ROOT, read_episodes, run_cli
from tests.test_train import FAST, RUN

ARGS = [*FAST, "torch_threads=1"]

# A process that installs the handlers as the CLI and the SLURM launcher do, receives
# SIGUSR1 while the run is still being set up, then trains.
EARLY_SIGNAL = """
import os, signal, sys
from pathlib import Path
from erci.run import preemption
from erci.train import Preempted, train
from tests.conftest import smoke_cfg

preemption.install()
cfg = smoke_cfg(*sys.argv[2:], tmp=Path(sys.argv[1]))
os.kill(os.getpid(), signal.SIGUSR1)
try:
    train(cfg)
except Preempted as exc:
    print("preempted by", exc.signum)
"""


def test_signal_during_setup_stops_before_training_and_resume_is_unchanged(tmp_path):
    out = tmp_path / "early"
    proc = subprocess.run([sys.executable, "-c", EARLY_SIGNAL, str(out), *ARGS[1:]], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "preempted by 10"
    csv_path = out / RUN / "episodes.csv"
    assert not csv_path.exists() or read_episodes(csv_path) == []
    assert not (out / RUN / CHECKPOINT).exists()

    resumed = run_cli(ARGS + [f"results_dir={out}"], timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    full = run_cli(ARGS + [f"results_dir={tmp_path / 'full'}"], timeout=300)
    assert full.returncode == 0, full.stderr[-2000:]
    assert read_episodes(csv_path) == read_episodes(tmp_path / "full" / RUN / "episodes.csv")
