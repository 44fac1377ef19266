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
statistic is recomputed (``--reps`` times, seeded; each interval with its own stream,
erci.analysis.stats.stream, so the same comparison gives the same interval in every file).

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

from erci.analysis.markdown import md_table
from erci.analysis.metrics import HIGHER_IS_BETTER, METRICS
from erci.analysis.power import PaperGains, annotate, summary
from erci.analysis.runs import (
    add_envs_option,
    no_runs_error,
    of_envs,
    ordered_envs,
    warn_absent_envs,
)
from erci.analysis.scores import load_runs, normalise
from erci.analysis.stats import (  # noqa: F401 (the verdict's statistics, importable from here as before)
    DEFAULT_REPS,
    LEVEL,
    OUTCOMES,
    _interval,
    iqm,
    outcome,
    poi_draws,
    probability_of_improvement,
    stratified_iqm,
    stratified_poi,
    stratified_relative_change,
    stream,
)
from erci.analysis.tables import load_paper_table1
from erci.run.memo import memoising

DEFAULT_MIN_SEEDS = 5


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
    return ordered_envs(e for e in runs["env"].unique() if {claim.a, claim.b} <= set(runs[runs["env"] == e]["arm"]))


def evaluate(runs: pd.DataFrame, norms: pd.DataFrame, claim_list: list[Claim], metric: str = "AS",
             reps: int = DEFAULT_REPS, min_seeds: int = DEFAULT_MIN_SEEDS, seed: int = 0) -> pd.DataFrame:
    """One row per (claim, scope): scope is each environment with both arms, then 'all'."""
    if metric not in HIGHER_IS_BETTER:
        raise ValueError(f"unknown metric {metric!r} (one of {', '.join(METRICS)})")
    sign = 1.0 if HIGHER_IS_BETTER[metric] else -1.0  # SAS: fewer episodes is better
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
            rng = stream(seed, "poi", metric, claim.a, claim.b, *scope_envs)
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
            rng = stream(seed, "change", metric, claim.a, claim.b, *[envs[i] for i in keep])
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
    if "label" in row and isinstance(row["label"], str):
        s += f". Label: **{row['label']}**" + _power_clause(row)
    return s + f" (95 % stratified-bootstrap CIs over seeds; learning curves: {figure})."


def _power_clause(row: pd.Series) -> str:
    """What the row could see: the paper's gain, our interval, the power, the seeds for 80 %."""
    if not np.isfinite(row.get("paper_gain_pct", np.nan)):
        return " (the paper reports no such comparison, so there is no gain to power against)"
    n80 = row.get("seeds_80")
    seeds = f"{int(n80)} seeds per arm would give 80 %" if np.isfinite(n80) else "no seed count gives 80 %"
    return (f" (paper's gain {row['paper_gain_pct']:+.1f} %, ours {row['change_pct']:+.1f} % "
            f"[{row['change_lo']:+.1f}, {row['change_hi']:+.1f}]; power of the rule at the paper's gain "
            f"{row['power_rule']:.2f}, {seeds} (Welch); the rule's null rate here {row['null_rate']:.3f})")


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
    power = (verdict[["claim", "scope", "paper_gain_pct", "paper_gain_outside", "change_pct", "change_lo",
                      "change_hi", "welch_diff", "welch_lo", "welch_hi", "power_welch", "power_rule",
                      "seeds_80", "null_rate", "label"]]
             if "label" in verdict.columns else None)
    md = ["# Verdict per claim", "",
          f"Score: {verdict['metric'].iloc[0] if not verdict.empty else 'AS'} per run. "
          f"95 % percentile stratified-bootstrap CIs over seeds ({reps} resamples). Rule: reproduced when "
          "the CI of P(A > B) lies above 0.5, contradicted when below, otherwise not reproduced at this "
          f"scale; always the latter with fewer than {min_seeds} seeds per arm in an environment.", "",
          *[f"- {s}" for s in sentences], "", "## Per environment and aggregated", "", md_table(view), "",
          *(_power_section(power) if power is not None else []),
          "## Relative improvements (Tables 2-3 and ERCI over placebo), percent", "",
          "100 * (mean A - mean B) / |mean B| per environment, averaged over environments; for SAS "
          "lower is better.", ""]
    if not impr.empty:
        cols = ["claim", "n_envs"] + [c for m in METRICS for c in (m, f"{m}_lo", f"{m}_hi")]
        md.append(md_table(impr[cols]))
    md += ["", "## Normalisation", "", "(score - random) / (best - random) per environment.", "",
           md_table(norms) if not norms.empty else "", ""]
    (out / "verdict.md").write_text("\n".join(md))
    return sentences


def _power_section(power: pd.DataFrame) -> list[str]:
    """The verdict.md section of erci.analysis.power's columns."""
    return ["## How much each row could see", "",
            "The paper's gain: its relative AS change in Table 1 (mean over the environments of the scope). "
            "change: ours, 100 * (mean A - mean B) / |mean B|, with its 95 % stratified-bootstrap interval. "
            "welch: mean A - mean B and its 95 % Welch interval (AS units; one environment only). "
            "power_welch: a two-sided Welch t-test's power at alpha 0.05 to see the paper's gain with our "
            "per-seed spread (z-test of the mean relative change over several environments); power_rule: the "
            "rule's own power there, simulated; seeds_80: seeds per arm for 80 % Welch power; null_rate: how "
            "often the rule calls a claim reproduced when the arms are one process, at these seed counts. "
            "Label: reproduced or contradicted by the rule; else *the paper's gain excluded* when the "
            "paper's gain lies outside our interval; else *undecided (power p)*. erci/analysis/power.py "
            "has the method.", "",
            summary(power), "", md_table(power), ""]


@memoising  # a run's files are read by several passes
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
    ap.add_argument("--power-sims", type=int, default=1000,
                    help="simulated claims per row for the rule's power at the paper's gain (0: no power columns)")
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
    if not verdict.empty and args.power_sims > 0:
        verdict = annotate(verdict, runs, PaperGains(load_paper_table1()), args.metric, sims=args.power_sims)
    impr = improvements(runs, cl, args.reps)
    figures = "verdict_curves_<env>.png"
    if not args.no_figures:
        from erci.analysis.poi_plot import plot_poi
        from erci.analysis.verdict_plots import plot_curves

        plot_curves(args.runs, args.out, args.window, args.placebo, min_seeds=args.min_seeds, envs=args.envs)
        if not verdict.empty:
            plot_poi(verdict, args.out)
    for s in write_report(args.out, verdict, impr, norms, args.reps, args.min_seeds, figures):
        print(s)
    found = set(verdict["claim"]) if not verdict.empty else set()
    for name in [c.name for c in cl if c.name not in found]:
        print(f"warning: {name}: no environment has runs of both arms", file=sys.stderr)
    print(f"verdict written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
