"""env.async_step: the environment steps in a worker while the learner updates, and the
run is the same run as the sequential one."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch

from erci.config import BufferConfig
from erci.replay import ReplayBuffer, make_sampler
from erci.replay.storage import TransitionStorage
from erci.train import train
from tests.conftest import ROOT, read_episodes, run_cli, smoke_cfg
from tests.providers import StorageProvider


def _run(tmp_path, name: str, *overrides: str):
    providers: list[StorageProvider] = []

    def factory(cfg, storage, run_dir):
        providers.append(StorageProvider(storage))
        return providers[-1]

    cfg = smoke_cfg(*overrides, tmp=tmp_path / name)
    run_dir = train(cfg, provider_factory=factory)
    model = torch.load(run_dir / "final_model.pt", weights_only=True)
    return read_episodes(run_dir / "episodes.csv"), model, providers


@pytest.mark.parametrize(("env", "buffer"), [("pendulum", "uniform"), ("pendulum", "per"),
                                             ("pendulum", "perci"), ("highway", "uniform")])
def test_async_step_run_equals_sequential_run(tmp_path, env: str, buffer: str):
    # small capacity: the ring wraps, so announced slots overwrite old ones
    common = (f"env={env}", f"buffer={buffer}", "algo=td3", "buffer.capacity=150", "algo.batch_size=64",
              "env.max_episode_steps=100", "profile.episodes=3")
    rows_seq, model_seq, prov_seq = _run(tmp_path, "seq", *common)
    rows_async, model_async, prov_async = _run(tmp_path, "async", *common, "env.async_step=true")
    assert rows_async == rows_seq and len(rows_seq) == 3
    for net in ("actor", "critics"):
        for k, v in model_seq[net].items():
            assert torch.equal(v, model_async[net][k]), (net, k)
    # PERCI's refreshes (which read the storage) saw the same transitions at the same time
    assert [c.tolist() for p in prov_async for c in p.calls] == [c.tolist() for p in prov_seq for c in p.calls]


def test_announced_slot_cannot_be_batched_before_its_data():
    storage = TransitionStorage(8, 2, 1)
    buffer = ReplayBuffer(storage, make_sampler(BufferConfig("uniform", 8)), torch.device("cpu"))
    for t in range(3):
        buffer.add(np.full(2, t, np.float32), np.zeros(1, np.float32), 0.0, np.full(2, t + 1, np.float32), False, 0, t)
    slot = buffer.begin_add()
    assert slot == 3 and buffer._size() == 4
    with pytest.raises(RuntimeError, match="before its data was stored"):
        buffer.batch(np.array([0, 3]), np.ones(2))
    assert buffer.batch(np.array([1, 2]), np.ones(2)).next_obs[1].tolist() == [3.0, 3.0]
    buffer.finish_add(np.full(2, 3, np.float32), np.zeros(1, np.float32), 1.0, np.full(2, 4, np.float32), False, 0, 3)
    assert buffer.batch(np.array([3]), np.ones(1)).rewards.tolist() == [1.0]
    # a causal sampler whose temporary buffer is one short of full needs the data at once
    causal = make_sampler(BufferConfig("erci", 8, temp_capacity=5), lambda idx: np.zeros(len(idx)))
    buffer = ReplayBuffer(TransitionStorage(8, 2, 1), causal, torch.device("cpu"))
    for t in range(4):
        buffer.add(np.zeros(2, np.float32), np.zeros(1, np.float32), 0.0, np.zeros(2, np.float32), False, 0, t)
    assert buffer.begin_add() is None


def test_sigterm_to_the_process_group_checkpoints_and_resumes(tmp_path):
    """A scheduler signals every process of the job: the worker must not die first."""
    args = ["profile=smoke", "env=pendulum", "algo=td3", "profile.episodes=8", "env.max_episode_steps=40",
            "env.learning_starts=40", "logging.progress_bar=false", "profile.checkpoint_every=100",
            # one thread in both runs: with torch_threads=0 async_step leaves a core to its
            # worker, and the thread count changes the float results (docs/reproducibility.md)
            "torch_threads=1", "env.async_step=true"]
    out = tmp_path / "term"
    csv_path = out / "smoke/pendulum/td3-uniform/seed_0/episodes.csv"
    proc = subprocess.Popen([sys.executable, "-m", "erci.train", *args, f"results_dir={out}"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if csv_path.exists() and len(read_episodes(csv_path)) >= 3:
            os.killpg(proc.pid, signal.SIGTERM)
            break
        time.sleep(0.02)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "checkpoint saved" in err and len(read_episodes(csv_path)) < 8
    resumed = run_cli([*args, f"results_dir={out}"], timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    reference = train(smoke_cfg(*args[1:-1], tmp=tmp_path / "ref"))
    assert read_episodes(csv_path) == read_episodes(reference / "episodes.csv")
