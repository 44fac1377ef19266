"""How much each verdict row could see: power at the paper's own claimed gain, the seeds
that 80 % power would take, a Welch interval beside P(A > B), the rule's true null rate,
and one label a reader understands (docs/results-paper.md, "How much each row could see").

The paper's gain of a claim A vs B in an environment is its relative AS change from the
paper's Table 1, g = (paper A - paper B) / |paper B| (erci/data/paper_table1.csv); on our
scale it is the shift delta = g * |mean of our B| (the paper's environments and ours
differ in return scale, Tables 2-3 compare relative changes). Over several environments
the paper's gain is the mean of the per-environment g, as in Tables 2-3.

- ``power_welch``: the power of a two-sided Welch t-test at alpha 0.05 to detect delta,
  with the committed per-seed standard deviations of both arms and their seed counts
  (noncentral t, Welch-Satterthwaite degrees of freedom; statsmodels' TTestIndPower and
  a simulation check it in tests/test_power.py). Over several environments: a z-test of
  the mean relative change, its standard error from the per-environment spreads.
- ``power_rule``: the power of the verdict's own rule (the 95 % CI of P(A > B) wholly
  above 0.5), simulated: each arm's seeds drawn from a normal with the arm's committed
  standard deviation, B at our mean and A at our B's mean plus delta, per environment,
  then the verdict's stratified bootstrap (``sims`` draws, ``rule_reps`` resamples each).
- ``seeds_80``: the seeds per arm (equal in both) at which ``power_welch`` reaches 0.8;
  the rule, being rank-based and bootstrapped, needs at least as many.
- ``null_rate``: the share of claims the rule calls reproduced when both arms are one
  process (its false-positive rate; contradicted has the same), at the row's seed counts: exact over
  every rank interleaving for one environment where there are few enough (the verdict's
  10,000 resamples each), else Monte Carlo (2,000 draws of 2,000 resamples; P(A > B)
  depends on ranks only, so the null is distribution-free).
  Below the rule's minimum seed count (``min_seeds_met`` false) the rule decides nothing:
  its power and null rate are 0 there.
- ``label``: *reproduced* / *contradicted* (the rule), else *the paper's gain excluded*
  when the paper's relative gain lies outside our 95 % AS-change interval, else
  *undecided (power p)* with p = ``power_rule``. Below the rule's minimum seed count a
  bootstrap interval over so few seeds is too narrow to exclude anything (an interim row
  of a registered seed count, erci/analysis/seeds.py): ``paper_gain_outside`` is false there
  and the label *undecided (too few seeds: a and b)*.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pandas as pd
from scipy import stats as sps
from scipy.optimize import brentq

from erci.analysis.runs import ordered_envs
from erci.analysis.stats import (
    DEFAULT_REPS,
    LEVEL,
    OUTCOMES,
    outcome,
    stratified_poi,
    stratified_relative_change,
    stream,
)

ALPHA = 0.05
TARGET_POWER = 0.8
MAX_SEEDS = 100_000
LABELS = ("reproduced", "contradicted", "the paper's gain excluded", "undecided")


# ----------------------------------------------------------------- Welch


def welch_interval(a: np.ndarray, b: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """Mean(A) - mean(B) and its Welch t interval (scipy.stats.ttest_ind, unequal variances)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.size < 2 or b.size < 2:
        return float(a.mean() - b.mean()), float("nan"), float("nan")
    res = sps.ttest_ind(a, b, equal_var=False)
    ci = res.confidence_interval(level)
    return float(a.mean() - b.mean()), float(ci.low), float(ci.high)


def welch_power(delta: float, sd_a: float, sd_b: float, n_a: int, n_b: int, alpha: float = ALPHA) -> float:
    """Power of the two-sided Welch t-test to detect a mean shift ``delta``."""
    if n_a < 2 or n_b < 2:
        return float("nan")
    va, vb = sd_a**2 / n_a, sd_b**2 / n_b
    se = math.sqrt(va + vb)
    if se == 0:
        return 1.0 if delta != 0 else alpha
    df = (va + vb) ** 2 / (va**2 / (n_a - 1) + vb**2 / (n_b - 1))
    nc = delta / se
    crit = sps.t.ppf(1 - alpha / 2, df)
    power = float(sps.nct.sf(crit, df, nc) + sps.nct.cdf(-crit, df, nc))
    if not math.isfinite(power):  # scipy's nct fails far in its tails; the normal limit holds there
        z = sps.norm.ppf(1 - alpha / 2)
        power = float(sps.norm.sf(z - abs(nc)) + sps.norm.cdf(-z - abs(nc)))
    return power


def seeds_for_power(delta: float, sd_a: float, sd_b: float, target: float = TARGET_POWER,
                    alpha: float = ALPHA) -> int | None:
    """The fewest seeds per arm (both arms alike) at which the Welch test reaches ``target``
    power for ``delta``; None when no count up to MAX_SEEDS does (e.g. delta = 0)."""
    if delta == 0 or not np.isfinite(delta):
        return None
    if welch_power(delta, sd_a, sd_b, MAX_SEEDS, MAX_SEEDS, alpha) < target:
        return None
    lo, hi = 2, MAX_SEEDS
    while lo < hi:  # power grows with n
        mid = (lo + hi) // 2
        if welch_power(delta, sd_a, sd_b, mid, mid, alpha) >= target:
            hi = mid
        else:
            lo = mid + 1
    return lo


def detectable_shift(sd_a: float, sd_b: float, n_a: int, n_b: int, target: float = TARGET_POWER,
                     alpha: float = ALPHA) -> float:
    """The smallest mean shift (in the scores' units) the two-sided Welch t-test detects
    with ``target`` power at these seed counts and spreads: what a "no difference detected"
    at this design could have seen. NaN below 2 seeds an arm."""
    if n_a < 2 or n_b < 2 or not (np.isfinite(sd_a) and np.isfinite(sd_b)):
        return float("nan")
    se = math.sqrt(sd_a**2 / n_a + sd_b**2 / n_b)
    if se == 0:
        return 0.0
    hi = se
    while welch_power(hi, sd_a, sd_b, n_a, n_b, alpha) < target:  # power grows with the shift
        hi *= 2
    return float(brentq(lambda d: welch_power(d, sd_a, sd_b, n_a, n_b, alpha) - target, 0.0, hi, xtol=se * 1e-6))


def aggregate_power(gains: list[float], means_b: list[float], sds_a: list[float], sds_b: list[float],
                    n: int | list[tuple[int, int]], alpha: float = ALPHA) -> float:
    """Power of a two-sided z-test of the mean over environments of the relative change
    (A - B) / |B| to detect the mean paper gain; ``n`` seeds per arm everywhere, or the
    (n_A, n_B) of each environment."""
    pairs = [(n, n)] * len(gains) if isinstance(n, int) else n
    var = sum((sa**2 / na + sb**2 / nb) / mb**2 for sa, sb, mb, (na, nb)
              in zip(sds_a, sds_b, means_b, pairs, strict=True)) / len(gains) ** 2
    if var == 0:
        return 1.0
    z = abs(float(np.mean(gains))) / math.sqrt(var)
    crit = sps.norm.ppf(1 - alpha / 2)
    return float(sps.norm.sf(crit - z) + sps.norm.cdf(-crit - z))


def aggregate_seeds(gains: list[float], means_b: list[float], sds_a: list[float], sds_b: list[float],
                    target: float = TARGET_POWER) -> int | None:
    if not np.mean(gains) or aggregate_power(gains, means_b, sds_a, sds_b, MAX_SEEDS) < target:
        return None
    lo, hi = 2, MAX_SEEDS
    while lo < hi:
        mid = (lo + hi) // 2
        if aggregate_power(gains, means_b, sds_a, sds_b, mid) >= target:
            hi = mid
        else:
            lo = mid + 1
    return lo


# ----------------------------------------------------------------- the rule


def rule_power(means_b: list[float], deltas: list[float], sds_a: list[float], sds_b: list[float],
               n_a: list[int], n_b: list[int], sims: int = 1000, rule_reps: int = 2000,
               seed: int = 0, chunk: int = 50) -> float:
    """The share of simulated claims (normal seeds, A shifted by ``deltas``) the verdict's
    rule calls reproduced (or contradicted, for a negative paper gain): the verdict's
    stratified bootstrap of P(A > B), run for ``chunk`` simulated claims at once."""
    rng = np.random.default_rng(seed)
    positive = np.mean(deltas) >= 0
    tail = 100 * (1 - LEVEL) / 2
    hits = 0
    for start in range(0, sims, chunk):
        k = min(chunk, sims - start)
        draws = np.zeros((k, rule_reps))
        for m, d, sa, sb, na, nb in zip(means_b, deltas, sds_a, sds_b, n_a, n_b, strict=True):
            a = rng.normal(m + d, sa, (k, na))
            b = rng.normal(m, sb, (k, nb))
            xa = np.take_along_axis(a[:, None, :], rng.integers(0, na, (k, rule_reps, na)), axis=2)
            xb = np.take_along_axis(b[:, None, :], rng.integers(0, nb, (k, rule_reps, nb)), axis=2)
            diff = xa[:, :, :, None] - xb[:, :, None, :]
            draws += ((diff > 0).sum((2, 3)) + 0.5 * (diff == 0).sum((2, 3))) / (na * nb)
        draws /= len(means_b)
        lo, hi = np.percentile(draws, tail, axis=1), np.percentile(draws, 100 - tail, axis=1)
        hits += int((lo > 0.5).sum() if positive else (hi < 0.5).sum())
    return hits / sims


@lru_cache(maxsize=64)
def null_rate(n_a: int, n_b: int, n_envs: int = 1, reps: int = DEFAULT_REPS, trials: int = 2000,
              exact_max: int = 5000, seed: int = 0) -> float:
    """The share of claims the rule calls *reproduced* when A and B are one process (its
    false-positive rate; "contradicted" has the same rate by symmetry)."""
    ranks = np.arange(n_a + n_b, dtype=float)

    def split(pick: tuple[int, ...] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mask = np.zeros(n_a + n_b, bool)
        mask[list(pick)] = True
        return ranks[mask], ranks[~mask]

    rng = np.random.default_rng(seed)
    if n_envs == 1 and math.comb(n_a + n_b, n_a) <= exact_max:
        draws = [split(p) for p in itertools.combinations(range(n_a + n_b), n_a)]
        decided = [outcome(*stratified_poi([a], [b], rng, reps)[1:], True) == OUTCOMES[0] for a, b in draws]
        return float(np.mean(decided))
    decided = []
    for _ in range(trials):
        envs = [split(rng.choice(n_a + n_b, n_a, replace=False)) for _ in range(n_envs)]
        _, lo, hi = stratified_poi([a for a, _ in envs], [b for _, b in envs], rng, min(reps, 2000))
        decided.append(outcome(lo, hi, True) == OUTCOMES[0])
    return float(np.mean(decided))


def label(verdict_outcome: str, excluded: bool, power: float, too_few: tuple[int, int] | None = None) -> str:
    """The row's label in words (module docstring); ``too_few``: the seeds per arm of a row
    below the rule's minimum, which nothing decides."""
    if too_few is not None:
        return f"{LABELS[3]} (too few seeds: {too_few[0]} and {too_few[1]})"
    if verdict_outcome == OUTCOMES[0]:
        return LABELS[0]
    if verdict_outcome == OUTCOMES[2]:
        return LABELS[1]
    if excluded:
        return LABELS[2]
    return f"{LABELS[3]} (power {power:.2f})" if np.isfinite(power) else f"{LABELS[3]} (no paper gain to power)"


# ----------------------------------------------------------------- the verdict's rows


@dataclass(frozen=True)
class PaperGains:
    """Relative AS gains of the paper's Table 1, per (arm, arm, env)."""

    table: pd.DataFrame

    def gain(self, a: str, b: str, env: str, metric: str = "AS") -> float:
        def value(arm: str) -> float | None:
            algo, buffer = arm.split("-", 1)
            hit = self.table[(self.table["algo"] == algo) & (self.table["buffer"] == buffer)
                             & (self.table["env"] == env) & (self.table["metric"] == metric)]
            return float(hit["value"].iloc[0]) if len(hit) else None

        va, vb = value(a), value(b)
        if va is None or vb is None or vb == 0:
            return float("nan")
        return (va - vb) / abs(vb)


def annotate(verdict: pd.DataFrame, runs: pd.DataFrame, gains: PaperGains, metric: str = "AS",
             sims: int = 1000, rule_reps: int = 2000, change_reps: int = 10_000, seed: int = 0) -> pd.DataFrame:
    """The verdict's rows with the power columns and the label added (module docstring)."""
    out = []
    for _, row in verdict.iterrows():
        envs = ordered_envs(runs["env"].unique()) if row["scope"] == "all" else [row["scope"]]
        envs = [e for e in envs if {row["A"], row["B"]} <= set(runs[runs["env"] == e]["arm"])]
        a = [runs[(runs["env"] == e) & (runs["arm"] == row["A"])][metric].dropna().to_numpy(float) for e in envs]
        b = [runs[(runs["env"] == e) & (runs["arm"] == row["B"])][metric].dropna().to_numpy(float) for e in envs]
        g = [gains.gain(row["A"], row["B"], e, metric) for e in envs]
        mb = [float(x.mean()) for x in b]
        sa = [float(x.std(ddof=1)) if x.size > 1 else float("nan") for x in a]
        sb = [float(x.std(ddof=1)) if x.size > 1 else float("nan") for x in b]
        # the stream of erci.analysis.verdict.improvements: the same interval as Tables 2-3's
        change, c_lo, c_hi = stratified_relative_change(a, b, stream(seed, "change", metric, row["A"], row["B"], *envs),
                                                        change_reps)
        has_gain = bool(envs) and all(np.isfinite(g))
        paper = 100 * float(np.mean(g)) if has_gain else float("nan")
        extra: dict[str, object] = {"paper_gain_pct": paper, "change_pct": change, "change_lo": c_lo,
                                    "change_hi": c_hi}
        enough = bool(row.get("min_seeds_met", True))
        extra["paper_gain_outside"] = bool(enough and has_gain and np.isfinite(c_lo) and not (c_lo <= paper <= c_hi))
        if len(envs) == 1:
            d, lo, hi = welch_interval(a[0], b[0])
            extra.update({"welch_diff": d, "welch_lo": lo, "welch_hi": hi})
        else:
            extra.update({"welch_diff": float("nan"), "welch_lo": float("nan"), "welch_hi": float("nan")})
        if has_gain:
            deltas = [gi * abs(m) for gi, m in zip(g, mb, strict=True)]
            pairs = [(x.size, y.size) for x, y in zip(a, b, strict=True)]
            if len(envs) == 1:
                pw = welch_power(deltas[0], sa[0], sb[0], *pairs[0])
                n80 = seeds_for_power(deltas[0], sa[0], sb[0])
            else:
                pw = aggregate_power(g, mb, sa, sb, pairs)
                n80 = aggregate_seeds(g, mb, sa, sb)
            # below the rule's minimum it decides nothing: no power and no null rate to simulate
            pr = rule_power(mb, deltas, sa, sb, [p[0] for p in pairs], [p[1] for p in pairs], sims, rule_reps,
                            seed) if enough else 0.0
        else:
            pw, pr, n80 = float("nan"), float("nan"), None
        null = null_rate(int(row["seeds_A"]), int(row["seeds_B"]), len(envs)) if enough else 0.0
        extra.update({"power_welch": pw, "power_rule": pr, "seeds_80": n80 if n80 is not None else np.nan,
                      "null_rate": null})
        too_few = None if enough else (int(row["seeds_A"]), int(row["seeds_B"]))
        extra["label"] = label(row["outcome"], bool(extra["paper_gain_outside"]), pr, too_few)
        out.append({**row.to_dict(), **extra})
    return pd.DataFrame(out)


def could_see(annotated: pd.DataFrame, power: float = TARGET_POWER) -> pd.DataFrame:
    """The rows whose rule had at least ``power`` to see the paper's own gain."""
    return annotated[annotated["power_rule"].astype(float) >= power]


def summary(annotated: pd.DataFrame) -> str:
    """One sentence over the per-environment rows with a paper gain: how many could see it,
    how many exclude it, and the power of the rest (README, verdict.md)."""
    rows = annotated[(annotated["scope"] != "all") & np.isfinite(annotated["paper_gain_pct"].astype(float))]
    seen = could_see(rows)
    excluded = rows["paper_gain_outside"].astype(bool)
    both = int(excluded[seen.index].sum())
    decided = rows[rows["label"].isin(LABELS[:2])]
    rest = rows[rows["label"].str.startswith(LABELS[3])]
    text = (f"{len(seen)} of the {len(rows)} per-environment claim rows had at least "
            f"{TARGET_POWER * 100:.0f} % power to see the paper's own gain; the paper's gain lies outside our "
            f"interval in {int(excluded.sum())}")
    if len(seen):
        text += f" (those {both} among them)" if both == len(seen) else f" ({both} of those {len(seen)} among them)"
    if len(decided):
        text += f"; the rule decides {len(decided)}"
    if len(rest):
        p = rest["power_rule"].astype(float)
        text += f"; the other {len(rest)} are undecided, with power {p.min():.2f}–{p.max():.2f}"
    return text + "."
