"""scripts/pre_refresh_control.py: the window before ERCI's first non-uniform weights."""

from __future__ import annotations

import importlib.util
import json

import pandas as pd
import pytest

from tests.conftest import ROOT

spec = importlib.util.spec_from_file_location("pre_refresh_control", ROOT / "scripts" / "pre_refresh_control.py")
prc = importlib.util.module_from_spec(spec)
spec.loader.exec_module(prc)


def _run(root, model: str, seed: int, returns: list[float], records: list[dict] | None = None,
         finished: bool = True) -> None:
    run = root / "paper" / "highway" / model / f"seed_{seed}"
    run.mkdir(parents=True)
    pd.DataFrame({"episode": range(len(returns)), "env_steps": range(1, len(returns) + 1),
                  "return": returns}).to_csv(run / "episodes.csv", index=False)
    if records is not None:
        (run / "causal_records.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    if finished:
        (run / "summary.json").write_text("{}")


def test_windows_start_at_the_first_non_zero_strengths(tmp_path):
    records = [{"refresh": 0, "episode_ids": [0, 1]},  # fell back: no strengths
               {"refresh": 1, "episode_ids": [1, 2], "weight_strength": {"0": 0.0, "1": 0.0}},  # uniform again
               {"refresh": 2, "episode_ids": [2, 4], "weight_strength": {"0": 0.0, "1": -0.7}}]
    _run(tmp_path, "td3-uniform", 0, [1, 1, 1, 1, 4, 4])
    _run(tmp_path, "td3-erci", 0, [2, 2, 2, 2, 2, 2], records)
    _run(tmp_path, "td3-erci_placebo", 0, [2, 2, 2, 2, 2, 2], records, finished=False)  # still running: left out
    _run(tmp_path, "td3-erci", 1, [2, 2, 2, 2, 2, 2], records)  # no uniform run of seed 1: left out
    _run(tmp_path, "td3-perci", 0, [2, 2, 2, 2, 2, 2], records)  # no uniform window: left out
    df = prc.windows(tmp_path)
    assert df[["model", "seed", "start", "pre", "pre_base", "post", "post_base"]].values.tolist() == \
        [["TD3-ERCI", 0, 4, 2.0, 1.0, 2.0, 4.0]]
    s = prc.summary(df).iloc[0]
    assert (s["before: change %"], s["before: seeds above"], s["after: change %"], s["after: seeds above"]) == \
        (100.0, "1/1", -50.0, "0/1")


def test_a_run_that_never_weights_is_left_out(tmp_path):
    _run(tmp_path, "ddpg-uniform", 0, [1, 1])
    _run(tmp_path, "ddpg-erci", 0, [2, 2], [{"refresh": 0, "episode_ids": [0, 1], "weight_strength": [0.0]}])
    assert prc.first_weighted_episode(tmp_path / "paper" / "highway" / "ddpg-erci" / "seed_0" /
                                      "causal_records.jsonl") is None
    with pytest.raises(SystemExit, match="no finished ERCI"):
        prc.windows(tmp_path)
