"""ERCI before and after its first causal weights: a null control built into every run.

Until its first refresh that yields a non-zero strength, an ERCI (or placebo) run samples
its replay uniformly: all causal weights are equal, so p_i = (1 - mu)/N + mu/N = 1/N (the
share mu of a batch drawn from the weights is drawn stratified, one per slice of the sum
tree: the same 1/N per draw, a batch spread more evenly). Any difference from the uniform
baseline over those episodes is chance (the runs' random streams differ) or that
stratification, not the causal module. This script compares each ERCI / placebo run with
the same seed's uniform run over the episodes before that refresh and over those after it,
so the chance-level gap on one side can be set beside the gap the weights could cause.
PERCI has no such window (before its first refresh it still mixes uniform draws into PER)
and is left out.

    .venv/bin/python scripts/pre_refresh_control.py results/reference/raw/paper/humanoid
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from erci.analysis.runs import find_runs, load_episodes, model_name, parse_run_dir  # noqa: E402

VARIANTS = ("erci", "erci_placebo")


def first_weighted_episode(records_path: Path) -> int | None:
    """The episode during which the run's causal weights first became non-uniform (the
    last episode of the first analysis whose strengths are not all zero); None if never."""
    if not records_path.exists():
        return None
    for n, line in enumerate(records_path.read_text().splitlines(), 1):
        try:
            record = json.loads(line)
        except json.JSONDecodeError as exc:
            raise SystemExit(f"error: {records_path}:{n}: not a JSON record ({exc})") from exc
        z = record.get("weight_strength")
        values = z.values() if isinstance(z, dict) else (z or [])
        if any(abs(float(v)) > 0 for v in values):
            return int(record["episode_ids"][1])
    return None


def windows(root: Path) -> pd.DataFrame:
    """One row per ERCI / placebo run with a seed-matched uniform run: the episode its
    weights began, and both runs' mean return before and from that episode."""
    runs = {}
    for run in find_runs(root):
        ids = parse_run_dir(run)
        runs[(ids["env"], ids["algo"], ids["buffer"], ids["seed"])] = run
    rows = []
    for (env, algo, buffer, seed), run in sorted(runs.items()):
        base = runs.get((env, algo, "uniform", seed))
        if buffer not in VARIANTS or base is None or not (run / "summary.json").exists():
            continue
        start = first_weighted_episode(run / "causal_records.jsonl")
        if start is None:
            continue
        ours = load_episodes(run).set_index("episode")["return"]
        theirs = load_episodes(base).set_index("episode")["return"]
        rows.append({"env": env, "model": model_name(str(algo), str(buffer)), "seed": seed, "start": start,
                     "pre": ours.loc[:start - 1].mean(), "pre_base": theirs.loc[:start - 1].mean(),
                     "post": ours.loc[start:].mean(), "post_base": theirs.loc[start:].mean()})
    if not rows:
        raise SystemExit(f"error: no finished ERCI / placebo run with a uniform run of its seed under {root}")
    return pd.DataFrame(rows)


def summary(df: pd.DataFrame) -> pd.DataFrame:
    """Per environment and model: the relative change of the mean return over seeds, in
    percent of the uniform runs' mean over the same episodes, before and after."""
    def change(a: pd.Series, b: pd.Series) -> float:
        return 100.0 * (a.mean() - b.mean()) / abs(b.mean())

    out = []
    for (env, model), g in df.groupby(["env", "model"], sort=True):
        out.append({"env": env, "model": model, "seeds": len(g),
                    "first weighted episode": f"{g.start.min()}-{g.start.max()}",
                    "before: change %": round(change(g.pre, g.pre_base), 1),
                    "before: seeds above": f"{int((g.pre > g.pre_base).sum())}/{len(g)}",
                    "after: change %": round(change(g.post, g.post_base), 1),
                    "after: seeds above": f"{int((g.post > g.post_base).sum())}/{len(g)}"})
    return pd.DataFrame(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", type=Path, help="a tree of runs, e.g. results/reference/raw/paper")
    ap.add_argument("--per-seed", action="store_true", help="also print every run's windows")
    args = ap.parse_args()
    df = windows(args.runs)
    if args.per_seed:
        print(df.round(1).to_string(index=False), end="\n\n")
    print(summary(df).to_string(index=False))
    print("\nbefore: episodes before the run's first non-uniform causal weights, where ERCI samples "
          "uniformly (chance only); after: from that episode on. Change: of the mean return over seeds, "
          "against the same seed's uniform run over the same episodes.")


if __name__ == "__main__":
    main()
