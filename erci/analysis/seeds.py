"""Seeds where they decide (issue 41): the registered rows at their fixed seed counts.

The seed count of each row below was fixed before its cells ran (docs/results-paper.md,
"Which seed counts could decide a row") and is never raised because a result looks
close. Both arms of a row are counted on one CPU type, AMD EPYC (families 23 and 25
compute the same bits, docs/protocol.md), from the committed cells of
``results/reference/seeds`` (the AMD reruns of the Intel seeds 0-4 and the seeds beyond)
and ``results/reference/extra_seeds`` (Highway's AMD TD3 seeds 5-9). Each row's verdict
uses every committed seed of both arms and says whether the registered count is reached:

    python -m erci.analysis.seeds --reference results/reference --out results/tables/seeds

writes ``<out>/<env>/verdict/`` (``python -m erci.analysis.verdict`` over that row's
cells) and ``<out>/progress.csv`` / ``progress.md`` (per row: registered count, seeds per
arm, P(A > B), AS change and label, *interim* until the count is reached).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from erci.analysis.markdown import md_table
from erci.analysis.runs import recorded, recorded_cpu
from erci.run.layout import is_finished
from erci.run.memo import memoising

REFERENCE = Path("results/reference")
SOURCES = ("seeds", "extra_seeds")  # reference groups holding the rows' cells (raw/paper/<env>/<arm>)
CPU_VENDOR = "AMD"


@dataclass(frozen=True)
class Registered:
    """One row at its registered count: claim ``a`` vs ``b`` on ``env``, ``per_arm`` seeds each."""

    claim: str
    env: str
    a: str  # arm, <algo>-<buffer>
    b: str
    per_arm: int


# Fixed in docs/results-paper.md before the cells ran (commit b00fe11); never raised.
REGISTERED = (
    Registered("TD3-ERCI vs TD3", "highway", "td3-erci", "td3-uniform", 10),
    Registered("TD3-PERCI vs TD3-PER", "humanoid", "td3-perci", "td3-per", 20),
)


def cells(reference: Path, env: str, arm: str) -> dict[int, Path]:
    """Seed -> run directory of every finished AMD cell of ``arm`` on ``env`` in the
    reference groups; a seed held by two groups, or a cell of another CPU type, is an error
    naming it (the row would otherwise mix CPU types or count a seed twice)."""
    out: dict[int, Path] = {}
    for group in SOURCES:
        arm_dir = reference / group / "raw" / "paper" / env / arm
        for run in sorted(arm_dir.glob("seed_*")) if arm_dir.is_dir() else []:
            if not is_finished(run):
                print(f"warning: {run}: unfinished (no summary.json), left out", file=sys.stderr)
                continue
            seed = int(run.name.removeprefix("seed_"))
            if seed in out:
                raise ValueError(f"{env} {arm} seed {seed}: committed in both {out[seed]} and {run}")
            cpu = recorded_cpu(recorded(run)) or "not recorded"
            if not cpu.startswith(CPU_VENDOR + " "):
                raise ValueError(f"{run}: ran on {cpu}; a registered row counts {CPU_VENDOR} cells only")
            out[seed] = run
    return out


def progress_row(row: Registered, seeds_a: list[int], seeds_b: list[int], verdict: pd.DataFrame) -> dict:
    """The progress table's line for ``row``: its counts, status and, where both arms have
    runs, the verdict's numbers for its environment."""
    n = min(len(seeds_a), len(seeds_b))
    status = "complete" if n >= row.per_arm else f"interim ({n} of {row.per_arm})"
    out: dict = {"claim": row.claim, "env": row.env, "registered_per_arm": row.per_arm,
                 "seeds_A": len(seeds_a), "seeds_B": len(seeds_b), "status": status,
                 "seeds_A_list": " ".join(map(str, seeds_a)), "seeds_B_list": " ".join(map(str, seeds_b))}
    hit = verdict[(verdict["claim"] == row.claim) & (verdict["scope"] == row.env)] if len(verdict) else verdict
    if len(hit):
        r = hit.iloc[0]
        for key in ("poi", "poi_lo", "poi_hi", "change_pct", "change_lo", "change_hi", "paper_gain_pct",
                    "power_welch", "seeds_80", "outcome", "label"):
            out[key] = r.get(key)
    return out


def run_row(row: Registered, reference: Path, out: Path, verdict_args: list[str]) -> dict:
    """Build ``row``'s verdict over its committed cells into ``out/<env>/verdict``."""
    from erci.analysis import verdict as verdict_mod

    found = {arm: cells(reference, row.env, arm) for arm in (row.a, row.b)}
    verdict = pd.DataFrame()
    if all(found.values()):
        with tempfile.TemporaryDirectory(prefix="erci-seeds-") as tmp:
            for arm, runs in found.items():
                for seed, src in runs.items():
                    shutil.copytree(src, Path(tmp) / row.env / arm / f"seed_{seed}")
            dest = out / row.env / "verdict"
            verdict_mod.main(["--runs", tmp, "--out", str(dest), *verdict_args])
        verdict = pd.read_csv(dest / "verdict.csv")
    else:
        print(f"{row.claim} on {row.env}: no committed AMD cells of "
              f"{' and '.join(a for a, r in found.items() if not r)} yet", file=sys.stderr)
    return progress_row(row, sorted(found[row.a]), sorted(found[row.b]), verdict)


@memoising  # a run's files are read by several passes
def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.seeds", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference", type=Path, default=REFERENCE)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args(argv)
    if not args.reference.is_dir():
        raise SystemExit(f"error: --reference {args.reference}: no such directory")
    if args.out.exists():
        shutil.rmtree(args.out)
    extra = ["--no-figures"] if args.no_figures else []
    try:
        rows = [run_row(r, args.reference, args.out, extra) for r in REGISTERED]
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    table = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "progress.csv", index=False)
    (args.out / "progress.md").write_text(
        "# Seeds where they decide (issue 41)\n\nEach row at its registered seed count per arm, both arms on "
        f"{CPU_VENDOR} EPYC; *interim* until both arms reach it (erci/analysis/seeds.py).\n\n"
        + md_table(table) + "\n")
    print(f"seed rows written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
