"""The committed Table 1 grid composes for every cell; launchers run real multiruns."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys

import pytest
import yaml

from erci.config import n_episodes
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
    seeds = g["seed"] if profile == "quick" else ["0", "4"]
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
    # running the sweep again skips the finished cells
    again = _multirun(launcher, tmp_path)
    assert again.returncode == 0
