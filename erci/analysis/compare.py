"""How a new grid of runs compares with the committed reference.

    python -m erci.analysis.compare --runs results/raw/quick --reference results/reference/raw/quick

Three answers (docs/reproducibility.md says what to expect where):

- per cell (env, model, seed): *identical* (every ``episodes.csv`` column but ``wall_time``
  equal, as text, i.e. bit for bit), *float-different* (the first differing episode and
  column, with both values), *unfinished* (no ``summary.json`` yet; its rows so far are
  compared) or *missing* (no ``episodes.csv`` for a reference cell);
- per Table 2/3 entry: the new value, the reference's, the reference's seed spread (its
  bootstrap range over seeds, :func:`erci.analysis.tables.seed_spread`) and whether the new
  value falls inside it, beside the noise floor of :mod:`erci.analysis.noise`;
- one line: whether this machine's build (CPU type, the code paths its libraries take,
  library versions, thread count: :func:`erci.run.signature.build_signature`) matches the one
  recorded in the reference's ``config.yaml`` files. Bit-for-bit agreement is expected only
  where it does.
"""

from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from erci.analysis.metrics import METRICS
from erci.analysis.noise import noise_table
from erci.analysis.runs import no_runs_error, recorded, run_metrics
from erci.analysis.tables import PAIRS_T2, PAIRS_T3, relative_changes, seed_spread, table1_from_runs
from erci.run.layout import CONFIG, EPISODES, find_runs, is_finished, parse_run_dir
from erci.run.signature import build_signature, signature_diff

IGNORED_COLUMNS = ("wall_time",)
CellKey = tuple[str, str, str, int]  # env, algo, buffer, seed


@dataclass
class CellResult:
    """One cell's comparison; ``episode``/``column``/values name the first difference."""

    env: str
    model: str
    seed: int
    status: str
    episode: int | None = None
    column: str | None = None
    new: str | None = None
    reference: str | None = None
    note: str = ""

    def describe(self) -> str:
        head = f"{self.env} {self.model} seed {self.seed}: {self.status}"
        if self.column is not None:
            head += f" from episode {self.episode}, column {self.column} ({self.new} vs {self.reference})"
        return head + (f" ({self.note})" if self.note else "")


def _read(path: Path) -> tuple[list[str], list[list[str]]]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return [], []
    header = rows[0]
    keep = [i for i, c in enumerate(header) if c not in IGNORED_COLUMNS]
    return [header[i] for i in keep], [[r[i] if i < len(r) else "" for i in keep] for r in rows[1:]]


def compare_episodes(new_csv: Path, ref_csv: Path) -> dict[str, Any]:
    """Compare two ``episodes.csv`` files cell by cell as text (a float equal to the last
    bit prints the same): ``{"equal": bool, "episode", "column", "new", "reference",
    "rows_new", "rows_reference"}`` with the first difference over the common rows."""
    head_n, rows_n = _read(new_csv)
    head_r, rows_r = _read(ref_csv)
    out: dict[str, Any] = {"equal": False, "episode": None, "column": None, "new": None, "reference": None,
                           "rows_new": len(rows_n), "rows_reference": len(rows_r)}
    if head_n != head_r:
        out.update(column="(header)", new=",".join(head_n), reference=",".join(head_r))
        return out
    ep_col = head_n.index("episode") if "episode" in head_n else None
    for i, (a, b) in enumerate(zip(rows_n, rows_r, strict=False)):
        if a != b:
            j = next(k for k, (x, y) in enumerate(zip(a, b, strict=True)) if x != y)
            episode = int(a[ep_col]) if ep_col is not None and a[ep_col].isdigit() else i
            out.update(episode=episode, column=head_n[j], new=a[j], reference=b[j])
            return out
    out["equal"] = len(rows_n) == len(rows_r)
    return out


def _cells(root: Path) -> dict[CellKey, Path]:
    cells = {}
    for run_dir in find_runs(root):
        try:
            ids = parse_run_dir(run_dir)
        except ValueError:
            continue
        cells[(str(ids["env"]), str(ids["algo"]), str(ids["buffer"]), int(ids["seed"]))] = run_dir  # type: ignore[call-overload]
    return cells


def compare_cells(new_root: Path, ref_root: Path) -> list[CellResult]:
    """Every reference cell (and every new cell the reference lacks), compared."""
    new, ref = _cells(new_root), _cells(ref_root)
    results = []
    for key in sorted(set(new) | set(ref)):
        env, algo, buffer, seed = key
        model = f"{algo}-{buffer}"
        if key not in ref:
            results.append(CellResult(env, model, seed, "not in reference"))
            continue
        if key not in new:
            results.append(CellResult(env, model, seed, "missing"))
            continue
        d = compare_episodes(new[key] / EPISODES, ref[key] / EPISODES)
        finished = is_finished(new[key])
        if d["column"] is not None:
            status = "float-different"
        elif d["equal"] and finished:
            status = "identical"
        else:
            status = "unfinished" if not finished else "float-different"
        note = ""
        if d["rows_new"] != d["rows_reference"]:
            note = f"{d['rows_new']} of {d['rows_reference']} episodes"
            if d["column"] is None:
                note += ", equal so far"
        results.append(CellResult(env, model, seed, status, d["episode"], d["column"], d["new"],
                                  d["reference"], note))
    return results


def _table_values(per_run: pd.DataFrame) -> pd.DataFrame:
    seeds = sorted(int(s) for s in per_run["seed"].unique())
    t1, _ = table1_from_runs(per_run, seeds, None)
    return pd.concat([relative_changes(t1, PAIRS_T2), relative_changes(t1, PAIRS_T3)], ignore_index=True)


def compare_tables(new_per_run: pd.DataFrame, ref_per_run: pd.DataFrame) -> pd.DataFrame:
    """Per Table 2/3 entry (model, metric): new and reference values (percent), the
    reference's bootstrap seed range [lo, hi], whether the new value lies inside it, and
    the reference's seed-half noise floor."""
    new_v, ref_v = _table_values(new_per_run), _table_values(ref_per_run)
    spread = pd.concat([seed_spread(ref_per_run, PAIRS_T2), seed_spread(ref_per_run, PAIRS_T3)],
                       ignore_index=True)
    floor = noise_table(ref_per_run).set_index(["model", "metric"])["floor"]
    rows = []
    for _, r in ref_v.iterrows():
        model = r["model"]
        n = new_v[new_v["model"] == model]
        s = spread[spread["model"] == model].iloc[0]
        for metric in METRICS:
            value = float(n[metric].iloc[0]) if len(n) else np.nan
            lo, hi = float(s[f"{metric}_lo"]), float(s[f"{metric}_hi"])
            inside = bool(np.isfinite(value) and np.isfinite(lo) and lo <= value <= hi)
            rows.append({"model": model, "base": r["base"], "metric": metric, "new": value,
                         "reference": float(r[metric]), "ref_lo": lo, "ref_hi": hi, "within_seed_spread": inside,
                         "ref_n_seeds_min": int(s[f"{metric}_n_seeds_min"]),
                         "noise_floor": float(floor.get((model, metric), np.nan))})
    return pd.DataFrame(rows)


def _signatures(root: Path) -> list[dict[str, Any]]:
    sigs: list[dict[str, Any]] = []
    for run_dir in find_runs(root):
        if not (run_dir / CONFIG).exists():
            continue
        saved = recorded(run_dir)
        sig = build_signature(saved.get("provenance"), saved.get("versions"))
        if sig not in sigs:
            sigs.append(sig)
    return sigs


def build_line(new_root: Path, ref_root: Path) -> str:
    """One line: does the new runs' build (provenance + versions) match the reference's?"""
    new, ref = _signatures(new_root), _signatures(ref_root)
    if not new or not ref:
        side = "the new runs" if not new else "the reference"
        return f"build: unknown ({side} record no config.yaml)"
    differ: list[str] = []
    unknown: set[str] = set()
    for a in new:
        for b in ref:
            d, u = signature_diff(a, b)
            differ += [x for x in d if x not in differ]
            unknown |= set(u)
    many = "" if len(new) == len(ref) == 1 else f" ({len(new)} builds among the new runs, {len(ref)} in the reference)"
    missing = f"; not recorded on both sides: {', '.join(sorted(unknown))}" if unknown else ""
    if differ:
        return (f"build: DIFFERS from the reference's{many}: {'; '.join(differ)}{missing} — expect "
                "float-level differences, agreement only in distribution")
    if unknown:
        return (f"build: matches the reference's where both record it{many}{missing} — bit-for-bit "
                "agreement is not guaranteed")
    return f"build: matches the reference's{many} — every cell should be identical"


def _fmt(v: float) -> str:
    return "—" if not np.isfinite(v) else f"{v:+.2f}"


def report(new_root: Path, ref_root: Path) -> tuple[str, list[CellResult]]:
    """The comparison as printable text, and the per-cell results."""
    cells = compare_cells(new_root, ref_root)
    lines = [f"comparison of {new_root} with the reference {ref_root}", build_line(new_root, ref_root)]
    counts: dict[str, int] = {}
    for c in cells:
        counts[c.status] = counts.get(c.status, 0) + 1
    lines.append("cells: " + ", ".join(f"{n} {s}" for s, n in sorted(counts.items())))
    lines += ["  " + c.describe() for c in cells if c.status != "identical"]
    new_runs, ref_runs = run_metrics(new_root), run_metrics(ref_root)
    if new_runs.empty or not new_runs["complete"].any():
        lines.append("tables 2-3: no finished new runs to compare")
        return "\n".join(lines), cells
    t = compare_tables(new_runs, ref_runs)
    inside = int(t["within_seed_spread"].sum())
    lines.append(f"tables 2-3: {inside} of {len(t)} entries fall within the reference's seed spread "
                 f"(bootstrap range over as few as {int(t['ref_n_seeds_min'].min())} seeds per cell; "
                 "noise floor: the change between disjoint seed halves of the reference)")
    lines.append(f"  {'entry':<26}{'new %':>9}{'ref %':>9}  {'ref seed range':<20}{'noise floor':>12}  inside")
    for _, r in t.iterrows():
        rng_s = f"[{_fmt(r['ref_lo'])}, {_fmt(r['ref_hi'])}]"
        nf = "—" if not np.isfinite(r["noise_floor"]) else f"±{r['noise_floor']:.2f}"
        lines.append(f"  {r['model'] + ' ' + r['metric']:<26}{_fmt(r['new']):>9}{_fmt(r['reference']):>9}  "
                     f"{rng_s:<20}{nf:>12}  {'yes' if r['within_seed_spread'] else 'NO'}")
    return "\n".join(lines), cells


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.compare", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, required=True, help="the new runs of one profile, e.g. results/raw/quick")
    ap.add_argument("--reference", type=Path, required=True,
                    help="the reference runs of the same profile, e.g. results/reference/raw/quick")
    ap.add_argument("--csv", type=Path, default=None, help="also write the per-cell results to this CSV file")
    ap.add_argument("--strict", action="store_true", help="exit 1 unless every reference cell is identical")
    args = ap.parse_args(argv)
    for name, path in (("--runs", args.runs), ("--reference", args.reference)):
        problem = "no such directory" if not path.is_dir() else None if find_runs(path) else \
            "no runs (episodes.csv) under it"
        if problem is not None:
            # the new runs are what a user must train first; comparing the reference with
            # itself says nothing, so no reference run is suggested in their place
            print(no_runs_error(path, problem, name, target=None) if name == "--runs"
                  else f"error: {name} {path}: {problem}", file=sys.stderr)
            return 2
    text, cells = report(args.runs, args.reference)
    print(text)
    if args.csv is not None:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        pd.DataFrame([c.__dict__ for c in cells]).to_csv(args.csv, index=False)
    if args.strict and any(c.status != "identical" for c in cells if c.status != "not in reference"):
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
