"""DDPG and TD3 learn Pendulum-v1 with the default hyper-parameters.

Threshold (issue 2): mean return of the last 10 episodes >= -400 within 15,000 steps
(75 Pendulum episodes of 200 steps). A random policy scores about -1200 to -1500.
Both are behind `slow` (`make test-slow`; about 2 minutes each on 2 cores): the default
suite stays under 10 minutes (issue 28), and every other test checks behaviour, not learning.
"""

from __future__ import annotations

import pandas as pd
import pytest

from erci.train import train
from tests.conftest import compose_cfg


def _learn(algo: str, tmp_path) -> pd.DataFrame:
    cfg = compose_cfg([f"algo={algo}", "env=pendulum", "profile=smoke", "profile.episodes=75",
                       "profile.checkpoint_every=25", "env.learning_starts=1000",
                       "logging.progress_bar=false", f"results_dir={tmp_path}"])
    run_dir = train(cfg)
    return pd.read_csv(run_dir / "episodes.csv")


def _check(df: pd.DataFrame) -> None:
    assert df["env_steps"].iloc[-1] <= 15_000
    assert df["return"].iloc[:5].mean() < -800, "should start from a poor random policy"
    assert df["return"].tail(10).mean() >= -400


@pytest.mark.slow
def test_td3_learns_pendulum(tmp_path):
    _check(_learn("td3", tmp_path))


@pytest.mark.slow
def test_ddpg_learns_pendulum(tmp_path):
    _check(_learn("ddpg", tmp_path))
