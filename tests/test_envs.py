"""Every environment of the study builds, has the documented spaces, and runs an episode
through the real training loop."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from erci.envs import env_spec, make_env
from erci.train import train
from tests.conftest import compose_cfg, smoke_cfg

# name -> (resolved id under the smoke profile, action dim)
EXPECTED = {
    "pendulum": ("Pendulum-v1", 1),
    "reacher": ("Reacher-v5", 2),
    "humanoid": ("Humanoid-v5", 17),
    "highway": ("highway-fast-v0", 2),
    "intersection": ("intersection-v2", 2),
    "racetrack": ("racetrack-v1", 1),
}


@pytest.mark.parametrize("name", list(EXPECTED))
def test_env_builds_with_flat_obs_and_unit_actions(name: str):
    cfg = compose_cfg(["profile=smoke", f"env={name}"])
    env = make_env(cfg.env)
    env_id, act_dim = EXPECTED[name]
    assert env.spec is not None and env.spec.id == env_id
    spec = env_spec(env, env_id)
    assert spec.act_dim == act_dim and spec.obs_dim > 0
    assert np.allclose(env.action_space.low, -1) and np.allclose(env.action_space.high, 1)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (spec.obs_dim,) and obs.dtype == np.float32
    env.close()


def test_highway_full_scale_id_is_highway_v0():
    cfg = compose_cfg(["profile=paper", "env=highway"])
    env = make_env(cfg.env)
    assert env.spec is not None and env.spec.id == "highway-v0"
    assert env.unwrapped.config["action"]["type"] == "ContinuousAction"
    env.close()


def test_deprecated_version_is_refused():
    cfg = compose_cfg(["profile=smoke", "env=intersection", "env.id=intersection-v1"])
    with pytest.raises(ValueError, match="out of date"):
        make_env(cfg.env)


@pytest.mark.parametrize("name", list(EXPECTED))
def test_one_episode_in_the_training_loop(name: str, tmp_path):
    # Long-lived tasks are capped so the test stays short; the loop is the real one.
    cfg = smoke_cfg(f"env={name}", "profile.episodes=1", "env.max_episode_steps=60", tmp=tmp_path)
    run_dir = train(cfg)
    with open(run_dir / "episodes.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1
    assert 1 <= int(rows[0]["length"]) <= 60
    assert np.isfinite(float(rows[0]["return"]))
