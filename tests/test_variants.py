"""All eight models (DDPG/TD3 x uniform/PER/ERCI/PERCI) run in the real training loop."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from erci.train import train
from tests.conftest import smoke_cfg
from tests.providers import StorageProvider

STATS = {"uniform": set(), "per": {"beta", "mean_priority"},
         "erci": {"mu", "causal_weight_entropy", "causal_ess", "causal_fraction", "causal_refreshes"},
         "perci": {"mu", "causal_ess", "causal_fraction", "beta", "mean_priority"}}


@pytest.mark.parametrize("buffer", ["uniform", "per", "erci", "perci"])
@pytest.mark.parametrize("algo", ["ddpg", "td3"])
def test_variant_runs_a_smoke_episode(algo: str, buffer: str, tmp_path):
    providers: list[StorageProvider] = []

    def factory(cfg, storage, run_dir):
        providers.append(StorageProvider(storage))
        return providers[-1]

    cfg = smoke_cfg(f"algo={algo}", f"buffer={buffer}", "env.max_episode_steps=100", tmp=tmp_path)
    run_dir = train(cfg, provider_factory=factory)
    df = pd.read_csv(run_dir / "episodes.csv")
    assert len(df) == 2 and np.isfinite(df["critic_loss"]).all()
    assert STATS[buffer] <= set(df.columns)
    if buffer in ("erci", "perci"):
        # 200 transitions with a temporary buffer of 64: three refreshes
        assert len(providers[0].calls) == 3
        assert df["causal_refreshes"].iloc[-1] == 3
        assert df["mu"].iloc[0] == pytest.approx(cfg.buffer.eta)
        assert 0 < df["causal_fraction"].iloc[-1] < 1
    else:
        assert not providers


def test_a_temporary_buffer_that_cannot_fill_is_warned_about_before_training(tmp_path, caplog):
    """buffer.temp_capacity above what the run can collect: erci.train says so, with the count."""
    cfg = smoke_cfg("buffer=erci", "env.max_episode_steps=100", "buffer.temp_capacity=5000", tmp=tmp_path)
    with caplog.at_level("WARNING", logger="erci.train"):
        train(cfg, provider_factory=lambda cfg, storage, run_dir: StorageProvider(storage))
    warned = [r.getMessage() for r in caplog.records if "can never fill" in r.getMessage()]
    assert warned == ["buffer.temp_capacity 5000 can never fill: the run collects at most 200 transitions "
                      "(2 episodes of at most 100 steps), so no causal analysis will run and the replay "
                      "stays uniform"]
