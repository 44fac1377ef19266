"""`python -m erci.explain RUN_DIR` on real runs, and its errors."""

from __future__ import annotations

import contextlib
import io
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from erci.explain.report import (
    REFERENCE,
    REFERENCE_EXPLAIN,
    ExplainError,
    action_names,
    default_out,
    describe_actions,
    load_records,
    track_series,
    weight_shares,
    weight_strength,
    write_report,
)
from erci.explain.report import main as report_main
from erci.explain.tracks import track_tscfs
from erci.train import train
from tests.conftest import ROOT, smoke_cfg
from tests.providers import feed_episodes


def _explain(*args: str) -> subprocess.CompletedProcess:
    """``python -m erci.explain ARGS``, called in this process (no signal or lock is
    involved, and a fresh interpreter costs seconds of imports); test_not_a_run_directory
    runs the module itself."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = report_main(list(args))
    return subprocess.CompletedProcess(["erci.explain", *args], code, out.getvalue(), err.getvalue())


def test_report_for_an_erci_run(erci_run, tmp_path):
    proc = _explain(str(erci_run), "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    assert "causal analyses" in proc.stdout and "report:" in proc.stdout
    md = (tmp_path / "explain.md").read_text()
    assert "How to read this page" in md and "## Refresh 0:" in md and "## Refresh 1:" in md
    records, _ = load_records(erci_run)
    figs = ["strengths.png", "timings.png", "training.png"]  # a run: its return and mu curves too
    assert "## Training" in md and "numba's one-off compilation" in md
    for r in records:
        if r["fallback"] is None:  # every complete refresh draws its PAG beside its DAG
            figs.append(f"refresh_{r['refresh']}_graphs.png")
            assert f"](refresh_{r['refresh']}_graphs.png)" in md
        else:
            assert not (tmp_path / f"refresh_{r['refresh']}_graphs.png").exists()
    assert len(figs) > 2, "the fixture run should have a complete refresh"
    for fig in figs:
        data = (tmp_path / fig).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    # each TSCF row says what the agent does in it (Reacher's torques), for how long, how often
    rows = [line for line in md.splitlines() if line.startswith("| F")]
    assert rows and all("shoulder torque" in row and "elbow torque" in row and re.search(r"\| \d+ steps? \(", row)
                        for row in rows)  # "1 step" where a TSCF's segments last one step (seen on AMD)


def test_report_of_a_users_run_goes_beside_it(erci_run, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(erci_run, copy)
    proc = _explain(str(copy))
    assert proc.returncode == 0, proc.stderr
    assert f"report: {copy / 'explain' / 'explain.md'}" in proc.stdout
    assert "committed reference" not in proc.stdout
    assert "## Refresh 0:" in (copy / "explain" / "explain.md").read_text()


def _files(root):
    return sorted((p.relative_to(root), p.stat().st_mtime_ns) for p in root.rglob("*"))


def test_report_of_a_reference_run_leaves_the_reference_unchanged():
    # a committed ERCI cell: no training needed, and the reference tree must stay as it is
    run = REFERENCE / "raw" / "quick" / "reacher" / "td3-erci" / "seed_0"
    out = REFERENCE_EXPLAIN / "raw" / "quick" / "reacher" / "td3-erci" / "seed_0"
    before = _files(run)
    # what this test creates in the (git-ignored) results/explain goes again afterwards
    made = next((p for p in reversed([out, *out.parents]) if not p.exists()), None)
    try:
        proc = _explain(str(run.relative_to(ROOT)))
        assert proc.returncode == 0, proc.stderr
        assert _files(run) == before and not (run / "explain").exists()
        assert "report: results/explain/raw/quick/reacher/td3-erci/seed_0/explain.md" in proc.stdout
        assert "committed reference results/reference, which stays unchanged" in proc.stdout
        md = (out / "explain.md").read_text()
        assert "## Refresh 0:" in md and "TD3-ERCI on Reacher-v5" in md
        records, config = load_records(run)
        for r in records:
            if r["fallback"] is None:
                assert (out / f"refresh_{r['refresh']}_graphs.png").stat().st_size > 20_000
                # the table's z is the record's weight strength, as the weights use it
                for name, z in r["weight_strength"].items():
                    row = next(line for line in md.split(f"## Refresh {r['refresh']}:")[1].splitlines()
                               if line.startswith(f"| {name} |"))
                    assert f"| {z:+.2f} |".replace("-", "−") in row
    finally:
        if made is not None and made.is_relative_to(REFERENCE_EXPLAIN.parent):
            shutil.rmtree(made, ignore_errors=True)


def test_out_overrides_where_a_reference_runs_report_goes(tmp_path):
    run = REFERENCE / "raw" / "quick" / "reacher" / "td3-erci" / "seed_0"
    proc = _explain(str(run), "--out", str(tmp_path / "mine"))
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "mine" / "explain.md").exists() and "committed reference" not in proc.stdout


def test_default_out_maps_reference_runs_below_the_explain_root(tmp_path):
    ref, explain = tmp_path / "results" / "reference", tmp_path / "results" / "explain"
    run = ref / "raw" / "paper" / "highway" / "td3-erci" / "seed_3"
    run.mkdir(parents=True)
    assert default_out(run, ref, explain) == explain / "raw" / "paper" / "highway" / "td3-erci" / "seed_3"
    # a user's run beside the reference, and one whose name merely starts like it
    for mine in (tmp_path / "results" / "raw" / "x", tmp_path / "results" / "reference2" / "x"):
        mine.mkdir(parents=True)
        assert default_out(mine, ref, explain) == mine / "explain"


def test_uniform_run_has_no_causal_records(tmp_path):
    run = train(smoke_cfg("buffer=uniform", "env.max_episode_steps=50", tmp=tmp_path))
    proc = _explain(str(run))
    assert proc.returncode == 2
    assert "no causal records" in proc.stderr and "buffer=uniform" in proc.stderr


def test_not_a_run_directory(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "erci.explain", str(tmp_path)], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2 and "holds neither causal records" in proc.stderr


def test_a_directory_of_records_only_is_explained(tmp_path):
    """What an own training loop (CausalReplay(records_path=...)) or the SB3 buffer leaves:
    causal records and nothing else. The report has real titles, no placeholders."""
    from erci.api import CausalReplay

    replay = CausalReplay(3, 1, max_episodes=36, temp_capacity=120, capacity=400, seed=2,
                          records_path=tmp_path / "causal_records.jsonl")
    feed_episodes(replay, 36)
    proc = _explain(str(tmp_path), "--out", str(tmp_path / "report"))
    assert proc.returncode == 0, proc.stderr
    md = (tmp_path / "report" / "explain.md").read_text()
    assert "Causal records without a training run's config.yaml" in md and "## Refresh 2:" in md
    assert "?" not in md.split("\n", 3)[2]  # the opening line names what it knows, no "? with ? replay"
    assert (tmp_path / "report" / "timings.png").exists() and not (tmp_path / "report" / "training.png").exists()


def test_damaged_record_names_file_and_line(erci_run, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(erci_run, copy)
    path = copy / "causal_records.jsonl"
    lines = path.read_text().splitlines()
    lines[1] = lines[1][: len(lines[1]) // 2]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ExplainError, match=r"causal_records.jsonl:2: not a JSON record"):
        load_records(copy)
    proc = _explain(str(copy))
    assert proc.returncode == 2 and ":2: not a JSON record" in proc.stderr
    with pytest.raises(ExplainError):
        write_report(copy)


def test_unreadable_config_is_named_and_the_report_still_written(erci_run, tmp_path):
    # the config only labels the report (its buffer); the records are what it explains
    copy = tmp_path / "run"
    shutil.copytree(erci_run, copy)
    (copy / "config.yaml").write_text("config: {buffer: [unclosed\n")
    proc = _explain(str(copy), "--out", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert f"{copy / 'config.yaml'}: unreadable" in proc.stderr
    assert "## Refresh 0:" in (tmp_path / "out" / "explain.md").read_text()


def _rec(refresh: int, cents: dict[str, np.ndarray]) -> dict:
    return {"refresh": refresh, "fallback": None,
            "tscfs": [{"name": n, "centroid": c.tolist()} for n, c in cents.items()]}


def test_tscfs_are_tracked_across_refreshes_by_centroid():
    t = np.linspace(0, 1, 20)[:, None]
    rise, fall = np.hstack([t, 0 * t]), np.hstack([1 - t, 0 * t])
    jump = np.hstack([0 * t, 5 + t])
    # refresh 1 renumbers the same two factors (and at another length); refresh 2 adds a new one
    records = [_rec(0, {"F1": rise, "F2": fall}),
               _rec(1, {"F1": fall[::2] + 0.01, "F2": rise[::2]}),
               {"refresh": 2, "fallback": "too few episodes", "tscfs": []},
               _rec(3, {"F1": rise, "F2": jump, "F3": fall})]
    tracks = track_tscfs(records)
    assert tracks[0] == {"F1": 0, "F2": 1}
    assert tracks[1] == {"F1": 1, "F2": 0}
    assert tracks[2] == {}
    assert tracks[3] == {"F1": 0, "F2": 2, "F3": 1}


def _tscf(name: str, centroid: np.ndarray, n_segments: int = 4, length: float = 10.0) -> dict:
    return {"name": name, "n_segments": n_segments, "mean_length": length, "presence_rate": 0.5,
            "mean_first_position": 0.1, "centroid": centroid.tolist()}


def test_weights_and_the_strength_plot_use_z_not_tau():
    # a placebo-like record: tau favours F1, the weight strengths (what the sampler uses) F2
    flat = np.zeros((6, 2))
    rec = {"refresh": 0, "fallback": None, "tscfs": [_tscf("F1", flat), _tscf("F2", flat + 1.0)],
           "tscf_strength": {"F1": 10.0, "F2": 0.0}, "outcome_sd": 5.0,
           "weight_strength": {"F1": 0.0, "F2": -2.0}}
    shares = weight_shares(rec, temperature=1.0, signed=False)
    assert shares["F2"] == pytest.approx(np.exp(2) / (1 + np.exp(2)))  # |z| = 2 against 0
    assert weight_shares(rec, temperature=1.0, signed=True)["F2"] == pytest.approx(np.exp(-2) / (1 + np.exp(-2)))
    series = track_series([rec], {}, 1.0, False)
    assert sorted(float(tr["z"][0]) for tr in series) == [-2.0, 0.0]
    # a record from before weight_strength was kept: z = tau / sd(R)
    old = {k: v for k, v in rec.items() if k != "weight_strength"}
    assert weight_strength(old) == {"F1": 2.0, "F2": 0.0}


def test_a_tscf_is_described_by_its_centroid_in_the_runs_action_names():
    reacher = {"env": {"id": "Reacher-v5"}}
    rising = np.stack([np.full(9, 1.3), np.linspace(-1.0, 1.0, 9)], axis=1)
    text = describe_actions(_tscf("F1", rising), action_names(reacher, 2))
    assert text.startswith("shoulder torque high (+1.3 sd)") and "elbow torque near the mean (+0.0 sd, rising)" in text
    highway = {"env": {"id": "highway-v0", "highway_config": {"action": {
        "type": "ContinuousAction", "longitudinal": True, "lateral": True}}}}
    assert [n for n, _ in action_names(highway, 2)] == ["acceleration", "steering"]
    racetrack = {"env": {"highway_config": {"action": {"type": "ContinuousAction", "longitudinal": False}}}}
    assert [n for n, _ in action_names(racetrack, 1)] == ["steering"]
    # an unknown environment, or a count that does not fit, is numbered
    assert [n for n, _ in action_names(reacher, 3)] == ["action 1", "action 2", "action 3"]
    low = np.full((5, 17), 0.1)
    low[:, 6] = -2.0
    many = describe_actions(_tscf("F2", low), action_names({"env": {"id": "Humanoid-v5"}}, 17), most=2)
    assert many.startswith("right_knee torque low (−2.0 sd)") and "15 other dimensions nearer the mean" in many
