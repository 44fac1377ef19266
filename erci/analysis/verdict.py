"""A verdict per claim of the paper, with the statistics of rliable (Agarwal et al. 2021).

    python -m erci.analysis.verdict --runs results/reference/raw/paper --out results/tables/paper/verdict

Claims, for X in DDPG and TD3: X-ERCI beats X, X-PERCI beats X-PER, and X-ERCI beats
the placebo X-ERCI (same pipeline, strengths shuffled across TSCFs; run directory
``<algo>-erci_placebo``, ``--placebo`` names another). For each claim, per environment
and aggregated over the environments where both arms have runs:

- P(A > B), the probability of improvement: the chance that a random run of A scores
  higher than a random run of B on the same environment, ties counting 1/2, i.e. the
  Mann-Whitney U statistic over n_A * n_B; aggregated, the mean over environments.
- IQM of normalised scores: the mean of the middle 50 % of the pooled per-run scores
  (25 % cut at each end, floor(N/4) runs), each run's score normalised per environment
  as (score - random) / (best - random), where random is the mean return of the
  episodes every run plays with uniform random actions before learning starts (pooled
  over all runs of that environment under --runs) and best is the highest score of any
  run of that environment under --runs. An environment with no warm-up episode, or whose
  random mean is not below its best run (no run beats random: nothing to scale by), uses
  its worst run's score as the floor instead; normalisation.csv says which.
- Tables 2 and 3 (and the same for ERCI over its placebo): 100 * (mean A - mean B) /
  |mean B| per environment, averaged over environments, for AS, BS, SAS, ACS.

Every interval is a 95 % percentile stratified bootstrap over seeds: each arm's runs are
resampled with replacement within each environment, independently per arm, and the
statistic is recomputed (``--reps`` times, seeded).

The wording rule, applied to the score (default AS): a claim is *reproduced* when the
95 % CI of P(A > B) lies entirely above 0.5, *contradicted* when it lies entirely below
0.5, and *not reproduced at this scale* otherwise, including whenever an arm has fewer
than ``--min-seeds`` (default 5) seeds in an environment of the scope: with k seeds per
arm a percentile bootstrap of P(A > B) is degenerate (at k = 2, two seeds of A above two
of B give the interval [1, 1]), and a two-sided exact rank test cannot reach p < 0.05
below k = 4 (at k = 3 its smallest p-value is 2/20). No correction for the number of
claims is made; the aggregate verdict is the primary one.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from erci.analysis.metrics import HIGHER_IS_BETTER, METRICS
from erci.analysis.runs import (
    ENVS,
    add_envs_option,
    no_runs_error,
    of_envs,
    recorded_config,
    scored_runs,
    warn_absent_envs,
)
from erci.run.layout import is_finished

LEVEL = 0.95
DEFAULT_REPS = 10_000
DEFAULT_MIN_SEEDS = 5
OUTCOMES = ("reproduced", "not reproduced at this scale", "contradicted")


# ----------------------------------------------------------------- statistics


def probability_of_improvement(a: np.ndarray, b: np.ndarray) -> float:
    """P(a random element of ``a`` > a random element of ``b``), ties counted 1/2."""
    x, y = np.asarray(a, dtype=float).ravel(), np.asarray(b, dtype=float).ravel()
    if x.size == 0 or y.size == 0:
        raise ValueError("probability_of_improvement needs at least one score per arm")
    diff = x[:, None] - y[None, :]
    return float(((diff > 0).sum() + 0.5 * (diff == 0).sum()) / diff.size)


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean: the mean after dropping floor(N/4) scores at each end."""
    v = np.sort(np.asarray(scores, dtype=float).ravel())
    if v.size == 0:
        raise ValueError("iqm of no scores")
    cut = v.size // 4
    return float(v[cut:v.size - cut].mean())


def _resample(values: np.ndarray, rng: np.random.Generator, reps: int) -> np.ndarray:
    """``reps`` bootstrap resamples of one arm in one environment, shape (reps, n)."""
    return values[rng.integers(0, values.size, size=(reps, values.size))]


def poi_draws(a: list[np.ndarray], b: list[np.ndarray], rng: np.random.Generator,
              reps: int = DEFAULT_REPS) -> tuple[float, np.ndarray]:
    """P(A > B) averaged over environments (``a[j]``, ``b[j]``: the runs' scores in
    environment j) and its stratified-bootstrap draws: each arm resampled with
    replacement within each environment, independently of the other arm."""
    a, b = [np.asarray(x, float) for x in a], [np.asarray(y, float) for y in b]
    point = float(np.mean([probability_of_improvement(x, y) for x, y in zip(a, b, strict=True)]))
    draws = np.zeros(reps)
    for x, y in zip(a, b, strict=True):
        xs, ys = _resample(x, rng, reps), _resample(y, rng, reps)
        diff = xs[:, :, None] - ys[:, None, :]
        draws += ((diff > 0).sum((1, 2)) + 0.5 * (diff == 0).sum((1, 2))) / (x.size * y.size)
    return point, draws / len(a)


def stratified_poi(a: list[np.ndarray], b: list[np.ndarray], rng: np.random.Generator,
                   reps: int = DEFAULT_REPS) -> tuple[float, float, float]:
    """P(A > B) averaged over environments and its 95 % stratified-bootstrap interval."""
    point, draws = poi_draws(a, b, rng, reps)
    return point, *_interval(draws)


def stratified_iqm(groups: list[np.ndarray], rng: np.random.Generator,
                   reps: int = DEFAULT_REPS) -> tuple[float, np.ndarray]:
    """IQM of the pooled scores of all environments (``groups[j]``: environment j) and
    its bootstrap draws (runs resampled within each environment)."""
    pooled = np.concatenate([_resample(np.asarray(g, float), rng, reps) for g in groups], axis=1)
    pooled.sort(axis=1)
    cut = pooled.shape[1] // 4
    return iqm(np.concatenate(groups)), pooled[:, cut:pooled.shape[1] - cut].mean(axis=1)


def stratified_relative_change(a: list[np.ndarray], b: list[np.ndarray], rng: np.random.Generator,
                               reps: int = DEFAULT_REPS) -> tuple[float, float, float]:
    """Mean over environments of 100 * (mean A - mean B) / |mean B| and its interval.
    Environments whose base mean is 0 (in the data or in a resample) are left out of that mean."""
    def change(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(y != 0, 100.0 * (x - y) / np.abs(y), np.nan)

    point = change(np.array([np.mean(x) for x in a]), np.array([np.mean(y) for y in b]))
    draws = np.stack([change(_resample(np.asarray(x, float), rng, reps).mean(1),
                             _resample(np.asarray(y, float), rng, reps).mean(1)) for x, y in zip(a, b, strict=True)])
    ok = np.isfinite(draws).any(axis=0)
    est = np.nanmean(draws[:, ok], axis=0) if ok.any() else np.array([np.nan])
    return (float(np.nanmean(point)) if np.isfinite(point).any() else float("nan")), *_interval(est)


def _interval(draws: np.ndarray) -> tuple[float, float]:
    tail = 100 * (1 - LEVEL) / 2
    d = np.asarray(draws, float)
    d = d[np.isfinite(d)]
    if d.size == 0:
        return float("nan"), float("nan")
    return float(np.percentile(d, tail)), float(np.percentile(d, 100 - tail))


def outcome(lo: float, hi: float, min_seeds_met: bool) -> str:
    """The wording rule (module docstring) applied to the CI of P(A > B)."""
    if not min_seeds_met or not (np.isfinite(lo) and np.isfinite(hi)):
        return OUTCOMES[1]
    if lo > 0.5:
        return OUTCOMES[0]
    if hi < 0.5:
        return OUTCOMES[2]
    return OUTCOMES[1]


# ----------------------------------------------------------------- runs on disk


def load_runs(root: Path, window: int = 10, envs: list[str] | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Per finished run (of ``envs``, default all): env, arm (``<algo>-<buffer>``), seed and
    AS/BS/SAS/ACS; and per environment the normalisation's random floor (warm-up episodes)
    and its source."""
    rows, warm = [], []
    profiles: set[str] = set()
    for run_dir, ids, df, m in scored_runs(root, window, envs):
        if not is_finished(run_dir):
            print(f"warning: {run_dir}: unfinished (no summary.json), left out", file=sys.stderr)
            continue
        profiles.add(str(ids["profile"]))
        rows.append({"env": ids["env"], "arm": f"{ids['algo']}-{ids['buffer']}", "seed": ids["seed"],
                     **{k: getattr(m, k) for k in METRICS}, "episodes": m.episodes, "run_dir": str(run_dir)})
        starts = _learning_starts(run_dir)
        # An episode is a random-policy one when it ended by learning_starts env steps
        # (erci.train acts uniformly at random before then).
        random_eps = df["return"][df["env_steps"] <= starts] if starts is not None else df["return"].iloc[:0]
        warm.append(pd.DataFrame({"env": ids["env"], "return": random_eps.to_numpy()}))
    runs = pd.DataFrame(rows)
    if runs.empty:
        return runs, pd.DataFrame()
    if len(profiles) > 1:
        raise ValueError(f"{root}: runs of several profiles ({', '.join(sorted(profiles))}); "
                         "point --runs at one profile's directory, e.g. results/raw/paper")
    warm_df = pd.concat(warm) if warm else pd.DataFrame(columns=["env", "return"])
    norms = []
    for env, cell in runs.groupby("env"):
        w = warm_df[warm_df["env"] == env]["return"]
        best, worst = float(cell["AS"].max()), float(cell["AS"].min())
        if len(w) and float(w.mean()) < best:
            floor, source = float(w.mean()), f"random warm-up episodes (n={len(w)})"
        elif len(w):
            floor, source = worst, f"worst run's AS (random warm-up mean {w.mean():.4g} >= best run)"
        else:
            floor, source = worst, "worst run's AS (no warm-up episode)"
        norms.append({"env": env, "random": floor, "random_source": source, "best": best})
    return runs, pd.DataFrame(norms)


def _learning_starts(run_dir: Path) -> int | None:
    return (recorded_config(run_dir).get("env") or {}).get("learning_starts")


def normalise(runs: pd.DataFrame, norms: pd.DataFrame) -> pd.Series:
    """Each run's AS as (AS - random) / (best - random) of its environment; NaN where
    best <= random (no run beats the random policy: nothing to scale by)."""
    n = runs[["env", "AS"]].merge(norms, on="env", how="left")
    span = (n["best"] - n["random"]).to_numpy(float)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.where(span > 0, (n["AS"].to_numpy(float) - n["random"].to_numpy(float)) / span, np.nan)
    return pd.Series(v, index=runs.index)


# ----------------------------------------------------------------- claims


@dataclass(frozen=True)
class Claim:
    name: str
    a: str  # arm, <algo>-<buffer>
    b: str


def claims(placebo: str = "erci_placebo") -> list[Claim]:
    """The six claims; the control ERCI is set against is the run directories' ``placebo``
    buffer part (``erci_flat`` for the flat control), named after its suffix."""
    control = placebo.removeprefix("erci_").replace("_", " ")
    out = []
    for algo, label in (("ddpg", "DDPG"), ("td3", "TD3")):
        out += [Claim(f"{label}-ERCI vs {label}", f"{algo}-erci", f"{algo}-uniform"),
                Claim(f"{label}-PERCI vs {label}-PER", f"{algo}-perci", f"{algo}-per"),
                Claim(f"{label}-ERCI vs {label}-ERCI {control}", f"{algo}-erci", f"{algo}-{placebo}")]
    return out


def _envs_of(runs: pd.DataFrame, claim: Claim) -> list[str]:
    have = [e for e in runs["env"].unique() if {claim.a, claim.b} <= set(runs[runs["env"] == e]["arm"])]
    return sorted(have, key=lambda e: (ENVS.index(e) if e in ENVS else len(ENVS), e))


def evaluate(runs: pd.DataFrame, norms: pd.DataFrame, claim_list: list[Claim], metric: str = "AS",
             reps: int = DEFAULT_REPS, min_seeds: int = DEFAULT_MIN_SEEDS, seed: int = 0) -> pd.DataFrame:
    """One row per (claim, scope): scope is each environment with both arms, then 'all'."""
    if metric not in HIGHER_IS_BETTER:
        raise ValueError(f"unknown metric {metric!r} (one of {', '.join(METRICS)})")
    sign = 1.0 if HIGHER_IS_BETTER[metric] else -1.0  # SAS: fewer episodes is better
    rng = np.random.default_rng(seed)
    runs = runs.assign(norm=normalise(runs, norms))
    rows = []
    for claim in claim_list:
        envs = _envs_of(runs, claim)
        for scope in [*envs, "all"] if envs else []:
            scope_envs = envs if scope == "all" else [scope]
            cells = [runs[runs["env"] == e] for e in scope_envs]
            a = [sign * c[c["arm"] == claim.a][metric].dropna().to_numpy(float) for c in cells]
            b = [sign * c[c["arm"] == claim.b][metric].dropna().to_numpy(float) for c in cells]
            if any(x.size == 0 for x in a + b):
                continue
            poi, lo, hi = stratified_poi(a, b, rng, reps)
            n_a, n_b = [x.size for x in a], [y.size for y in b]
            enough = min(n_a + n_b) >= min_seeds
            row = {"claim": claim.name, "A": claim.a, "B": claim.b, "scope": scope, "metric": metric,
                   "n_envs": len(scope_envs), "seeds_A": min(n_a), "seeds_B": min(n_b),
                   "poi": poi, "poi_lo": lo, "poi_hi": hi, "outcome": outcome(lo, hi, enough),
                   "min_seeds_met": enough}
            row.update(_iqm_columns(cells, claim, rng, reps))
            rows.append(row)
    return pd.DataFrame(rows)


def _iqm_columns(cells: list[pd.DataFrame], claim: Claim, rng: np.random.Generator, reps: int) -> dict:
    a = [c[c["arm"] == claim.a]["norm"].to_numpy(float) for c in cells]
    b = [c[c["arm"] == claim.b]["norm"].to_numpy(float) for c in cells]
    if any(not np.isfinite(x).all() or x.size == 0 for x in a + b):
        return {k: np.nan for k in ("iqm_A", "iqm_A_lo", "iqm_A_hi", "iqm_B", "iqm_B_lo", "iqm_B_hi",
                                    "iqm_diff", "iqm_diff_lo", "iqm_diff_hi")}
    pa, da = stratified_iqm(a, rng, reps)
    pb, db = stratified_iqm(b, rng, reps)
    return {"iqm_A": float(pa), "iqm_A_lo": _interval(da)[0], "iqm_A_hi": _interval(da)[1],
            "iqm_B": float(pb), "iqm_B_lo": _interval(db)[0], "iqm_B_hi": _interval(db)[1],
            "iqm_diff": float(pa - pb), "iqm_diff_lo": _interval(da - db)[0], "iqm_diff_hi": _interval(da - db)[1]}


def improvements(runs: pd.DataFrame, claim_list: list[Claim], reps: int = DEFAULT_REPS,
                 seed: int = 0) -> pd.DataFrame:
    """Tables 2-3 (and ERCI over placebo): per claim and metric, the mean relative change
    over the environments with both arms, with its 95 % stratified-bootstrap interval."""
    rng = np.random.default_rng(seed)
    rows = []
    for claim in claim_list:
        envs = _envs_of(runs, claim)
        if not envs:
            continue
        row: dict[str, object] = {"claim": claim.name, "A": claim.a, "B": claim.b, "n_envs": len(envs)}
        for metric in METRICS:
            cells = [runs[runs["env"] == e] for e in envs]
            a = [c[c["arm"] == claim.a][metric].dropna().to_numpy(float) for c in cells]
            b = [c[c["arm"] == claim.b][metric].dropna().to_numpy(float) for c in cells]
            keep = [i for i in range(len(envs)) if a[i].size and b[i].size]
            est, lo, hi = (stratified_relative_change([a[i] for i in keep], [b[i] for i in keep], rng, reps)
                           if keep else (np.nan, np.nan, np.nan))
            row.update({metric: est, f"{metric}_lo": lo, f"{metric}_hi": hi, f"{metric}_n_envs": len(keep)})
        rows.append(row)
    return pd.DataFrame(rows)


# ----------------------------------------------------------------- report


def sentence(row: pd.Series, figure: str) -> str:
    """One sentence for a claim's aggregate row."""
    seeds = (f"{row['seeds_A']} seeds" if row["seeds_A"] == row["seeds_B"]
             else f"{row['seeds_A']} vs {row['seeds_B']} seeds")
    s = (f"{row['claim']} ({row['metric']}, {row['n_envs']} environment(s), {seeds} per arm and environment): "
         f"{row['outcome']} - P({row['A']} > {row['B']}) = {row['poi']:.2f} "
         f"[{row['poi_lo']:.2f}, {row['poi_hi']:.2f}]")
    if np.isfinite(row.get("iqm_A", np.nan)):
        s += (f"; IQM of normalised AS {row['iqm_A']:.2f} vs {row['iqm_B']:.2f} "
              f"(difference {row['iqm_diff']:+.2f} [{row['iqm_diff_lo']:+.2f}, {row['iqm_diff_hi']:+.2f}])")
    if not row["min_seeds_met"]:
        s += "; fewer seeds than the rule's minimum, so the claim cannot be decided here"
    return s + f" (95 % stratified-bootstrap CIs over seeds; learning curves: {figure})."


def _md_table(df: pd.DataFrame) -> str:
    lines = ["| " + " | ".join(map(str, df.columns)) + " |", "|" + "---|" * len(df.columns)]
    for _, r in df.iterrows():
        lines.append("| " + " | ".join(_fmt(v) for v in r.tolist()) + " |")
    return "\n".join(lines)


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return "—" if not np.isfinite(v) else f"{v:.3g}" if abs(v) < 1000 else f"{v:,.0f}"
    return str(v)


def write_report(out: Path, verdict: pd.DataFrame, impr: pd.DataFrame, norms: pd.DataFrame,
                 reps: int, min_seeds: int, figures: str) -> list[str]:
    """verdict.csv, improvements.csv, normalisation.csv and verdict.md; returns the sentences."""
    out.mkdir(parents=True, exist_ok=True)
    verdict.to_csv(out / "verdict.csv", index=False)
    impr.to_csv(out / "improvements.csv", index=False)
    norms.to_csv(out / "normalisation.csv", index=False)
    agg = verdict[verdict["scope"] == "all"] if not verdict.empty else verdict
    sentences = [sentence(r, figures) for _, r in agg.iterrows()]
    view = verdict[["claim", "scope", "seeds_A", "seeds_B", "poi", "poi_lo", "poi_hi", "iqm_A", "iqm_B",
                    "iqm_diff", "iqm_diff_lo", "iqm_diff_hi", "outcome"]] if not verdict.empty else verdict
    md = ["# Verdict per claim", "",
          f"Score: {verdict['metric'].iloc[0] if not verdict.empty else 'AS'} per run. "
          f"95 % percentile stratified-bootstrap CIs over seeds ({reps} resamples). Rule: reproduced when "
          "the CI of P(A > B) lies above 0.5, contradicted when below, otherwise not reproduced at this "
          f"scale; always the latter with fewer than {min_seeds} seeds per arm in an environment.", "",
          *[f"- {s}" for s in sentences], "", "## Per environment and aggregated", "", _md_table(view), "",
          "## Relative improvements (Tables 2-3 and ERCI over placebo), percent", "",
          "100 * (mean A - mean B) / |mean B| per environment, averaged over environments; for SAS "
          "lower is better.", ""]
    if not impr.empty:
        cols = ["claim", "n_envs"] + [c for m in METRICS for c in (m, f"{m}_lo", f"{m}_hi")]
        md.append(_md_table(impr[cols]))
    md += ["", "## Normalisation", "", "(score - random) / (best - random) per environment.", "",
           _md_table(norms) if not norms.empty else "", ""]
    (out / "verdict.md").write_text("\n".join(md))
    return sentences


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.verdict", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, required=True, help="a profile's run root, e.g. results/raw/paper")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--placebo", default="erci_placebo", help="buffer part of the placebo runs' directory name")
    ap.add_argument("--metric", default="AS", choices=METRICS, help="the per-run score of P(A > B)")
    ap.add_argument("--reps", type=int, default=DEFAULT_REPS, help="bootstrap resamples")
    ap.add_argument("--min-seeds", type=int, default=DEFAULT_MIN_SEEDS,
                    help="fewest seeds per arm and environment for a decided verdict")
    ap.add_argument("--window", type=int, default=10, help="moving-average window of BS/SAS and the curves")
    ap.add_argument("--no-figures", action="store_true")
    add_envs_option(ap)
    args = ap.parse_args(argv)
    if not args.runs.is_dir():
        raise SystemExit(no_runs_error(args.runs, "no such directory", target="verdict"))
    if args.reps < 100:
        raise SystemExit(f"error: --reps {args.reps}: use at least 100 resamples")
    if args.min_seeds < 1:
        raise SystemExit(f"error: --min-seeds {args.min_seeds}: must be at least 1")
    try:
        warn_absent_envs(args.runs, args.envs)
        runs, norms = load_runs(args.runs, args.window, args.envs)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    if runs.empty:
        raise SystemExit(no_runs_error(args.runs, "no finished runs (episodes.csv + summary.json) under it"
                                       + of_envs(args.envs), target="verdict"))
    cl = claims(args.placebo)
    verdict = evaluate(runs, norms, cl, args.metric, args.reps, args.min_seeds)
    impr = improvements(runs, cl, args.reps)
    figures = "verdict_curves_<env>.png"
    if not args.no_figures:
        from erci.analysis.verdict_plots import plot_curves

        plot_curves(args.runs, args.out, args.window, args.placebo, min_seeds=args.min_seeds, envs=args.envs)
    for s in write_report(args.out, verdict, impr, norms, args.reps, args.min_seeds, figures):
        print(s)
    found = set(verdict["claim"]) if not verdict.empty else set()
    for name in [c.name for c in cl if c.name not in found]:
        print(f"warning: {name}: no environment has runs of both arms", file=sys.stderr)
    print(f"verdict written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
