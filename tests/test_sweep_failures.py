"""A sweep survives what happens around it (issue 27): a locked, refused or crashing cell is
reported and the other cells train. Real multiruns (basic and joblib launchers) of tiny
Pendulum cells, each from a throwaway copy of the tree."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from erci.runlock import run_lock
from erci.sweep_filter import finished_run
from erci.sweep_progress import PROGRESS, read_state
from erci.train import train
from tests.conftest import CONF, ROOT, run_cli, smoke_cfg

CELL = ["env=pendulum", "profile=smoke", "env.max_episode_steps=40", "env.learning_starts=20",
        "logging.progress_bar=false"]
LAUNCHERS = {"basic": [], "joblib": ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]}
RUNS = Path("smoke/pendulum/td3-uniform")


def copy_tree(dst: Path) -> Path:
    """What a sweep reads of the project (code, plugins, configs), copied to ``dst``;
    ``python -m erci.train`` started there imports and composes this copy."""
    for name in ("erci", "hydra_plugins", "conf"):
        shutil.copytree(ROOT / name, dst / name, ignore=shutil.ignore_patterns("__pycache__"))
    return dst


def summary(stderr: str) -> dict[str, str]:
    """The sweep's closing summary: each cell it names -> the rest of its line."""
    assert "erci: sweep summary:" in stderr, stderr[-3000:]
    lines = stderr.split("erci: sweep summary:", 1)[1].splitlines()[1:]
    cells = {}
    for line in lines:
        if not line.startswith("  smoke/"):
            continue
        cell, _, rest = line.strip().partition(": ")
        cells[cell] = rest
    return cells


@pytest.mark.parametrize("launcher", sorted(LAUNCHERS))
def test_locked_refused_and_failed_cells_are_reported_and_the_others_train(launcher: str, tmp_path: Path):
    tree, out = copy_tree(tmp_path / "tree"), tmp_path / "res"
    # seed 2: finished with another batch size, so the sweep's config is refused there
    other = train(smoke_cfg(*CELL[2:], "seed=2", "algo.batch_size=32", tmp=out))
    before = {p.name: p.read_bytes() for p in other.iterdir() if p.name != ".lock"}
    # seed 3: its run directory's path is a file, so that cell crashes (FileExistsError)
    (out / RUNS / "seed_3").write_text("not a directory\n")
    # seed 1: trained by "another process" (this one) for the whole sweep
    # seed -1: an invalid value, refused when the cell's config is validated
    # seeds 0 and 4 train; 0 runs beside the first refusal, which used to kill it (joblib)
    with run_lock(out / RUNS / "seed_1"):
        proc = run_cli(["-m", *CELL, "seed=0,-1,2,1,3,4", f"results_dir={out}", *LAUNCHERS[launcher]],
                       cwd=tree, timeout=400)
    assert proc.returncode == 1, proc.stdout[-2000:] + proc.stderr[-3000:]
    for seed in (0, 4):
        assert (out / RUNS / f"seed_{seed}" / "summary.json").exists(), proc.stderr[-3000:]
    assert {p.name: p.read_bytes() for p in other.iterdir() if p.name != ".lock"} == before  # refused: untouched
    assert "erci: sweep summary: 2 of 6 cells completed; these did not:" in proc.stderr
    cells = summary(proc.stderr)
    assert sorted(cells) == [str(RUNS / f"seed_{s}") for s in ("-1", "1", "2", "3")]
    assert cells[str(RUNS / "seed_1")].startswith("locked: ")
    assert f"{out / RUNS / 'seed_1'} is being trained by another process (pid " in cells[str(RUNS / "seed_1")]
    assert cells[str(RUNS / "seed_2")].startswith("refused: ")
    assert "holds results of a different config: algo.batch_size: saved 32, now 256" in cells[str(RUNS / "seed_2")]
    assert cells[str(RUNS / "seed_-1")] == "refused: invalid config key 'seed': must be >= 0, got -1"
    crash = cells[str(RUNS / "seed_3")]
    assert crash.startswith("failed: FileExistsError: ") and crash.endswith("train.log)")
    job_log = Path(crash.rsplit("(traceback in ", 1)[1][:-1])
    assert job_log == out / ".hydra" / RUNS / "seed_3" / "train.log"
    assert "Traceback" in job_log.read_text() and "FileExistsError" in job_log.read_text()
    state = read_state(out / ".hydra" / PROGRESS)
    assert state.line().startswith("sweep: 6/6 cells finished (1 locked, 2 refused, 1 failed), 0 running")


def test_an_invalid_cell_is_not_finished_and_does_not_stop_the_slurm_filter(tmp_path: Path):
    """The SLURM launcher composes each cell before submitting; an invalid one is submitted
    (its job refuses it, as a local cell) instead of ending the launch of all the others."""
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        raw = compose(config_name="config", overrides=[*CELL, "seed=-1", f"results_dir={tmp_path}"])
    assert finished_run(raw, tmp_path) is None


def test_progress_line_and_summary_name_each_outcome(tmp_path: Path):
    path = tmp_path / PROGRESS
    lines = [{"event": "sweep", "sweep": "S", "total": 5, "parallel": 1, "t": 0.0},
             {"event": "start", "sweep": "S", "cell": "a", "t": 0.0, "complete": False},
             {"event": "end", "sweep": "S", "cell": "a", "t": 1.0, "status": "COMPLETED"},
             # finished with another config: complete when it started, yet refused
             {"event": "start", "sweep": "S", "cell": "b", "t": 1.0, "complete": True},
             {"event": "end", "sweep": "S", "cell": "b", "t": 1.0, "status": "FAILED", "outcome": "refused",
              "reason": "holds results of a different config"},
             {"event": "start", "sweep": "S", "cell": "c", "t": 1.0, "complete": False},
             {"event": "end", "sweep": "S", "cell": "c", "t": 1.0, "status": "FAILED", "outcome": "locked",
              "reason": "being trained by another process"},
             {"event": "start", "sweep": "S", "cell": "d", "t": 1.0, "complete": False},
             {"event": "end", "sweep": "S", "cell": "d", "t": 2.0, "status": "FAILED"}]  # no outcome recorded
    path.write_text("".join(json.dumps(e) + "\n" for e in lines))
    st = read_state(path, "S")
    assert st.line().startswith("sweep: 4/5 cells finished (1 locked, 1 refused, 1 failed), 0 running")
    assert st.not_completed() == {"b": ("refused", "holds results of a different config"),
                                  "c": ("locked", "being trained by another process"),
                                  "d": ("failed", "no reason recorded")}
