"""erci.analysis.power (how much a verdict row could see) against statsmodels, scipy,
rliable and simulation."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from erci.analysis import power as P
from erci.analysis.stats import OUTCOMES, iqm, probability_of_improvement, stratified_poi


def test_welch_interval_is_statsmodels_unequal_variance_interval():
    from statsmodels.stats.weightstats import CompareMeans, DescrStatsW

    rng = np.random.default_rng(0)
    a, b = rng.normal(3, 2, 7), rng.normal(1, 0.5, 5)
    d, lo, hi = P.welch_interval(a, b)
    ref = CompareMeans(DescrStatsW(a), DescrStatsW(b)).tconfint_diff(usevar="unequal")
    assert d == pytest.approx(a.mean() - b.mean())
    assert (lo, hi) == pytest.approx(ref, rel=1e-10)


@pytest.mark.parametrize("n, effect", [(5, 0.8), (10, 0.5), (20, 1.2), (40, 0.3)])
def test_welch_power_equals_statsmodels_where_welch_is_students_t(n, effect):
    """Equal spreads and seed counts: Welch's df is 2(n - 1), the pooled t-test's."""
    from statsmodels.stats.power import TTestIndPower

    ref = TTestIndPower().power(effect_size=effect, nobs1=n, ratio=1.0, alpha=0.05)
    assert P.welch_power(effect * 3.0, 3.0, 3.0, n, n) == pytest.approx(ref, abs=1e-6)


def test_welch_power_matches_a_simulation_with_unequal_spreads():
    rng = np.random.default_rng(1)
    delta, sa, sb, na, nb, sims = 2.0, 2.5, 1.0, 6, 9, 3000
    hits = sum(sps.ttest_ind(rng.normal(delta, sa, na), rng.normal(0, sb, nb), equal_var=False).pvalue < 0.05
               for _ in range(sims))
    p = P.welch_power(delta, sa, sb, na, nb)
    assert hits / sims == pytest.approx(p, abs=3.5 * np.sqrt(p * (1 - p) / sims))


def test_welch_power_stays_finite_where_scipys_noncentral_t_fails():
    assert P.welch_power(1.0, 3.0, 3.0, 20_000, 20_000) == pytest.approx(1.0)
    assert P.welch_power(0.0, 1.0, 1.0, 20_000, 20_000) == pytest.approx(0.05, abs=1e-3)


def test_seeds_for_power_is_the_first_count_reaching_80_percent():
    n = P.seeds_for_power(1.0, 2.0, 1.5)
    assert P.welch_power(1.0, 2.0, 1.5, n, n) >= 0.8 > P.welch_power(1.0, 2.0, 1.5, n - 1, n - 1)
    assert P.seeds_for_power(0.0, 1.0, 1.0) is None


def test_null_rate_is_the_rules_exact_false_positive_rate():
    """Under the null every interleaving of 5 + 5 ranks is equally likely: the rate is the
    share of the 252 interleavings whose P(A > B) interval lies above 0.5."""
    rate = P.null_rate(5, 5)
    assert rate * 252 == pytest.approx(round(rate * 252))
    assert 0.03 < rate < 0.07  # scripts/rule_null_rate.py: 12 of 252 (4.8 %)
    # more seeds: a Monte Carlo estimate, still near the nominal 2.5 % a side
    assert P.null_rate(10, 10, 1, trials=400) < 0.08


def test_rule_power_is_the_null_rate_at_no_effect_and_one_at_a_huge_effect():
    at_null = P.rule_power([0.0], [0.0], [1.0], [1.0], [5], [5], sims=1500, rule_reps=2000)
    assert at_null == pytest.approx(P.null_rate(5, 5), abs=0.025)
    assert P.rule_power([0.0], [50.0], [1.0], [1.0], [5], [5], sims=100) == 1.0
    # a negative paper gain: the rule's power to contradict
    assert P.rule_power([0.0], [-50.0], [1.0], [1.0], [5], [5], sims=100) == 1.0


def test_rule_power_matches_the_verdicts_own_bootstrap_run_claim_by_claim():
    """The vectorised simulation against the verdict's stratified_poi, one claim at a time."""
    rng = np.random.default_rng(3)
    sims, hits = 600, 0
    for _ in range(sims):
        a, b = rng.normal(1.2, 1.0, 5), rng.normal(0.0, 1.0, 5)
        _, lo, _ = stratified_poi([a], [b], rng, 2000)
        hits += lo > 0.5
    vec = P.rule_power([0.0], [1.2], [1.0], [1.0], [5], [5], sims=sims, rule_reps=2000, seed=4)
    assert vec == pytest.approx(hits / sims, abs=0.08)


def test_labels():
    assert P.label(OUTCOMES[0], False, 0.1) == "reproduced"
    assert P.label(OUTCOMES[2], True, 0.9) == "contradicted"
    assert P.label(OUTCOMES[1], True, 0.2) == "the paper's gain excluded"
    assert P.label(OUTCOMES[1], False, 0.123) == "undecided (power 0.12)"
    assert P.label(OUTCOMES[1], False, float("nan")) == "undecided (no paper gain to power)"
    assert P.label(OUTCOMES[1], True, 0.9, too_few=(3, 4)) == "undecided (too few seeds: 3 and 4)"


def test_annotate_uses_the_papers_relative_gain_on_our_scale():
    gains = P.PaperGains(pd.DataFrame({"algo": ["td3", "td3"], "buffer": ["erci", "uniform"],
                                       "env": ["reacher"] * 2, "metric": ["AS"] * 2, "value": [-12.0, -15.0]}))
    assert gains.gain("td3-erci", "td3-uniform", "reacher") == pytest.approx(0.2)
    rng = np.random.default_rng(5)
    b, a = rng.normal(-10, 0.2, 5), rng.normal(-10, 0.2, 5)
    runs = pd.DataFrame({"env": "reacher", "arm": ["td3-erci"] * 5 + ["td3-uniform"] * 5,
                         "AS": np.concatenate([a, b])})
    verdict = pd.DataFrame([{"claim": "TD3-ERCI vs TD3", "A": "td3-erci", "B": "td3-uniform", "scope": "reacher",
                             "seeds_A": 5, "seeds_B": 5, "outcome": OUTCOMES[1]}])
    row = P.annotate(verdict, runs, gains, sims=200).iloc[0]
    assert row["paper_gain_pct"] == pytest.approx(20.0)
    delta = 0.2 * abs(b.mean())  # +2 on a spread of 0.2: seen with certainty, and excluded
    assert row["power_welch"] == pytest.approx(P.welch_power(delta, a.std(ddof=1), b.std(ddof=1), 5, 5))
    assert row["power_rule"] > 0.95 and bool(row["paper_gain_outside"])
    assert row["label"] == "the paper's gain excluded"
    text = P.summary(P.annotate(verdict, runs, gains, sims=200))
    assert "1 of the 1 per-environment claim rows had at least 80 % power" in text
    # three seeds per arm (an interim row of a registered count): the same clear gap, but a
    # bootstrap interval over three seeds excludes nothing, and the rule decides nothing
    few = runs[runs.groupby("arm").cumcount() < 3]
    row = P.annotate(verdict.assign(seeds_A=3, seeds_B=3, min_seeds_met=False), few, gains, sims=200).iloc[0]
    assert not np.isfinite(row["change_lo"]) or not row["change_lo"] <= 20.0 <= row["change_hi"]
    assert not bool(row["paper_gain_outside"]) and row["power_rule"] == 0.0 and row["null_rate"] == 0.0
    assert row["label"] == "undecided (too few seeds: 3 and 3)"


# --- the verdict's statistics against the field's libraries ---------------------------------


def test_iqm_and_probability_of_improvement_agree_with_rliable():
    """rliable.metrics (Agarwal et al. 2021): the same IQM and the same P(X > Y) with ties 1/2.
    rliable.library (its stratified bootstrap) does not import here: it needs arch < 8, and
    arch 7.2 fails on import under the pinned pandas 3 (docs/results-paper.md); the bootstrap
    is checked against scipy.stats.bootstrap below instead."""
    metrics = pytest.importorskip("rliable.metrics")
    rng = np.random.default_rng(6)
    for n in (4, 5, 8, 13):
        x = rng.normal(size=n)
        assert iqm(x) == pytest.approx(metrics.aggregate_iqm(x[:, None]))
    a, b = rng.normal(0.3, 1, (5, 3)), rng.normal(0, 1, (5, 3))
    b[0, 0] = a[0, 0]  # a tie counts 1/2 in both
    ours = np.mean([probability_of_improvement(a[:, j], b[:, j]) for j in range(3)])  # the verdict's mean over envs
    assert ours == pytest.approx(metrics.probability_of_improvement(a, b))
    assert stratified_poi(list(a.T), list(b.T), rng, 10)[0] == pytest.approx(ours)


def test_stratified_bootstrap_interval_agrees_with_scipy_bootstrap():
    """One environment: our percentile interval of P(A > B) and scipy's percentile bootstrap
    of the same statistic, each arm resampled independently."""
    rng = np.random.default_rng(7)
    a, b = rng.normal(0.8, 1, 6), rng.normal(0, 1, 6)
    _, lo, hi = stratified_poi([a], [b], np.random.default_rng(8), 20_000)
    ref = sps.bootstrap((a, b), lambda x, y, axis=-1: np.mean(x[..., :, None] > y[..., None, :], axis=(-2, -1)),
                        n_resamples=20_000, method="percentile", paired=False, vectorized=True,
                        random_state=np.random.default_rng(9)).confidence_interval
    assert (lo, hi) == pytest.approx((ref.low, ref.high), abs=0.03)


@pytest.mark.parametrize("n", [3, 5, 10])
def test_detectable_shift_inverts_the_welch_power_and_equals_statsmodels(n):
    from statsmodels.stats.power import TTestIndPower

    from erci.analysis.power import detectable_shift, welch_power

    d = detectable_shift(2.0, 2.0, n, n)
    assert welch_power(d, 2.0, 2.0, n, n) == pytest.approx(0.8, abs=1e-6)
    # equal spreads and counts: Welch's test is Student's, and Cohen's d is the shift over the sd
    effect = TTestIndPower().solve_power(effect_size=None, nobs1=n, alpha=0.05, power=0.8, ratio=1.0)
    assert d / 2.0 == pytest.approx(effect, rel=1e-4)
    # a wider arm or fewer seeds of one arm needs a larger shift
    assert detectable_shift(4.0, 2.0, n, n) > d and detectable_shift(2.0, 2.0, n, 2) > d
    assert np.isnan(detectable_shift(2.0, 2.0, 1, n))
