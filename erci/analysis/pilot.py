"""The Racetrack pilot (issue 41; docs/protocol.md, "The Racetrack pilot"): its verdict,
its entries for Tables 2-3, how often its episodes hit the cap, and what a cell costs.

The pilot's cells are apart from the paper grid's (``results/reference/racetrack_pilot``),
at the paper protocol with a stated reading, ``env.max_episode_steps=300`` (the episode
length of highway-env <= 1.5). This builds, from those cells:

- ``<out>/verdict/``: ``python -m erci.analysis.verdict`` over them (verdict.csv: the
  pilot's claims on Racetrack with the paper's gain and power; improvements.csv: the
  relative AS/BS/SAS/ACS changes with their seed intervals, the pilot's Tables 2-3 entries);
- ``<out>/cells.csv``: per cell its AS, episodes, steps, the cap and the share of episodes
  whose length reached it, wall time, ms per step and CPU;
- ``<out>/summary.md``: per arm the cap share and the cost per cell, and what the capped grid
  (8 models x 5 seeds) would cost at that rate, so a cluster job can be sized.

    python -m erci.analysis.pilot --runs results/reference/racetrack_pilot/raw/paper \\
        --out results/tables/racetrack_pilot
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from erci.analysis.markdown import md_table
from erci.analysis.runs import load_episodes, recorded, recorded_config, recorded_cpu
from erci.run.layout import find_runs, is_finished, parse_run_dir

GRID_CELLS = 40  # the capped grid of docs/protocol.md: 8 models x 5 seeds (no placebo arms)
PILOT_NOTE = "Racetrack pilot, episodes capped at {cap} steps (a stated reading: highway-env <= 1.5)"


def cells_table(runs: Path) -> pd.DataFrame:
    """One row per run under ``runs``: identifiers, AS, episodes, env steps, its episode cap
    and the share of episodes whose length reached it, wall time, ms per step, CPU."""
    rows = []
    for run_dir in find_runs(runs):
        ids = parse_run_dir(run_dir)
        df = load_episodes(run_dir)
        if df.empty:
            continue
        saved = recorded(run_dir)
        cfg = recorded_config(run_dir, saved)
        cap = (cfg.get("env") or {}).get("max_episode_steps")
        hits = int((df["length"] >= int(cap)).sum()) if cap else 0
        wall = float(df["wall_time"].iloc[-1])
        steps = int(df["env_steps"].iloc[-1])
        rows.append({"env": ids["env"], "arm": f"{ids['algo']}-{ids['buffer']}", "seed": int(ids["seed"]),
                     "finished": is_finished(run_dir), "AS": float(df["return"].mean()), "episodes": len(df),
                     "env_steps": steps, "cap": int(cap) if cap else np.nan, "cap_hits": hits,
                     "cap_share": hits / len(df), "wall_h": wall / 3600, "ms_per_step": 1000 * wall / max(steps, 1),
                     "cpu": recorded_cpu(saved) or "not recorded"})
    return pd.DataFrame(rows)


def summary_text(cells: pd.DataFrame, verdict: pd.DataFrame | None) -> str:
    """summary.md: the verdict's label per claim, then per arm the cap share and cost per
    cell, and the capped grid's projected cost."""
    done = cells[cells["finished"]]
    caps = sorted({int(c) for c in done["cap"].dropna()})
    title = PILOT_NOTE.format(cap=", ".join(map(str, caps)) or "no cap")
    lines = [f"# {title}", ""]
    if verdict is not None and len(verdict):
        for _, r in verdict[verdict["scope"] != "all"].iterrows():
            lines.append(f"- {r['claim']} ({r['seeds_A']} / {r['seeds_B']} seeds): P(A > B) = {r['poi']:.2f} "
                         f"[{r['poi_lo']:.2f}, {r['poi_hi']:.2f}], {r['outcome']}; label: {r.get('label', '—')}.")
        lines.append("")
    per_arm = (done.groupby("arm", as_index=False)
               .agg(cells=("seed", "size"), AS=("AS", "mean"), cap_share=("cap_share", "mean"),
                    max_cap_share=("cap_share", "max"), median_wall_h=("wall_h", "median"),
                    max_wall_h=("wall_h", "max"), median_ms_per_step=("ms_per_step", "median"),
                    median_steps=("env_steps", "median")))
    lines += ["Per arm (finished cells): the mean share of episodes whose length reached the cap, and the "
              "cost of a cell (one process, one torch thread: wall hours are core-hours).", "",
              md_table(per_arm), ""]
    if len(done):
        med, top = float(done["wall_h"].median()), float(done["wall_h"].max())
        timeout = max(int(np.ceil(top * 60 * 1.5)), 1)
        cpus = ", ".join(sorted(set(done["cpu"])))
        lines.append(f"The capped grid ({GRID_CELLS} cells: 8 models x 5 seeds) at this rate: about "
                     f"{GRID_CELLS * med:.0f} core-hours (median cell {med:.2f} h; the slowest {top:.2f} h, so a "
                     f"SLURM job's `timeout_min` of {timeout} covers a cell with half again "
                     f"to spare). Measured on {cpus}, wall times as run (with whatever shared the machine: "
                     "scripts/dose_study.py runs two streams side by side). The cluster command: "
                     "docs/protocol.md.")
    unfinished = cells[~cells["finished"]]
    if len(unfinished):
        lines += ["", "Unfinished (left out): " + ", ".join(f"{r.arm} seed {r.seed}" for r in unfinished.itertuples())]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.pilot", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, required=True, help="the pilot's run root (one profile), e.g. "
                    "results/reference/racetrack_pilot/raw/paper")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args(argv)
    if not args.runs.is_dir():
        raise SystemExit(f"error: --runs {args.runs}: no such directory (the pilot's cells: "
                         "python scripts/dose_study.py --stream racetrack)")
    cells = cells_table(args.runs)
    if cells.empty or not cells["finished"].any():
        raise SystemExit(f"error: {args.runs}: no finished pilot cell under it")
    if set(cells["env"]) != {"racetrack"}:
        raise SystemExit(f"error: {args.runs}: the pilot is Racetrack's; found {sorted(set(cells['env']))}")
    if cells["cap"].isna().any():
        bad = cells[cells["cap"].isna()].iloc[0]
        raise SystemExit(f"error: {bad['arm']} seed {bad['seed']}: no env.max_episode_steps recorded; the pilot's "
                         "cells are capped (a cell of the uncapped grid does not belong here)")
    from erci.analysis import verdict as verdict_mod

    args.out.mkdir(parents=True, exist_ok=True)
    verdict_mod.main(["--runs", str(args.runs), "--out", str(args.out / "verdict"),
                      *(["--no-figures"] if args.no_figures else [])])
    verdict = pd.read_csv(args.out / "verdict" / "verdict.csv")
    cells.to_csv(args.out / "cells.csv", index=False)
    (args.out / "summary.md").write_text(summary_text(cells, verdict))
    print(f"pilot tables written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
