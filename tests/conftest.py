"""Shared test helpers: compose real Hydra configs and run real training jobs."""

from __future__ import annotations

import contextlib
import csv
import fcntl
import importlib.util
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from erci.config import RunConfig, load_config
from erci.run.layout import is_finished

ROOT = Path(__file__).resolve().parents[1]
CONF = ROOT / "conf"


def load_script(rel: str):
    """The script ``ROOT / rel`` (e.g. ``scripts/rule_null_rate.py``) imported as a module, so a
    test calls its functions and main() in process."""
    path = ROOT / rel
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with torch at ``n`` intra-op threads, then restore this process's count."""
    old = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)


def compose_cfg(overrides: list[str]) -> RunConfig:
    """Compose ``conf/config.yaml`` with overrides exactly as the CLI would, then validate."""
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        raw = compose(config_name="config", overrides=overrides)
    return load_config(raw)


def smoke_cfg(*overrides: str, tmp: Path | None = None) -> RunConfig:
    base = ["profile=smoke", "env=pendulum", "logging.progress_bar=false"]
    if tmp is not None:
        base.append(f"results_dir={tmp}")
    return compose_cfg(base + list(overrides))


def run_cli(args: list[str], cwd: Path = ROOT, timeout: float = 600, **kw) -> subprocess.CompletedProcess:
    env = {**os.environ, "HYDRA_FULL_ERROR": "0"}
    return subprocess.run([sys.executable, "-m", "erci.train", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env=env, **kw)


def read_episodes(path: Path, drop: tuple[str, ...] = ("wall_time",)) -> list[dict[str, str]]:
    """Rows of an episodes.csv without the columns that legitimately differ between runs."""
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if k not in drop} for row in csv.DictReader(f)]


def signal_after_rows(args: list[str], csv_path: Path, rows: int, signum: int, timeout: float = 300,
                      stderr: int | None = subprocess.DEVNULL) -> subprocess.Popen:
    """Start ``python -m erci.train ARGS`` and send ``signum`` once ``csv_path`` holds
    ``rows`` episodes; returns the process (still to be waited for)."""
    proc = subprocess.Popen([sys.executable, "-m", "erci.train", *args], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=stderr, text=True)
    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None:
        if csv_path.exists() and len(read_episodes(csv_path)) >= rows:
            proc.send_signal(signum)
            break
        time.sleep(0.02)
    return proc


@pytest.fixture
def results(tmp_path: Path) -> Path:
    return tmp_path / "raw"


# Reacher: 50-step episodes; a 600-transition temporary buffer holds 12 episodes, so
# 26 episodes give two full analyses per run.
REACHER = ["env=reacher", "profile.episodes=26", "buffer.temp_capacity=600", "env.learning_starts=200"]
# The one TD3-ERCI run the whole test session shares (tests that only read its outputs):
# a fresh process through the CLI, so it also shows what a first TICC call does to threads.
ERCI_RUN_ARGS = ["algo=td3", "buffer=erci", "profile=smoke", "logging.progress_bar=false",
                 "profile.checkpoint_every=3", "torch_threads=1", *REACHER]
ERCI_RUN_REL = Path("smoke/reacher/td3-erci/seed_0")


@pytest.fixture(scope="session")
def erci_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The run directory of the shared TD3-ERCI Reacher run (two analyses). Read it, never
    write into it: copy it first (shutil.copytree) to damage or extend it.

    One run for the whole test session, also when pytest-xdist splits it over workers: they
    share pytest's base temporary directory, and the first worker to take the lock trains
    while the others wait for it."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # the workers' common parent (pytest-of-<user>/pytest-<n>/)
    root = base / "shared_erci"
    run = root / "raw" / ERCI_RUN_REL
    root.mkdir(exist_ok=True)
    with open(root / "fixture.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not is_finished(run):
            res = run_cli([*ERCI_RUN_ARGS, f"results_dir={root / 'raw'}", f"hydra.run.dir={root / 'hydra'}"],
                          timeout=600)
            assert res.returncode == 0, res.stderr[-2000:]
    return run
