"""Tables 1-3 of the paper, ours beside the paper's, as CSV, Markdown and LaTeX.

    python -m erci.analysis.tables --runs results/raw/quick --out results/tables/quick
    python -m erci.analysis.tables --table1 erci/data/paper_table1.csv --out /tmp/paper_tables

Table 1: each metric per model and environment, mean over seeds, with the standard
deviation, the number of seeds, a 95 % bootstrap CI and the paper's value. Table 2: per
metric, the relative change (new - base) / |base| of X-ERCI over X in percent, averaged
over the environments; Table 3: the same for X-PERCI over X-PER. For SAS lower is better.
Built from runs, each Table 2/3 entry also gets a 95 % bootstrap CI (seeds resampled
within each cell) and is called significant when that interval excludes 0.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from erci.analysis.runs import ENVS, MODEL_NAMES, MODELS, run_metrics
from erci.metrics import METRICS

PAIRS_T2 = [("DDPG", "DDPG-ERCI"), ("TD3", "TD3-ERCI")]
PAIRS_T3 = [("DDPG-PER", "DDPG-PERCI"), ("TD3-PER", "TD3-PERCI")]
# The paper's printed Tables 2 and 3 (percent).
PAPER_T2 = {"DDPG-ERCI": {"AS": 20.70, "BS": 13.80, "SAS": -22.99, "ACS": 22.96},
            "TD3-ERCI": {"AS": 8.92, "BS": 14.96, "SAS": -7.28, "ACS": 7.85}}
PAPER_T3 = {"DDPG-PERCI": {"AS": 24.52, "BS": 26.93, "SAS": -0.45, "ACS": 22.78},
            "TD3-PERCI": {"AS": 10.88, "BS": 6.52, "SAS": -1.83, "ACS": 9.54}}
# The paper's Table 1 in long form, shipped inside the package (erci/data) so a clone
# with nothing beside it still has the paper's column.
PAPER_TABLE1 = Path(__file__).resolve().parents[1] / "data" / "paper_table1.csv"


def load_paper_table1(path: Path = PAPER_TABLE1) -> pd.DataFrame:
    """The paper's Table 1 (long form: model, env, metric, value); an error if the file is absent."""
    if not path.is_file():
        raise FileNotFoundError(f"the paper's Table 1 is missing: {path} (it ships as erci/data/paper_table1.csv)")
    t = pd.read_csv(path)
    need = {"model", "env", "metric", "value"}
    if not need <= set(t.columns):
        raise ValueError(f"{path}: needs columns {sorted(need)}, has {list(t.columns)}")
    return t


def bootstrap_ci(values: np.ndarray, rng: np.random.Generator, n_boot: int = 2000) -> tuple[float, float]:
    """95 % percentile bootstrap interval of the mean (NaN for fewer than 2 values)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 2:
        return float("nan"), float("nan")
    means = rng.choice(v, size=(n_boot, v.size), replace=True).mean(axis=1)
    return float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def table1_from_runs(per_run: pd.DataFrame, seeds: list[int], paper: pd.DataFrame | None,
                     rng: np.random.Generator) -> tuple[pd.DataFrame, list[str]]:
    """Long-form Table 1 and the list of missing (model, env, seed) cells."""
    rows, missing = [], []
    for model in MODELS:
        algo, buffer = next(k for k, v in MODEL_NAMES.items() if v == model)
        for env in ENVS:
            cell = per_run[(per_run["model"] == model) & (per_run["env"] == env) & per_run["complete"]]
            have = set(cell["seed"].tolist())
            missing += [f"{model} {env} seed {s}" for s in seeds if s not in have]
            for metric in METRICS:
                vals = cell[metric].to_numpy(dtype=float)
                finite = vals[np.isfinite(vals)]
                lo, hi = bootstrap_ci(finite, rng)
                rows.append({"model": model, "algo": algo, "buffer": buffer, "env": env, "metric": metric,
                             "value": float(finite.mean()) if finite.size else np.nan,
                             "std": float(finite.std(ddof=1)) if finite.size > 1 else np.nan,
                             "n_seeds": int(finite.size), "n_expected": len(seeds), "ci_lo": lo, "ci_hi": hi})
    t1 = pd.DataFrame(rows)
    if paper is not None:
        t1 = t1.merge(paper.rename(columns={"value": "paper"})[["model", "env", "metric", "paper"]],
                      on=["model", "env", "metric"], how="left")
    return t1, missing


def relative_changes(t1: pd.DataFrame, pairs: list[tuple[str, str]]) -> pd.DataFrame:
    """Mean over environments of 100 * (new - base) / |base|, per model pair and metric."""
    val = t1.set_index(["model", "env", "metric"])["value"]
    rows = []
    for base, new in pairs:
        row: dict[str, object] = {"model": new, "base": base}
        for metric in METRICS:
            changes = []
            for env in ENVS:
                b, n = val.get((base, env, metric), np.nan), val.get((new, env, metric), np.nan)
                if np.isfinite(b) and np.isfinite(n) and b != 0:
                    changes.append(100.0 * (n - b) / abs(b))
            row[metric] = float(np.mean(changes)) if changes else np.nan
            row[f"{metric}_n_envs"] = len(changes)
        rows.append(row)
    return pd.DataFrame(rows)


def significance(per_run: pd.DataFrame, pairs: list[tuple[str, str]], rng: np.random.Generator,
                 n_boot: int = 2000) -> pd.DataFrame:
    """Bootstrap CI of each Table 2/3 entry: resample seeds within every (model, env) cell."""
    rows = []
    done = per_run[per_run["complete"]]
    for base, new in pairs:
        row: dict[str, object] = {"model": new}
        for metric in METRICS:
            draws = np.zeros(n_boot)
            counted = np.zeros(n_boot)
            for env in ENVS:
                b = done[(done["model"] == base) & (done["env"] == env)][metric].dropna().to_numpy()
                n = done[(done["model"] == new) & (done["env"] == env)][metric].dropna().to_numpy()
                if b.size == 0 or n.size == 0:
                    continue
                bm = rng.choice(b, (n_boot, b.size)).mean(1)
                nm = rng.choice(n, (n_boot, n.size)).mean(1)
                ok = bm != 0
                draws[ok] += 100.0 * (nm[ok] - bm[ok]) / np.abs(bm[ok])
                counted += ok
            valid = counted > 0
            est = draws[valid] / counted[valid]
            lo, hi = (np.percentile(est, 2.5), np.percentile(est, 97.5)) if est.size else (np.nan, np.nan)
            row[f"{metric}_ci_lo"], row[f"{metric}_ci_hi"] = float(lo), float(hi)
            row[f"{metric}_significant"] = bool(np.isfinite(lo) and (lo > 0 or hi < 0))
        rows.append(row)
    return pd.DataFrame(rows)


def _fmt(v: float, digits: int = 0) -> str:
    return "—" if not np.isfinite(v) else f"{v:,.{digits}f}"


def table1_wide(t1: pd.DataFrame) -> pd.DataFrame:
    """Rows = models, columns = env/metric, cells 'ours (paper)'; † marks fewer seeds than asked."""
    out = pd.DataFrame(index=MODELS)
    for env in ENVS:
        for metric in METRICS:
            cells = []
            for model in MODELS:
                r = t1[(t1["model"] == model) & (t1["env"] == env) & (t1["metric"] == metric)].iloc[0]
                s = _fmt(r["value"], 1 if abs(r["value"]) < 100 else 0) if np.isfinite(r["value"]) else "—"
                if r["n_seeds"] < r["n_expected"] and np.isfinite(r["value"]):
                    s += "†"
                if "paper" in r and np.isfinite(r["paper"]):
                    s += f" ({r['paper']:g})"
                cells.append(s)
            out[f"{env} {metric}"] = cells
    out.index.name = "model"
    return out


def changes_table(ours: pd.DataFrame, paper: dict[str, dict[str, float]], sig: pd.DataFrame | None) -> pd.DataFrame:
    rows = []
    for _, r in ours.iterrows():
        row = {"model": r["model"]}
        for metric in METRICS:
            s = "—" if not np.isfinite(r[metric]) else f"{r[metric]:+.2f}%"
            if sig is not None and np.isfinite(r[metric]):
                srow = sig[sig["model"] == r["model"]].iloc[0]
                s += " *" if srow[f"{metric}_significant"] else ""
            if r[f"{metric}_n_envs"] < len(ENVS) and np.isfinite(r[metric]):
                s += f" [{r[f'{metric}_n_envs']} envs]"
            row[f"{metric} ours"] = s
            row[f"{metric} paper"] = f"{paper[r['model']][metric]:+.2f}%"
        rows.append(row)
    return pd.DataFrame(rows).set_index("model")


def to_markdown(df: pd.DataFrame) -> str:
    cols = [df.index.name or ""] + [str(c) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for idx, row in df.iterrows():
        lines.append("| " + " | ".join([str(idx)] + [str(v) for v in row.tolist()]) + " |")
    return "\n".join(lines)


def write_tables(out: Path, name: str, df: pd.DataFrame, note: str, raw: pd.DataFrame | None = None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (raw if raw is not None else df).to_csv(out / f"{name}.csv", index=raw is None)
    (out / f"{name}.md").write_text(to_markdown(df) + "\n\n" + note + "\n")
    (out / f"{name}.tex").write_text(df.to_latex(escape=True))


NOTE_CHANGES = ("Relative change (new - base) / |base| in percent, averaged over the environments; "
                "for SAS lower is better. The paper's printed SAS signs disagree with its own Table 1 "
                "(e.g. TD3-ERCI: +7.28 % by the formula, printed -7.28 %): compare SAS in magnitude.")


def build_from_table1(t1: pd.DataFrame, out: Path, per_run: pd.DataFrame | None = None,
                      rng: np.random.Generator | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    rng = rng or np.random.default_rng(0)
    t2, t3 = relative_changes(t1, PAIRS_T2), relative_changes(t1, PAIRS_T3)
    s2 = significance(per_run, PAIRS_T2, rng) if per_run is not None else None
    s3 = significance(per_run, PAIRS_T3, rng) if per_run is not None else None
    sig_note = (" * = the 95 % bootstrap CI over seeds excludes 0." if per_run is not None else "")
    raw2 = t2 if s2 is None else t2.merge(s2, on="model")
    raw3 = t3 if s3 is None else t3.merge(s3, on="model")
    write_tables(out, "table2", changes_table(t2, PAPER_T2, s2), NOTE_CHANGES + sig_note, raw2)
    write_tables(out, "table3", changes_table(t3, PAPER_T3, s3), NOTE_CHANGES + sig_note, raw3)
    return t2, t3


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.tables", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--runs", type=Path, help="a profile's run root, e.g. results/raw/quick")
    src.add_argument("--table1", type=Path, help="a Table 1 in long form (model,algo,buffer,env,metric,value)")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--paper", type=Path, default=PAPER_TABLE1, help="the paper's Table 1 (long form)")
    ap.add_argument("--seeds", default=None, help="expected seeds, e.g. 0,1 (default: those found)")
    ap.add_argument("--window", type=int, default=10, help="moving-average window of BS/SAS")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    if args.table1 is not None:
        if not args.table1.exists():
            raise SystemExit(f"error: {args.table1}: no such file")
        t1 = pd.read_csv(args.table1)
        need = {"model", "env", "metric", "value"}
        if not need <= set(t1.columns):
            raise SystemExit(f"error: {args.table1}: needs columns {sorted(need)}, has {list(t1.columns)}")
        t2, t3 = build_from_table1(t1, args.out)
        print(to_markdown(changes_table(t2, PAPER_T2, None)))
        print(to_markdown(changes_table(t3, PAPER_T3, None)))
        return 0
    try:
        paper = load_paper_table1(args.paper)
    except (FileNotFoundError, ValueError) as e:
        raise SystemExit(f"error: {e}") from None
    if not args.runs.exists():
        raise SystemExit(f"error: {args.runs}: no such directory")
    per_run = run_metrics(args.runs, args.window)
    if per_run.empty:
        raise SystemExit(f"error: no runs (episodes.csv) under {args.runs}")
    seeds = [int(s) for s in args.seeds.split(",")] if args.seeds else sorted(per_run["seed"].unique().tolist())
    t1, missing = table1_from_runs(per_run, seeds, paper, rng)
    if missing:
        print(f"warning: {len(missing)} of {len(MODELS) * len(ENVS) * len(seeds)} cells are missing or "
              "unfinished (marked † where some seeds exist, — where none):", file=sys.stderr)
        for m in missing:
            print(f"  missing: {m}", file=sys.stderr)
    args.out.mkdir(parents=True, exist_ok=True)
    per_run.to_csv(args.out / "runs.csv", index=False)
    t1[["model", "algo", "buffer", "env", "metric", "value"]].to_csv(args.out / "table1_long.csv", index=False)
    write_tables(args.out, "table1", table1_wide(t1),
                 "Mean over seeds; (paper's value); † fewer seeds than expected; — no finished run. "
                 "Full statistics (std, 95 % bootstrap CI, seed counts) in table1.csv.", t1)
    build_from_table1(t1, args.out, per_run, rng)
    print(f"tables written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
