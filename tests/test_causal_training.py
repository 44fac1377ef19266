"""ERCI and PERCI with the real causal module in the real training loop."""

from __future__ import annotations

import json
import signal

import pandas as pd
import pytest

from erci.run.layout import CAUSAL_RECORDS as RECORDS
from erci.run.layout import read_causal_records
from erci.train import train
from tests.conftest import ERCI_RUN_ARGS, ERCI_RUN_REL, REACHER, read_episodes, run_cli, signal_after_rows, smoke_cfg


# DDPG reaches the causal module through the same provider interface as TD3 (DDPG is TD3
# with three flags): its two cases are behind `slow`, the TD3 ones run by default.
@pytest.mark.parametrize("buffer", ["erci", "perci"])
@pytest.mark.parametrize("algo", [pytest.param("ddpg", marks=pytest.mark.slow), "td3"])
def test_real_module_refreshes_and_records(algo: str, buffer: str, tmp_path, request):
    if (algo, buffer) == ("td3", "erci"):  # the session's shared run is this variant
        run_dir = request.getfixturevalue("erci_run")
    else:
        run_dir = train(smoke_cfg(f"algo={algo}", f"buffer={buffer}", *REACHER, tmp=tmp_path))
    lines = (run_dir / RECORDS).read_text().splitlines()
    assert len(lines) == 2
    records = [json.loads(ln) for ln in lines]
    for i, rec in enumerate(records):
        assert rec["refresh"] == i and rec["n_transitions"] == 600
        assert {"ticc_s", "dtw_kmeans_s", "total_s"} <= set(rec["timings"])
        if rec["fallback"] is None:
            assert {"pag", "dag", "tscf_strength", "tscfs"} <= set(rec)
            assert len(rec["tscf_strength"]) == len(rec["tscfs"])
    assert any(r["fallback"] is None for r in records)
    df = pd.read_csv(run_dir / "episodes.csv")
    assert df["causal_refreshes"].iloc[-1] + df["failed_refreshes"].iloc[-1] == 2


def test_erci_kill_and_resume_equals_uninterrupted(tmp_path, erci_run):
    args = ERCI_RUN_ARGS  # the uninterrupted run is the session's shared one
    rel = ERCI_RUN_REL
    out = tmp_path / "killed"
    csv_path = out / rel / "episodes.csv"
    # past the first analysis (episode 12) and between checkpoints
    proc = signal_after_rows(args + [f"results_dir={out}"], csv_path, 17, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    resumed = run_cli(args + [f"results_dir={out}"], timeout=400)
    assert resumed.returncode == 0, resumed.stderr
    assert read_episodes(csv_path) == read_episodes(erci_run / "episodes.csv")
    assert (read_causal_records(out / rel / RECORDS, timings=False)
            == read_causal_records(erci_run / RECORDS, timings=False))


@pytest.mark.slow  # two Reacher runs, about 2 min; the sampler-level check is in test_causal_weights.py
def test_flat_control_is_erci_without_reweighting(tmp_path):
    """buffer=erci_flat runs ERCI's analyses but weights nothing: it trains exactly as an
    ERCI run whose temporary buffer never fills (no analysis at all)."""
    flat_dir = train(smoke_cfg("algo=td3", *REACHER, "buffer=erci_flat", tmp=tmp_path / "flat"))
    never_dir = train(smoke_cfg("algo=td3", *REACHER, "buffer=erci", "buffer.temp_capacity=100000",
                                tmp=tmp_path / "never"))
    assert flat_dir.parent.name == "td3-erci_flat" and never_dir.parent.name == "td3-erci"
    flat, never = (pd.read_csv(d / "episodes.csv") for d in (flat_dir, never_dir))
    records = read_causal_records(flat_dir / RECORDS)
    assert len(records) == 2 and flat["causal_refreshes"].iloc[-1] + flat["failed_refreshes"].iloc[-1] == 2
    assert not (never_dir / RECORDS).exists()
    analysed = [r for r in records if r["fallback"] is None]
    assert analysed and all(set(r["weight_strength"].values()) == {0.0} for r in analysed)
    training = ["episode", "env_steps", "return", "critic_loss", "actor_loss"]
    pd.testing.assert_frame_equal(flat[training], never[training])
