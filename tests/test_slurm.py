"""Sweeps on a real SLURM cluster through ``hydra/launcher=slurm``: pre-empted and timed-out
cells are requeued and finish unattended, equal to an uninterrupted run; finished cells
are never submitted.

These tests need a running cluster: ``make test-slurm`` starts a throwaway single-node one
(scripts/slurm/cluster.sh), runs them against it and stops it. They are excluded from the
default run (pyproject addopts).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from erci.sweep.progress import PROGRESS, read_state
from tests.conftest import ROOT, read_episodes, run_cli

pytestmark = pytest.mark.slurm

# Pendulum with 40-step episodes, one torch thread everywhere (so SLURM and local runs
# compute the same numbers).
CELL = ["env=pendulum", "profile=smoke", "env.max_episode_steps=40", "env.learning_starts=20",
        "logging.progress_bar=false", "torch_threads=1"]
RUN = Path("smoke/pendulum/td3-uniform")
# One CPU and 1 GB per job: both cells of the requeue test run at once on a 2-core node.
SLURM = ["hydra/launcher=slurm", "hydra.launcher.partition=debug", "hydra.launcher.cpus_per_task=1",
         "hydra.launcher.mem_gb=1"]
# Long enough to outlast the first allocation of a 3-minute job (SLURM's warning comes
# ~120 s in) on an idle machine too: 200 episodes (8,000 steps) took 59 s on an idle
# 2-core machine and finished before the limit; 600 take ~3 CPU-minutes, ~4.5 min beside
# the other two runs of the test.
EPISODES = 600
LONG = [f"profile.episodes={EPISODES}", "profile.checkpoint_every=20"]


@pytest.fixture(scope="module")
def cluster() -> str:
    conf = os.environ.get("SLURM_CONF")
    if not conf or not Path(conf).exists():
        pytest.fail("SLURM_CONF names no cluster: run these tests with `make test-slurm`")
    ping = subprocess.run(["scontrol", "ping"], capture_output=True, text=True, timeout=30)
    if ping.returncode != 0 or "UP" not in ping.stdout:
        pytest.fail(f"slurmctld does not answer ({ping.stdout.strip()} {ping.stderr.strip()}): "
                    "run these tests with `make test-slurm`")
    return conf


def multirun(args: list[str], log: Path) -> subprocess.Popen:
    """Start ``python -m erci.train -m ARGS`` (its output in ``log``); wait for it yourself."""
    out = open(log, "w")  # noqa: SIM115 (closed when the child exits: the child holds its copy)
    try:
        return subprocess.Popen([sys.executable, "-m", "erci.train", "-m", *args], cwd=ROOT, stdout=out,
                                stderr=subprocess.STDOUT, text=True, env={**os.environ, "HYDRA_FULL_ERROR": "1"})
    finally:
        out.close()


def finish(proc: subprocess.Popen, log: Path, timeout: float) -> str:
    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
    text = log.read_text()
    assert proc.returncode == 0, text[-4000:]
    return text


def job_dirs(results: Path) -> list[Path]:
    """submitit's per-job folders of the sweeps that wrote into ``results``."""
    return sorted(p for p in results.rglob(".submitit/*") if p.is_dir())


def wait_for(what: str, predicate, timeout: float, proc: subprocess.Popen | None = None):
    deadline = time.time() + timeout
    while time.time() < deadline:
        value = predicate()
        if value:
            return value
        assert proc is None or proc.poll() is None, f"the multirun ended while waiting for {what}"
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}")


def job_log(job_dir: Path) -> str:
    return "".join(p.read_text(errors="replace") for p in sorted(job_dir.glob("*_log.*")))


def submitit_lines(job_dir: Path, text: str) -> int:
    """Lines of submitit's own log format (``submitit LEVEL (time) - message``) containing ``text``."""
    lines = "".join(p.read_text(errors="replace") for p in job_dir.glob("*_log.out")).splitlines()
    return sum(1 for line in lines if line.startswith("submitit ") and text in line)


def requeue_count(job_id: str) -> int:
    """How many times SLURM requeued the job (its accounting records one REQUEUED row each)."""
    out = subprocess.run(["sacct", "-D", "-X", "-n", "-P", "-o", "State", "-j", job_id],
                         capture_output=True, text=True, timeout=30, check=True).stdout
    return out.split().count("REQUEUED")


def rows(csv_path: Path) -> int:
    return len(read_episodes(csv_path)) if csv_path.exists() else 0


def test_finished_cells_are_not_submitted(cluster, tmp_path):
    results = tmp_path / "raw"
    local = run_cli(CELL + ["seed=0", f"results_dir={results}"], timeout=600)
    assert local.returncode == 0, local.stderr[-2000:]
    summary = results / RUN / "seed_0" / "summary.json"
    stamp = summary.stat().st_mtime_ns

    log = tmp_path / "first.log"
    text = finish(multirun(CELL + SLURM + ["seed=0,1", f"results_dir={results}"], log), log, 600)
    assert "1 of 2 cells to submit (1 finished)" in text
    (job,) = job_dirs(results)
    assert "seed_1" in job_log(job) and "seed_0" not in job_log(job)
    assert (results / RUN / "seed_1" / "summary.json").exists()
    assert summary.stat().st_mtime_ns == stamp
    # the SLURM job inherited its sweep's id, so its cell counts in that sweep's progress
    state = read_state(results / ".hydra" / PROGRESS)
    # (and the finished cell left out counts as completed, not as a cell that never started)
    cells = {f"smoke/pendulum/td3-uniform/seed_{n}": "COMPLETED" for n in (0, 1)}
    assert state.sweep_id and state.finished == cells, state
    assert state.skipped == {"smoke/pendulum/td3-uniform/seed_0"}, state

    log = tmp_path / "again.log"
    text = finish(multirun(CELL + SLURM + ["seed=0,1", f"results_dir={results}"], log), log, 600)
    assert "0 of 2 cells to submit (2 finished)" in text
    assert job_dirs(results) == [job]


def test_preempted_and_timed_out_cells_are_requeued_and_finish(cluster, tmp_path):
    """One cell pre-empted twice with ``scancel --signal=USR1`` (mid-training, then while the
    requeued job's interpreter starts), one run under a 3-minute time limit; the same config
    as an uninterrupted local run, whose episodes.csv both must equal."""
    reference = subprocess.Popen([sys.executable, "-m", "erci.train", *CELL, *LONG, "seed=0",
                                  f"results_dir={tmp_path / 'ref'}"], cwd=ROOT, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
    pre, lim = tmp_path / "preempted", tmp_path / "timelimit"
    # timeout_min > 10: submitit counts a signal before 80 % of the limit as a pre-emption
    preempted = multirun(CELL + LONG + SLURM + ["seed=0", f"results_dir={pre}", "hydra.launcher.timeout_min=30"],
                         tmp_path / "preempted.log")
    # SLURM's USR1 comes 60-90 s before the 3-minute limit, i.e. 90-120 s into each allocation
    timed = multirun(CELL + LONG + SLURM + ["seed=0", f"results_dir={lim}", "hydra.launcher.timeout_min=3",
                                            "hydra.launcher.signal_delay_s=60", "hydra.launcher.max_num_timeout=20"],
                     tmp_path / "timelimit.log")

    csv_path = pre / RUN / "seed_0" / "episodes.csv"
    wait_for("3 episodes of the pre-empted cell", lambda: rows(csv_path) >= 3, 900, preempted)
    (job,) = job_dirs(pre)
    subprocess.run(["scancel", "--signal=USR1", job.name], check=True, timeout=30)
    done_before = wait_for("the requeue", lambda: requeue_count(job.name) >= 1 and rows(csv_path), 300, preempted)
    # the requeued job: signal it while its interpreter starts, long before our handlers are
    # installed (without the blocked-signal exec in front of it, SIGUSR1 would kill it)
    wait_for("the requeued job's start", lambda: submitit_lines(job, "Starting with JobEnvironment") >= 2,
             600, preempted)
    subprocess.run(["scancel", "--signal=USR1", job.name], check=True, timeout=30)

    _, ref_err = reference.communicate(timeout=1200)
    assert reference.returncode == 0, ref_err[-2000:]
    expected = read_episodes(tmp_path / "ref" / RUN / "seed_0" / "episodes.csv")
    assert len(expected) == EPISODES

    finish(preempted, tmp_path / "preempted.log", 1200)
    finish(timed, tmp_path / "timelimit.log", 1200)

    log = job_log(job)
    assert requeue_count(job.name) == 2, log[-3000:]
    assert submitit_lines(job, "this job is preempted") == 2, log[-3000:]
    assert submitit_lines(job, "this job is timed-out") == 0
    # pre-emptions do not use up the time-out budget (the default max_num_timeout of slurm.yaml)
    assert submitit_lines(job, "(3 remaining timeouts)") == 2
    assert 3 <= done_before < EPISODES
    # the second signal was held from the interpreter's start until the handlers were installed
    assert "nothing to save yet" in log or log.count("checkpoint saved in") == 2
    assert read_episodes(csv_path) == expected

    (tjob,) = job_dirs(lim)
    tlog = job_log(tjob)
    n = requeue_count(tjob.name)
    assert n >= 1, tlog[-3000:]
    assert submitit_lines(tjob, "this job is timed-out") == n, tlog[-3000:]
    assert submitit_lines(tjob, f"({20 - n} remaining timeouts)") == 1, tlog[-3000:]
    assert read_episodes(lim / RUN / "seed_0" / "episodes.csv") == expected


def docs_command(marker: str) -> list[str]:
    """The overrides of the command in docs/protocol.md that begins with ``marker`` (its
    continuation lines joined), so the test runs what the docs tell a user to run."""
    lines = (ROOT / "docs" / "protocol.md").read_text().splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.strip().startswith(marker))
    text = ""
    for ln in lines[start:]:
        text += ln.strip().removesuffix("\\") + " "
        if not ln.rstrip().endswith("\\"):
            break
    return text.replace("<your partition>", "<partition>").split()[4:]  # after "python -m erci.train -m"


def test_the_documented_capped_racetrack_grid_runs_on_slurm(cluster, tmp_path):
    """docs/protocol.md's cluster command for the capped Racetrack grid, at the smoke profile
    with one seed: every cell of the grid (2 algorithms x 4 replays) runs as a SLURM job and
    records the 300-step cap."""
    args = docs_command("python -m erci.train -m +experiment=table1 profile=paper env=racetrack")
    assert "env.max_episode_steps=300" in args and "hydra/launcher=slurm" in args
    results = tmp_path / "raw"
    swap = {"profile=paper": "profile=smoke", "seed=0,1,2,3,4": "seed=0"}
    args = [swap.get(a, f"results_dir={results}" if a.startswith("results_dir=") else a) for a in args]
    args = [a for a in args if not a.startswith("hydra.launcher.partition=")] + SLURM[1:]
    log = tmp_path / "grid.log"
    text = finish(multirun(args, log), log, 900)
    assert "8 of 8 cells to submit" in text
    runs = sorted((results / "smoke" / "racetrack").glob("*/seed_0"))
    assert [r.parent.name for r in runs] == [f"{a}-{b}" for a in ("ddpg", "td3")
                                             for b in ("erci", "per", "perci", "uniform")]
    for run in runs:
        assert (run / "summary.json").exists(), run
        cfg = yaml.safe_load((run / "config.yaml").read_text())
        env = cfg.get("config", cfg)["env"]
        assert env["max_episode_steps"] == 300 and env["id"].startswith("racetrack"), (run, env)
