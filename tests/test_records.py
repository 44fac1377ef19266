"""Causal records of every kind against their schema (erci.causal.records)."""

from __future__ import annotations

import json
from pathlib import Path

from erci.api import CausalReplay
from erci.causal.records import SCHEMA, check_record, kind_of
from erci.config import CausalConfig
from tests.providers import feed_episodes

ROOT = Path(__file__).resolve().parents[1]


def _run(tmp_path: Path, episodes: int, causal: CausalConfig | None = None) -> list[dict]:
    tmp_path.mkdir(parents=True)
    path = tmp_path / "causal_records.jsonl"
    replay = CausalReplay(3, 1, max_episodes=episodes, temp_capacity=10 * episodes // 3, capacity=400, seed=2,
                          records_path=path, causal=causal)
    feed_episodes(replay, episodes)
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_records_of_every_kind_match_the_schema(tmp_path):
    ok = _run(tmp_path / "ok", 36)  # three analyses of 12 episodes: complete
    early = _run(tmp_path / "early", 36, CausalConfig(min_episodes=20))  # too few episodes: before the TSCFs
    late = _run(tmp_path / "late", 36, CausalConfig(min_presence=0.49))  # TSCFs, then no informative one
    kinds = {kind_of(r) for r in ok + early + late}
    assert kinds == {"ok", "fallback", "tscfs"}, kinds
    for r in ok + early + late:
        assert check_record(r) == [], (kind_of(r), check_record(r))
    # the dose of the weights is in every complete record a training run or CausalReplay writes
    assert all("redirected_share_after_refresh" in r for r in ok if kind_of(r) == "ok")


def test_every_committed_record_matches_the_schema():
    seen = set()
    for path in sorted((ROOT / "results" / "reference").rglob("causal_records.jsonl")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            rec = json.loads(line)
            seen.add(kind_of(rec))
            assert check_record(rec) == [], f"{path}:{n}: {check_record(rec)}"
    assert {"ok", "fallback", "tscfs"} <= seen


def test_the_schema_catches_a_missing_key_a_stray_key_and_a_wrong_type():
    good = {k: None for k in SCHEMA}
    assert any("lacks 'fallback'" in p for p in check_record({"refresh": 0}))
    assert "key 'extra' is not in the schema" in check_record({**{"refresh": 0}, "extra": 1})
    assert any("'refresh' is a str" in p for p in check_record({**good, "refresh": "0"}))
