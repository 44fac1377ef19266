"""`make demo` trains the ERCI run it promises: its refreshes hold enough episodes to analyse."""

from __future__ import annotations

import shlex

import gymnasium as gym

from tests.conftest import ROOT, compose_cfg


def demo_overrides() -> list[str]:
    """The overrides of the Makefile's `demo` training command (without results_dir, which
    only says where the run goes)."""
    lines = (ROOT / "Makefile").read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("demo: $(STAMP)"))
    cmd = next(line for line in lines[start + 1:] if "-m erci.train" in line)
    args = shlex.split(cmd.split("-m erci.train", 1)[1])
    return [a for a in args if not a.startswith("results_dir=")]


def test_demo_is_an_erci_run_whose_refreshes_are_real_analyses():
    overrides = demo_overrides()
    cfg = compose_cfg(overrides)
    assert cfg.buffer.name == "erci" and cfg.profile.name == "demo"
    assert cfg.torch_threads == 1
    steps = cfg.env.max_episode_steps or gym.spec(cfg.env.id).max_episode_steps
    # a refresh analyses the temporary buffer's transitions; with fewer episodes in it than
    # causal.min_episodes every refresh falls back and the demo would reweight nothing
    assert cfg.buffer.temp_capacity // steps >= cfg.causal.min_episodes
    # and the run is long enough for several refreshes after learning starts
    total = cfg.profile.episodes * steps
    assert total // cfg.buffer.temp_capacity >= 3
