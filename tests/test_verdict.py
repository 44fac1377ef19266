"""The verdict's statistics against hand-computed values and exact small cases, and its
CLI end to end on run directories written here and on the committed reference runs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.stats
import yaml

from erci.analysis import verdict as V

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------- P(A > B)


# the bootstrap and the power simulation at sizes that keep these tests quick
FAST = ["--reps", "500", "--power-sims", "100"]

def test_poi_hand_computed():
    # pairs (a, b): 1<2 twice (0), 2=2 twice (1/2 each), 3>2 twice (1 each): (0 + 1 + 2) / 6
    assert V.probability_of_improvement(np.array([1, 2, 3]), np.array([2, 2])) == pytest.approx(0.5)
    assert V.probability_of_improvement(np.array([3, 4]), np.array([1, 2])) == 1.0
    assert V.probability_of_improvement(np.array([1, 2]), np.array([3, 4])) == 0.0
    assert V.probability_of_improvement(np.array([5.0, 5.0]), np.array([5.0, 5.0])) == 0.5
    # 4 > 3 and 4 > 1, 2 > 1, 2 < 3: 3 of 4 pairs
    assert V.probability_of_improvement(np.array([2, 4]), np.array([1, 3])) == 0.75


def test_poi_is_mann_whitney_u_over_nm():
    rng = np.random.default_rng(3)
    for n, m in [(2, 3), (5, 5), (7, 4)]:
        a = np.round(rng.normal(size=n), 1)  # rounded: ties happen
        b = np.round(rng.normal(size=m), 1)
        u = scipy.stats.mannwhitneyu(a, b, alternative="greater").statistic
        assert V.probability_of_improvement(a, b) == pytest.approx(u / (n * m))


def test_poi_complement():
    rng = np.random.default_rng(4)
    a, b = np.round(rng.normal(size=6), 1), np.round(rng.normal(size=4), 1)
    assert V.probability_of_improvement(a, b) + V.probability_of_improvement(b, a) == pytest.approx(1.0)


def test_poi_needs_scores():
    with pytest.raises(ValueError):
        V.probability_of_improvement(np.array([]), np.array([1.0]))


# ---------------------------------------------------------------- IQM


def test_iqm_hand_computed():
    assert V.iqm(np.arange(1, 9)) == pytest.approx(4.5)  # drop 1, 2 and 7, 8
    assert V.iqm(np.array([10, 1, 2, 3, 100])) == pytest.approx(5.0)  # drop 1 and 100: (2 + 3 + 10) / 3
    assert V.iqm(np.array([1.0, 7.0, 4.0])) == pytest.approx(4.0)  # N = 3: nothing dropped


def test_iqm_is_scipy_trim_mean():
    rng = np.random.default_rng(5)
    for n in range(1, 21):
        x = rng.normal(size=n)
        assert V.iqm(x) == pytest.approx(scipy.stats.trim_mean(x, 0.25))


# ---------------------------------------------------------------- stratified bootstrap


def test_poi_bootstrap_exact_distribution():
    # A = {0, 1}, B = {0.5}: the four equally likely resamples of A give P = 0, 1/2, 1/2, 1
    _, draws = V.poi_draws([np.array([0.0, 1.0])], [np.array([0.5])], np.random.default_rng(0), 40_000)
    values, counts = np.unique(draws, return_counts=True)
    assert values.tolist() == [0.0, 0.5, 1.0]
    assert counts / counts.sum() == pytest.approx([0.25, 0.5, 0.25], abs=0.01)
    point, lo, hi = V.stratified_poi([np.array([0.0, 1.0])], [np.array([0.5])], np.random.default_rng(0), 40_000)
    assert (point, lo, hi) == (0.5, 0.0, 1.0)


def test_poi_bootstrap_resamples_within_environments():
    # A wins every pair in env 1 and loses every pair in env 2: any within-environment
    # resample gives exactly (1 + 0) / 2; pooling the environments would not.
    a = [np.array([10.0, 11.0, 12.0]), np.array([0.0, 1.0, 2.0])]
    b = [np.array([0.0, 1.0]), np.array([10.0, 11.0])]
    point, draws = V.poi_draws(a, b, np.random.default_rng(1), 5000)
    assert point == 0.5 and np.all(draws == 0.5)


def test_poi_all_better_gives_degenerate_interval():
    point, lo, hi = V.stratified_poi([np.array([3.0, 4.0])], [np.array([1.0, 2.0])], np.random.default_rng(0), 2000)
    assert (point, lo, hi) == (1.0, 1.0, 1.0)


def test_iqm_bootstrap():
    # one run per environment: every resample is the data itself
    point, draws = V.stratified_iqm([np.array([1.0]), np.array([3.0]), np.array([2.0])], np.random.default_rng(0), 500)
    assert point == pytest.approx(2.0) and np.allclose(draws, 2.0)
    # one environment of two runs, IQM of 2 = their mean: resamples {0,0}, {0,1}, {1,0}, {1,1}
    point, draws = V.stratified_iqm([np.array([0.0, 1.0])], np.random.default_rng(0), 40_000)
    values, counts = np.unique(draws, return_counts=True)
    assert point == 0.5 and values.tolist() == [0.0, 0.5, 1.0]
    assert counts / counts.sum() == pytest.approx([0.25, 0.5, 0.25], abs=0.01)


def test_relative_change_hand_computed():
    # env 1: mean 3 vs 2 -> +50 %; env 2: 1 vs 2 -> -50 %; mean 0
    a, b = [np.array([2.0, 4.0]), np.array([1.0])], [np.array([1.0, 3.0]), np.array([2.0])]
    est, lo, hi = V.stratified_relative_change(a, b, np.random.default_rng(0), 20_000)
    assert est == pytest.approx(0.0)
    # env 1 resampled: A mean in {2, 3, 4}, B mean in {1, 2, 3}; its extremes are
    # (4 - 1) / 1 = +300 % and (2 - 3) / 3 = -33 %, each with probability 1/16
    assert lo == pytest.approx((-100 / 3 - 50) / 2, abs=1e-9)
    assert hi == pytest.approx((300 - 50) / 2, abs=1e-9)


def test_relative_change_skips_zero_base():
    est, _, _ = V.stratified_relative_change([np.array([1.0]), np.array([3.0])], [np.array([0.0]), np.array([2.0])],
                                             np.random.default_rng(0), 100)
    assert est == pytest.approx(50.0)


# ---------------------------------------------------------------- wording rule


@pytest.mark.parametrize(("lo", "hi", "enough", "want"), [
    (0.55, 0.9, True, "reproduced"), (0.1, 0.45, True, "contradicted"), (0.4, 0.7, True,
                                                                            "not reproduced at this scale"),
    (0.5, 0.9, True, "not reproduced at this scale"),  # touching 0.5 is not above it
    (0.6, 1.0, False, "not reproduced at this scale"), (0.0, 0.2, False, "not reproduced at this scale"),
])
def test_outcome_rule(lo, hi, enough, want):
    assert V.outcome(lo, hi, enough) == want


# ---------------------------------------------------------------- the CLI on written runs


def _write_run(root: Path, env: str, arm: str, seed: int, returns: list[float], starts: int, length: int = 10,
               profile: str = "paper"):
    d = root / profile / env / arm / f"seed_{seed}"
    d.mkdir(parents=True)
    steps = np.arange(1, len(returns) + 1) * length
    pd.DataFrame({"episode": range(len(returns)), "env_steps": steps, "return": returns,
                  "length": length, "wall_time": 0.0}).to_csv(d / "episodes.csv", index=False)
    (d / "config.yaml").write_text(yaml.safe_dump({"config": {"env": {"name": env, "learning_starts": starts}}}))
    (d / "summary.json").write_text(json.dumps({"episodes": len(returns)}))


def _synthetic(root: Path) -> None:
    # Two warm-up episodes (20 steps at 10 per episode) of return 0 in every run; then
    # TD3-ERCI at 10 + seed, TD3 at 5 + seed / 10, the placebo equal to ERCI, DDPG-ERCI
    # below DDPG. Each run has 20 episodes.
    for env in ("reacher", "humanoid"):
        for s in range(5):
            def run(level: float) -> list[float]:
                return [0.0, 0.0] + [level] * 18
            _write_run(root, env, "td3-erci", s, run(10 + s), 20)
            _write_run(root, env, "td3-erci_placebo", s, run(10 + s), 20)
            _write_run(root, env, "td3-uniform", s, run(5 + s / 10), 20)
            _write_run(root, env, "ddpg-erci", s, run(1 + s / 10), 20)
            _write_run(root, env, "ddpg-uniform", s, run(4 + s / 10), 20)
    _write_run(root, "reacher", "td3-per", 0, [0.0, 0.0] + [1.0] * 18, 20)
    d = root / "paper" / "reacher" / "td3-perci" / "seed_0"  # unfinished: left out
    _write_run(root, "reacher", "td3-perci", 0, [9.0] * 20, 20)
    (d / "summary.json").unlink()


def test_cli_verdicts_on_written_runs(tmp_path, capsys):
    _synthetic(tmp_path)
    out = tmp_path / "out"
    assert V.main(["--runs", str(tmp_path / "paper"), "--out", str(out), "--reps", "2000", "--power-sims", "100"]) == 0
    v = pd.read_csv(out / "verdict.csv")
    agg = v[v["scope"] == "all"].set_index("claim")
    assert agg.loc["TD3-ERCI vs TD3", "outcome"] == "reproduced"
    assert agg.loc["TD3-ERCI vs TD3", "poi"] == 1.0 and agg.loc["TD3-ERCI vs TD3", "n_envs"] == 2
    assert agg.loc["DDPG-ERCI vs DDPG", "outcome"] == "contradicted"
    # identical scores: P = 1/2, and the arms' independent resamples spread around it
    plac = agg.loc["TD3-ERCI vs TD3-ERCI placebo"]
    assert plac["poi"] == 0.5 and plac["poi_lo"] < 0.5 < plac["poi_hi"]
    assert plac["outcome"] == "not reproduced at this scale"
    # one finished seed per arm (td3-perci's run is unfinished): no claim can be made
    assert "TD3-PERCI vs TD3-PER" not in set(v["claim"])
    # normalisation: random = the warm-up episodes' mean (0), best = the best AS
    norms = pd.read_csv(out / "normalisation.csv").set_index("env")
    best = (2 * 0 + 18 * 14) / 20
    assert norms.loc["reacher", "random"] == 0.0 and norms.loc["reacher", "best"] == pytest.approx(best)
    assert norms.loc["reacher", "random_source"] == "random warm-up episodes (n=52)"
    erci_as = np.array([18 * (10 + s) / 20 for s in range(5)])
    assert agg.loc["TD3-ERCI vs TD3", "iqm_A"] == pytest.approx(V.iqm(np.r_[erci_as, erci_as] / best))
    text = capsys.readouterr().out
    assert "TD3-ERCI vs TD3 (AS, 2 environment(s), 5 seeds per arm and environment): reproduced" in text
    assert (out / "verdict.md").read_text().count("\n- ") == 3
    assert sorted(p.name for p in out.glob("verdict_curves_*.png")) == ["verdict_curves_humanoid.png",
                                                                         "verdict_curves_reacher.png"]
    impr = pd.read_csv(out / "improvements.csv").set_index("claim")
    base = np.mean([18 * (5 + s / 10) / 20 for s in range(5)])
    want = np.mean([100 * (np.mean(erci_as) - m) / m for m in [base] * 2])
    assert impr.loc["TD3-ERCI vs TD3", "AS"] == pytest.approx(want)
    assert impr.loc["TD3-ERCI vs TD3", "AS_lo"] <= want <= impr.loc["TD3-ERCI vs TD3", "AS_hi"]


def test_cli_min_seeds_blocks_a_verdict(tmp_path, capsys):
    _synthetic(tmp_path)
    (tmp_path / "paper" / "notes").mkdir()
    (tmp_path / "paper" / "notes" / "episodes.csv").write_text("episode,env_steps,return\n0,1,1.0\n")
    (tmp_path / "paper" / "notes" / "summary.json").write_text("{}")
    out = tmp_path / "out"
    V.main(["--runs", str(tmp_path / "paper"), "--out", str(out), *FAST, "--min-seeds", "6", "--no-figures"])
    v = pd.read_csv(out / "verdict.csv")
    assert set(v["outcome"]) == {"not reproduced at this scale"}
    assert not list(out.glob("*.png"))
    assert "skipping" in capsys.readouterr().err  # the stray episodes.csv is not a run


def test_cli_placebo_name_is_a_parameter(tmp_path):
    _synthetic(tmp_path)
    src = tmp_path / "paper" / "reacher" / "td3-erci_placebo"
    src.rename(src.with_name("td3-erci_flat"))  # the flat control in the placebo's place
    out = tmp_path / "out"
    V.main(["--runs", str(tmp_path / "paper"), "--out", str(out), *FAST, "--placebo", "erci_flat",
            "--no-figures"])
    v = pd.read_csv(out / "verdict.csv")
    rows = v[v["claim"] == "TD3-ERCI vs TD3-ERCI flat"]  # the claim is named after the control
    assert rows["scope"].tolist() == ["reacher", "all"] and set(rows["B"]) == {"td3-erci_flat"}


def test_cli_bad_input(tmp_path):
    with pytest.raises(SystemExit, match="no such directory"):
        V.main(["--runs", str(tmp_path / "nope"), "--out", str(tmp_path / "o")])
    _synthetic(tmp_path / "two")
    _write_run(tmp_path / "two", "reacher", "td3-erci", 0, [1.0] * 20, 20, profile="quick")
    with pytest.raises(SystemExit, match="several profiles"):
        V.main(["--runs", str(tmp_path / "two"), "--out", str(tmp_path / "o")])
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit, match="no finished runs"):
        V.main(["--runs", str(tmp_path / "empty"), "--out", str(tmp_path / "o")])


def test_cli_on_the_committed_quick_runs(tmp_path):
    # the reference quick grid has 2 seeds per cell: every verdict must say so
    runs = ROOT / "results" / "reference" / "raw" / "quick"
    if not runs.is_dir():
        pytest.skip("no committed quick runs")
    out = tmp_path / "out"
    V.main(["--runs", str(runs), "--out", str(out), *FAST, "--no-figures"])
    v = pd.read_csv(out / "verdict.csv")
    agg = v[v["scope"] == "all"]
    assert len(agg) == 4 and (agg["n_envs"] == 5).all() and (agg["seeds_A"] == 2).all()
    assert set(v["outcome"]) == {"not reproduced at this scale"}
    assert v["poi"].between(0, 1).all() and (v["poi_lo"] <= v["poi"]).all() and (v["poi"] <= v["poi_hi"]).all()
    # 2 seeds are below the rule's minimum: no row is decided, none excludes the paper's gain
    # (a bootstrap interval over 2 seeds is too narrow to), and each says why
    claimed = v[v["paper_gain_pct"].notna()]
    assert len(claimed) and (claimed["label"] == "undecided (too few seeds: 2 and 2)").all()
    assert not claimed["paper_gain_outside"].any()
    assert (claimed["null_rate"] == 0).all() and (claimed["power_rule"] == 0).all()


def test_curve_band_is_the_range_below_the_minimum_seed_count():
    from erci.analysis.verdict_plots import curve_range

    runs = [np.array([1.0, 2.0, 3.0]), np.array([3.0, 0.0, 5.0, 9.0])]
    mean, lo, hi = curve_range(runs)  # cut to the shortest run
    np.testing.assert_array_equal(mean, [2.0, 1.0, 4.0])
    np.testing.assert_array_equal(lo, [1.0, 0.0, 3.0])
    np.testing.assert_array_equal(hi, [3.0, 2.0, 5.0])


def test_cli_envs_option_leaves_out_an_unfinished_environment(tmp_path, capsys):
    """The verdict over the complete environments while another one's sweep runs: --envs
    gives the same verdict as a run root holding only those environments."""
    _synthetic(tmp_path)
    # humanoid's sweep half done: its ERCI runs would flip the aggregate if they counted
    for s in range(5):
        (tmp_path / "paper" / "humanoid" / "td3-erci" / f"seed_{s}").rename(
            tmp_path / "paper" / "humanoid" / "td3-erci" / f"old_{s}")
    _write_run(tmp_path, "humanoid", "td3-erci", 0, [0.0, 0.0] + [-50.0] * 18, 20)
    out = tmp_path / "out"
    assert V.main(["--runs", str(tmp_path / "paper"), "--out", str(out), *FAST,
                   "--envs", "reacher"]) == 0
    v = pd.read_csv(out / "verdict.csv")
    assert set(v["scope"]) == {"reacher", "all"}
    agg = v[v["scope"] == "all"].set_index("claim")
    assert agg.loc["TD3-ERCI vs TD3", "n_envs"] == 1 and agg.loc["TD3-ERCI vs TD3", "outcome"] == "reproduced"
    assert sorted(p.name for p in out.glob("verdict_curves_*.png")) == ["verdict_curves_reacher.png"]
    norms = pd.read_csv(out / "normalisation.csv")
    assert norms["env"].tolist() == ["reacher"]
    # the same numbers as from a root with reacher alone
    alone = tmp_path / "alone"
    alone.mkdir()
    (tmp_path / "paper").rename(alone / "paper")
    (alone / "paper" / "humanoid").rename(tmp_path / "humanoid_elsewhere")
    assert V.main(["--runs", str(alone / "paper"), "--out", str(tmp_path / "out2"), *FAST,
                   "--no-figures"]) == 0
    assert (out / "verdict.csv").read_text() == (tmp_path / "out2" / "verdict.csv").read_text()
    # without --envs the half-done humanoid would enter the aggregate
    (tmp_path / "humanoid_elsewhere").rename(alone / "paper" / "humanoid")
    V.main(["--runs", str(alone / "paper"), "--out", str(tmp_path / "out3"), *FAST, "--no-figures"])
    assert "humanoid" in set(pd.read_csv(tmp_path / "out3" / "verdict.csv")["scope"])
    with pytest.raises(SystemExit):
        V.main(["--runs", str(alone / "paper"), "--out", str(tmp_path / "o4"), "--envs", "hopper"])
    assert "unknown environment(s) hopper" in capsys.readouterr().err


def test_an_interval_depends_only_on_its_own_runs():
    """Each (statistic, arms, environments) draws its own bootstrap stream: a claim's row is
    the same whichever other claims are computed beside it and in whichever order, and a
    one-environment 'all' row equals that environment's row; the verdict's AS change equals
    Tables 2-3's improvements interval."""
    runs, norms = V.load_runs(ROOT / "results" / "reference" / "raw" / "paper" / "reacher")
    claims = V.claims()
    every = V.evaluate(runs, norms, claims, reps=500)
    alone = V.evaluate(runs, norms, claims[3:4], reps=500)
    backwards = V.evaluate(runs, norms, claims[::-1], reps=500)
    cols = ["poi", "poi_lo", "poi_hi", "iqm_diff_lo", "iqm_diff_hi"]
    key = ["claim", "scope"]
    pd.testing.assert_frame_equal(every[every["claim"] == claims[3].name][key + cols].reset_index(drop=True),
                                  alone[key + cols].reset_index(drop=True))
    pd.testing.assert_frame_equal(every.sort_values(key)[key + cols].reset_index(drop=True),
                                  backwards.sort_values(key)[key + cols].reset_index(drop=True))
    env, agg = every[every["scope"] == "reacher"], every[every["scope"] == "all"]
    assert np.array_equal(env[cols].to_numpy(), agg[cols].to_numpy())
    impr = V.improvements(runs, claims, reps=500)
    from erci.analysis.power import PaperGains, annotate
    from erci.analysis.tables import load_paper_table1

    ann = annotate(env.head(2), runs, PaperGains(load_paper_table1()), sims=20, rule_reps=200, change_reps=500)
    for _, r in ann.iterrows():
        i = impr[impr["claim"] == r["claim"]].iloc[0]
        assert (r["change_lo"], r["change_hi"]) == (i["AS_lo"], i["AS_hi"])


def test_tables_2_3_seed_interval_is_the_verdicts_improvements_interval():
    """Table 2/3's seed interval and improvements.csv's are one bootstrap (one stream)."""
    from erci.analysis.runs import run_metrics
    from erci.analysis.table1 import PAIRS_T2, PAIRS_T3, seed_spread

    root = ROOT / "results" / "reference" / "raw" / "paper" / "reacher"
    spread = pd.concat([seed_spread(run_metrics(root), PAIRS_T2, reps=500),
                        seed_spread(run_metrics(root), PAIRS_T3, reps=500)]).set_index("model")
    runs, _ = V.load_runs(root)
    impr = V.improvements(runs, V.claims(), reps=500)
    for _, i in impr[~impr["claim"].str.contains("placebo")].iterrows():
        model = i["claim"].split(" vs ")[0]
        for m in ("AS", "BS", "SAS", "ACS"):
            assert (spread.loc[model, f"{m}_lo"], spread.loc[model, f"{m}_hi"]) == (i[f"{m}_lo"], i[f"{m}_hi"])
