"""A sweep survives what happens around it (issue 27): a locked, refused or crashing cell is
reported and the other cells train; a tree changed under a running sweep stops it, naming
the files. Real multiruns (basic and joblib launchers) of tiny Pendulum cells, each from a
throwaway copy of the tree, so that neither the test's edits reach the real tree nor an
edit of the real tree under a running test stops its sweep."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra

from erci.run.lock import run_lock
from erci.sweep.filter import finished_run
from erci.sweep.progress import PROGRESS, import_closure, read_state, tree_changes, tree_files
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


@pytest.mark.parametrize(("launcher", "change"), [("basic", "value"), ("joblib", "value"), ("joblib", "new_key")])
def test_a_config_changed_under_a_sweep_stops_it_naming_the_file(launcher: str, change: str, tmp_path: Path):
    """A cell starting after conf/ changed would compose another config than the cells
    before it (a value: silently; a key the running code does not know: the composition
    fails). The sweep stops instead, and says which file changed."""
    tree, out = copy_tree(tmp_path / "tree"), tmp_path / "res"
    proc = subprocess.Popen([sys.executable, "-m", "erci.train", "-m", *CELL, "profile.episodes=6", "seed=0,1,2,3",
                             f"results_dir={out}", *LAUNCHERS[launcher]], cwd=tree, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        # once a cell trains, edit the copy's config as a developer would
        deadline = time.time() + 300
        while time.time() < deadline and proc.poll() is None:
            if any(len(p.read_text().splitlines()) > 1 for p in out.glob(f"{RUNS}/seed_*/episodes.csv")):
                break
            time.sleep(0.02)
        yaml = tree / "conf" / "buffer" / "uniform.yaml"
        text = yaml.read_text()
        assert "capacity: 1000000" in text
        yaml.write_text(text.replace("capacity: 1000000", "capacity: 5000") if change == "value"
                        else text + "new_option: 1\n")
        _, stderr = proc.communicate(timeout=400)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 1, stderr[-3000:]
    assert ("erci: the tree this sweep runs from changed since it started: conf/buffer/uniform.yaml (modified). "
            "The sweep stopped") in stderr
    finished = [s for s in range(4) if (out / RUNS / f"seed_{s}" / "summary.json").exists()]
    assert 2 not in finished and 3 not in finished, finished  # they start after the edit
    for s in finished:  # no cell trained with the edited config
        assert "capacity: 1000000" in (out / RUNS / f"seed_{s}" / "config.yaml").read_text()
    assert f"erci: sweep summary: {len(finished)} of 4 cells completed; these did not:" in stderr
    if change == "value":
        # the first cell to start on the edited tree stopped the sweep, and is named
        # (with joblib the other worker may reach a new cell too before the sweep ends)
        stopped = {c: line for c, line in summary(stderr).items() if line.startswith("stopped: ")}
        assert stopped and set(stopped.values()) == \
            {"stopped: not started: conf/buffer/uniform.yaml (modified) changed since the sweep started"}
        for cell in stopped:
            assert not (out / cell / "episodes.csv").exists()


def test_tree_digest_names_what_changed(tmp_path: Path):
    base = tmp_path
    (base / "pkg").mkdir()
    (base / "pkg" / "a.py").write_text("x = 1\n")
    (base / "pkg" / "b.py").write_text("y = 2\n")
    (base / "conf" / "group").mkdir(parents=True)
    (base / "conf" / "config.yaml").write_text("a: 1\n")
    (base / "conf" / "group" / "one.yaml").write_text("b: 2\n")
    (base / "conf" / "notes.txt").write_text("not read by Hydra\n")
    roots = {"base": str(base), "code": ["pkg/a.py", "pkg/b.py"], "conf": [str(base / "conf")]}
    start = tree_files(roots)
    assert sorted(start) == ["conf/config.yaml", "conf/group/one.yaml", "pkg/a.py", "pkg/b.py"]
    # saved again unchanged, or a file no job reads: no change
    (base / "pkg" / "a.py").write_text("x = 1\n")
    (base / "conf" / "notes.txt").write_text("edited\n")
    (base / "pkg" / "c.py").write_text("outside the code a job imports\n")
    assert tree_changes(start, tree_files(roots)) == []
    (base / "conf" / "group" / "one.yaml").write_text("b: 3\n")
    (base / "conf" / "group" / "two.yaml").write_text("c: 1\n")
    (base / "pkg" / "b.py").unlink()
    assert tree_changes(start, tree_files(roots)) == \
        ["conf/group/one.yaml (modified)", "conf/group/two.yaml (added)", "pkg/b.py (removed)"]


def test_the_code_a_job_can_import():
    files = {p.relative_to(ROOT).as_posix() for p in import_closure(ROOT, ["erci.train"])}
    # imported inside functions (the causal module only for ERCI/PERCI) and through packages
    assert {"erci/causal/provider.py", "erci/causal/pipeline.py", "erci/replay/sum_tree.py",
            "erci/replay/__init__.py", "erci/__init__.py", "erci/run/lock.py"} <= files
    # never imported by training: editing the analysis code does not stop a sweep
    assert not {"erci/analysis/plots.py", "erci/explain/report.py", "erci/analysis/reference.py"} & files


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
