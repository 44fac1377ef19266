"""Give committed cells that recorded no provenance the provenance of a rerun that equals them.

For each finished rerun under RERUNS (``<env>/<algo>-<buffer>/seed_<n>``) beside a committed
cell under REFERENCE (same layout): the two are compared on episodes.csv (every column but
wall_time), summary.json (every key but wall_time) and causal_records.jsonl (every field but
wall_s and timings). Identical: with ``--write``, the rerun's provenance is appended to the
committed cell's config.yaml under a ``provenance_source`` note saying where it comes from
(the cell's own text is left as it was). A cell that differs is reported with the first
differing episode and left alone; a cell that already has provenance is skipped.

    .venv/bin/python scripts/adopt_rerun_provenance.py results/reference/raw/paper/reacher \\
        /work/sweeps/reacher_rerun/raw/paper/reacher --date 2026-12-21 [--write]
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import yaml

from erci.run.layout import CAUSAL_RECORDS, CONFIG, EPISODES, SUMMARY, is_finished, read_causal_records


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return [{k: v for k, v in r.items() if k != "wall_time"} for r in csv.DictReader(f)]


def _records(path: Path) -> list[dict] | None:
    return read_causal_records(path, timings=False) if path.exists() else None


def _summary(path: Path) -> dict:
    return {k: v for k, v in json.loads(path.read_text()).items() if k != "wall_time"}


def compare(ref: Path, new: Path) -> str | None:
    """None when the rerun equals the committed cell, else where they part."""
    a, b = _rows(ref / EPISODES), _rows(new / EPISODES)
    if a != b:
        first = next((i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y), min(len(a), len(b)))
        return f"episodes differ from episode {first} on ({len(a)} vs {len(b)} rows)"
    if _summary(ref / SUMMARY) != _summary(new / SUMMARY):
        return "summary.json differs"
    if _records(ref / CAUSAL_RECORDS) != _records(new / CAUSAL_RECORDS):
        return "causal records differ"
    return None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("reference", type=Path, help="committed cells of one environment")
    ap.add_argument("reruns", type=Path, help="the reruns, same layout")
    ap.add_argument("--date", required=True, help="the day the reruns ran, for the note")
    ap.add_argument("--write", action="store_true", help="append the provenance to identical cells")
    args = ap.parse_args()
    for new in sorted(args.reruns.glob("*/seed_*")):
        ref = args.reference / new.parent.name / new.name
        if not is_finished(new) or not ref.is_dir():
            continue
        text = (ref / CONFIG).read_text()
        if "provenance" in (yaml.safe_load(text) or {}):
            print(f"{ref}: has provenance, skipped")
            continue
        diff = compare(ref, new)
        print(f"{ref}: {'identical' if diff is None else diff}")
        if diff is None and args.write:
            prov = yaml.safe_load((new / CONFIG).read_text())["provenance"]
            commit = (prov['code']['commit'] or '?')[:7]
            note = (f"a rerun at commit {commit} on {args.date} ({prov['cpu']['model_name']}, "
                    f"model {prov['cpu']['model']}) whose episodes.csv, summary.json and causal records equal this "
                    "cell's in every field but wall times; this cell's own run recorded no provenance")
            extra = yaml.safe_dump({"provenance_source": note, "provenance": prov}, sort_keys=False)
            (ref / CONFIG).write_text(text.rstrip("\n") + "\n" + extra)


if __name__ == "__main__":
    main()
