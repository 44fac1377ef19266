"""A run's numbers depend on its config and the machine's build, never on the machine's
load or on how it was launched (docs/reproducibility.md)."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml

from erci.run.provenance import usable_cpus
from erci.train import train
from tests.conftest import ROOT, read_episodes, smoke_cfg, torch_threads

# Long enough for 20 actor updates on 256-sample batches (where the thread count
# showed in the 9th digit of episode 1's return), short enough for seconds per run.
# torch_threads=0 (one thread per usable CPU) rather than the default 1: the effects under
# test (an inherited count, OMP_DYNAMIC shrinking a team under load) need a team of 2 or more.
FAST = ["env=pendulum", "profile=smoke", "profile.episodes=2", "profile.checkpoint_every=100",
        "env.max_episode_steps=40", "env.learning_starts=40", "logging.progress_bar=false", "torch_threads=0"]
RUN = Path("smoke/pendulum/td3-uniform/seed_0")
BUSY_SECONDS = 180  # an upper bound: the loops are killed as soon as the run ends

pytestmark = pytest.mark.skipif(usable_cpus() < 2, reason="thread-count effects need 2 CPUs")


@contextlib.contextmanager
def busy_cpus() -> Iterator[None]:
    """Load every CPU of this process with a busy-loop process of its own, bounded in time."""
    loop = f"import time\nend = time.monotonic() + {BUSY_SECONDS}\nwhile time.monotonic() < end:\n    pass\n"
    procs = [subprocess.Popen([sys.executable, "-c", loop]) for _ in range(usable_cpus())]
    try:
        yield
    finally:
        for p in procs:
            p.kill()
            p.wait(timeout=30)


def _cli(out: Path, env: dict[str, str] | None = None) -> Path:
    proc = subprocess.run([sys.executable, "-m", "erci.train", *FAST, f"results_dir={out}"], cwd=ROOT,
                          capture_output=True, text=True, timeout=600, env={**os.environ, **(env or {})})
    assert proc.returncode == 0, proc.stderr[-2000:]
    return out / RUN


@pytest.fixture(scope="module")
def idle_cli_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The cell run as a user runs it: a fresh ``python -m erci.train`` with nothing beside it."""
    return _cli(tmp_path_factory.mktemp("idle"))


def test_in_process_run_under_load_equals_cli_run(idle_cli_run: Path, tmp_path: Path):
    # This process's thread count left at 1, as an earlier run with torch_threads=1 or
    # env.async_step leaves it (test_async_step.py before test_train.py did); the run must
    # still compute with the thread count its config asks for.
    with torch_threads(1), busy_cpus():
        run_dir = train(smoke_cfg(*FAST[1:], tmp=tmp_path))
    assert read_episodes(run_dir / "episodes.csv") == read_episodes(idle_cli_run / "episodes.csv")
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert saved["provenance"]["threads"]["torch"] == usable_cpus()


def test_cli_run_under_load_with_omp_dynamic_equals_idle_run(idle_cli_run: Path, tmp_path: Path):
    # OMP_DYNAMIC=true (set by some cluster environments) lets libgomp size each thread team
    # by the load average: on a busy machine a 2-thread run then computes with 1 thread.
    with busy_cpus():
        run_dir = _cli(tmp_path, {"OMP_DYNAMIC": "true"})
    assert read_episodes(run_dir / "episodes.csv") == read_episodes(idle_cli_run / "episodes.csv")
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    assert saved["provenance"]["env"]["OMP_DYNAMIC"] == "true"
    assert saved["provenance"]["threads"]["omp_dynamic"] == [False]  # switched off for the run
