"""The committed Table 1 grid composes for every cell; launchers run real multiruns."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys

import pytest
import yaml

from erci.config import n_episodes
from erci.sweep.progress import PROGRESS, SWEEP_ID_VAR, _job_sweep_id, main, read_state, sweep_ids
from tests.conftest import CONF, ROOT, compose_cfg


def grid() -> dict[str, list[str]]:
    params = yaml.safe_load((CONF / "experiment" / "table1.yaml").read_text())["hydra"]["sweeper"]["params"]
    return {k: str(v).split(",") for k, v in params.items()}


def test_grid_is_the_papers():
    g = grid()
    assert sorted(g["env"]) == sorted(["highway", "intersection", "racetrack", "reacher", "humanoid"])
    assert sorted(g["algo"]) == ["ddpg", "td3"]
    assert sorted(g["buffer"]) == ["erci", "per", "perci", "uniform"]


@pytest.mark.parametrize("profile", ["quick", "paper"])
def test_every_cell_composes_and_validates(profile: str):
    g = grid()
    # the seed selects no config (profile_env is chosen by profile and env): one per profile
    seeds = g["seed"][-1:] if profile == "quick" else ["4"]
    for env, algo, buffer, seed in itertools.product(g["env"], g["algo"], g["buffer"], seeds):
        cfg = compose_cfg(["+experiment=table1", f"profile={profile}", f"env={env}", f"algo={algo}",
                           f"buffer={buffer}", f"seed={seed}"])
        assert (cfg.env.name, cfg.algo.name, cfg.buffer.name, cfg.seed) == (env, algo, buffer, int(seed))
        if profile == "paper":
            assert n_episodes(cfg) == 1000 and not cfg.env.fast
        else:
            assert n_episodes(cfg) < 1000
            # the causal module must run several times per run: budget / temp capacity
            assert cfg.buffer.temp_capacity <= 2000


def _multirun(launcher_args: list[str], tmp_path) -> subprocess.CompletedProcess:
    env = {**os.environ, "HYDRA_FULL_ERROR": "1"}
    return subprocess.run([sys.executable, "-m", "erci.train", "-m", "env=pendulum", "profile=smoke",
                           "env.max_episode_steps=40", "env.learning_starts=20", "logging.progress_bar=false",
                           "seed=0,1", f"results_dir={tmp_path}", *launcher_args],
                          cwd=ROOT, capture_output=True, text=True, timeout=600, env=env)


@pytest.mark.parametrize("launcher", [["hydra/launcher=submitit_local", "hydra.launcher.timeout_min=10"],
                                      ["hydra/launcher=joblib", "hydra.launcher.n_jobs=2"]])
def test_launcher_multirun_of_two_smoke_jobs(launcher: list[str], tmp_path):
    proc = _multirun(launcher, tmp_path)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    for seed in (0, 1):
        run = tmp_path / "smoke" / "pendulum" / "td3-uniform" / f"seed_{seed}"
        assert (run / "summary.json").exists(), f"{run} did not finish"
        assert len((run / "episodes.csv").read_text().splitlines()) == 1 + 2
        # Hydra's files stay out of the run directories and out of results_dir itself
        assert not (run / ".hydra").exists() and sorted(p.name for p in run.iterdir() if p.name.startswith("."))\
            == [".lock"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [".hydra", "smoke"]
    out = proc.stdout + proc.stderr
    # the launching process reports the sweep's end; joblib workers log each cell's end too
    assert "sweep: 2/2 cells finished, 0 running" in out, out[-3000:]
    state = read_state(tmp_path / ".hydra" / PROGRESS)
    assert (state.total, len(state.finished), state.running, state.failed) == (2, 2, 0, 0)
    assert len(state.walls) == 2 and not state.skipped
    # every job, in whichever process the launcher ran it, wrote its lines under its sweep's id
    events = [json.loads(line) for line in (tmp_path / ".hydra" / PROGRESS).read_text().splitlines()]
    assert state.sweep_id and {e["sweep"] for e in events} == {state.sweep_id} and len(events) == 5
    if "joblib" in launcher[0]:
        assert "sweep: 1/2 cells finished" in out and "per trained cell" in out
    # running the sweep again skips the finished cells
    again = _multirun(launcher, tmp_path)
    assert again.returncode == 0
    assert "sweep: 2/2 cells finished (2 already complete), 0 running" in again.stdout + again.stderr


def test_progress_eta_from_trained_cells_only(tmp_path):
    path = tmp_path / PROGRESS
    lines = [{"event": "sweep", "total": 10, "parallel": 2, "t": 0.0},
             {"event": "start", "cell": "a", "t": 0.0, "complete": True},
             {"event": "end", "cell": "a", "t": 1.0, "status": "COMPLETED"},
             {"event": "start", "cell": "b", "t": 1.0, "complete": False},
             {"event": "start", "cell": "c", "t": 1.0, "complete": False},
             {"event": "end", "cell": "b", "t": 61.0, "status": "COMPLETED"},
             {"event": "start", "cell": "d", "t": 61.0, "complete": False},
             {"event": "end", "cell": "c", "t": 121.0, "status": "COMPLETED"},
             {"event": "start", "cell": "e", "t": 121.0, "complete": False},
             {"event": "end", "cell": "e", "t": 122.0, "status": "FAILED"},
             # resumed from a checkpoint: finished in 5 s, which is no cell's time
             {"event": "start", "cell": "f", "t": 122.0, "complete": False, "resumed": True},
             {"event": "end", "cell": "f", "t": 127.0, "status": "COMPLETED"}]
    path.write_text("".join(json.dumps(e) + "\n" for e in lines) + '{"event": "end", "ce')  # a line cut by a kill
    st = read_state(path)
    assert (len(st.finished), st.running, st.failed, st.skipped, st.resumed) == (5, 1, 1, {"a"}, {"f"})
    # 5 cells left at the mean of b and c (90 s), on 2 workers
    assert st.walls == [60.0, 120.0] and st.eta_s() == 5 * 90.0 / 2
    assert st.line() == "sweep: 5/10 cells finished (1 already complete, 1 failed), 1 running, ETA 3.8 min " \
                        "(mean 1.5 min per trained cell)"


def test_two_sweeps_in_one_results_dir_keep_their_own_progress(tmp_path, capsys):
    """Sweeps started side by side into one results_dir (their lines interleave in one file):
    each one's state counts only its own cells, and the older one is not reset by the newer."""
    path = tmp_path / ".hydra" / PROGRESS
    path.parent.mkdir()
    lines = [{"event": "sweep", "total": 1, "parallel": 1, "t": -9.0},  # written before sweeps had ids
             {"event": "start", "cell": "o", "t": -9.0, "complete": True},
             {"event": "end", "cell": "o", "t": -9.0, "status": "COMPLETED"},
             {"event": "sweep", "sweep": "A", "total": 3, "parallel": 1, "t": 0.0},
             {"event": "start", "sweep": "A", "cell": "a0", "t": 0.0, "complete": False},
             {"event": "sweep", "sweep": "B", "total": 2, "parallel": 1, "t": 5.0},
             {"event": "start", "sweep": "B", "cell": "b0", "t": 5.0, "complete": False},
             {"event": "end", "sweep": "A", "cell": "a0", "t": 100.0, "status": "COMPLETED"},
             {"event": "start", "sweep": "A", "cell": "a1", "t": 100.0, "complete": False},
             {"event": "end", "sweep": "B", "cell": "b0", "t": 25.0, "status": "FAILED"}]
    path.write_text("".join(json.dumps(e) + "\n" for e in lines))
    a, b = read_state(path, "A"), read_state(path, "B")
    assert (a.total, len(a.finished), a.running, a.failed, a.walls) == (3, 1, 1, 0, [100.0])
    assert (b.total, len(b.finished), b.running, b.failed, b.walls) == (2, 1, 0, 1, [])
    assert sweep_ids(path) == [None, "A", "B"] and read_state(path).sweep_id == "B"  # the latest by default
    assert main([str(tmp_path), "--all"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 3 and [line.split(": ", 1)[1] for line in out] == \
        [read_state(path, None).line(), a.line(), b.line()]
    assert "sweep: 1/1 cells finished (1 already complete), 0 running" in out[0]  # the id-less sweep
    assert "sweep: 1/3 cells finished, 1 running, ETA 3.3 min" in out[1]


def test_a_job_without_its_sweep_id_counts_in_the_latest_sweep(tmp_path, monkeypatch, caplog):
    path = tmp_path / PROGRESS
    path.write_text(json.dumps({"event": "sweep", "sweep": "A", "t": 0.0}) + "\n"
                    + json.dumps({"event": "sweep", "sweep": "B", "t": 1.0}) + "\n")
    monkeypatch.delenv(SWEEP_ID_VAR, raising=False)
    with caplog.at_level("WARNING", logger="erci.sweep"):
        assert _job_sweep_id(path) == "B"
    assert f"{SWEEP_ID_VAR} is not set" in caplog.text
    monkeypatch.setenv(SWEEP_ID_VAR, "A")
    assert _job_sweep_id(path) == "A"
