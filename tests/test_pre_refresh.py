"""erci.analysis.pre_refresh: the window before ERCI's first non-uniform weights."""

from __future__ import annotations

import json

import pandas as pd
import pytest
import yaml

from erci.analysis import pre_refresh as prc
from tests.conftest import ROOT

STEPS = [2, 4, 6, 8, 10, 12]  # every episode 2 env steps long


def _run(root, model: str, seed: int, returns: list[float], records: list[dict] | None = None,
         finished: bool = True, temp_capacity: int = 3, profile: str = "paper") -> None:
    run = root / profile / "highway" / model / f"seed_{seed}"
    run.mkdir(parents=True)
    pd.DataFrame({"episode": range(len(returns)), "env_steps": STEPS[:len(returns)],
                  "return": returns}).to_csv(run / "episodes.csv", index=False)
    (run / "config.yaml").write_text(yaml.safe_dump({"config": {"buffer": {"temp_capacity": temp_capacity}}}))
    if records is not None:
        (run / "causal_records.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    if finished:
        (run / "summary.json").write_text("{}")


# temp_capacity 3: analysis k runs at env step 3(k+1), in episode 1 (mid), 2 (its last step), 4 (mid)
RECORDS = [{"refresh": 0, "episode_ids": [0, 1]},  # fell back: no strengths
           {"refresh": 1, "episode_ids": [1, 2], "weight_strength": {"0": 0.0, "1": 0.0}},  # uniform again
           {"refresh": 2, "episode_ids": [3, 4], "weight_strength": {"0": 0.0, "1": -0.7}}]


def test_windows_start_at_the_first_non_zero_strengths(tmp_path):
    _run(tmp_path, "td3-uniform", 0, [1, 1, 1, 1, 4, 4])
    _run(tmp_path, "td3-erci", 0, [2, 2, 2, 2, 2, 2], RECORDS)
    _run(tmp_path, "td3-erci_placebo", 0, [2, 2, 2, 2, 2, 2], RECORDS, finished=False)  # still running: left out
    _run(tmp_path, "td3-erci", 1, [2, 2, 2, 2, 2, 2], RECORDS)  # no uniform run of seed 1: left out
    _run(tmp_path, "td3-uniform", 2, [1, 1, 1, 1], finished=False)  # its uniform run still running: left out
    _run(tmp_path, "td3-erci", 2, [2, 2, 2, 2, 2, 2], RECORDS)
    _run(tmp_path, "td3-perci", 0, [2, 2, 2, 2, 2, 2], RECORDS)  # no uniform window: left out
    # the flat control's records: the analyses' TSCF strengths kept, its weights' all 0
    flat = [{**r, "tscf_strength": r["weight_strength"], "weight_strength": dict.fromkeys(r["weight_strength"], 0.0)}
            if "weight_strength" in r else r for r in RECORDS]
    _run(tmp_path / "controls", "td3-erci_flat", 0, [3, 3, 3, 3, 3, 3], flat)  # where ERCI would weight: its window
    # another profile's runs of the same env, model and seed stay apart from these
    _run(tmp_path, "td3-uniform", 0, [9, 9, 9, 9, 9, 9], profile="quick")
    _run(tmp_path, "td3-erci", 0, [3, 3, 3, 3, 3, 3], RECORDS, profile="quick")
    with pytest.raises(prc.PreRefreshError, match="the same run in two trees"):
        prc.windows(tmp_path, tmp_path / "paper")
    df = prc.windows(tmp_path / "paper", tmp_path / "quick", tmp_path / "controls")
    assert df[["profile", "model", "seed", "start", "pre", "pre_base", "post", "post_base"]].values.tolist() == \
        [["paper", "TD3-ERCI", 0, 4, 2.0, 1.0, 2.0, 4.0], ["paper", "TD3-ERCI-flat", 0, 4, 3.0, 1.0, 3.0, 4.0],
         ["quick", "TD3-ERCI", 0, 4, 3.0, 9.0, 3.0, 9.0]]
    s = prc.summary(df).iloc[0]
    assert (s["profile"], s["before: change %"], s["before: seeds above"], s["after: change %"],
            s["after: seeds above"]) == ("paper", 100.0, "1/1", -50.0, "0/1")
    assert pd.isna(s["gap before, % of the run's"])  # +4 before, -4 after: no share of one whole
    whole = prc.whole_runs(df, reps=200).set_index(["profile", "A", "B"])
    # whole-run AS: ERCI 2, uniform 2 (four 1s and two 4s), flat 3
    assert whole.loc[("paper", "TD3-ERCI", "uniform"), "P(A > B)"] == "0.50 [0.50, 0.50]"
    assert whole.loc[("paper", "TD3-ERCI-flat", "uniform"), "AS change %"] == "+50.0 [+50.0, +50.0]"
    assert whole.loc[("paper", "TD3-ERCI", "TD3-ERCI-flat"), "AS change %"] == "-33.3 [-33.3, -33.3]"
    assert ("quick", "TD3-ERCI", "TD3-ERCI-flat") not in whole.index  # no flat run in that profile
    # a deficit of 1 per episode over 4 episodes before and 3 per episode over 2 after: 4 of 10
    g = pd.DataFrame({"pre": [1.0], "pre_base": [2.0], "start": [4], "post": [1.0], "post_base": [4.0],
                      "n_post": [2]})
    assert prc.share_before(g) == pytest.approx(40.0)


def test_a_flat_control_takes_its_window_from_its_own_analyses(tmp_path):
    # no ERCI run of its seed, and its first analysis found no TSCF strength: its window ends
    # at its second (episode 4), where an ERCI run with these analyses would first weight
    flat = [{"refresh": 0, "episode_ids": [0, 1], "tscf_strength": {"0": 0.0}, "weight_strength": {"0": 0.0}},
            {"refresh": 1, "episode_ids": [1, 2], "tscf_strength": {"0": 0.0}, "weight_strength": {"0": 0.0}},
            {"refresh": 2, "episode_ids": [3, 4], "tscf_strength": {"0": 1.3}, "weight_strength": {"0": 0.0}}]
    _run(tmp_path, "td3-uniform", 7, [1, 1, 1, 1, 4, 4])
    _run(tmp_path, "td3-erci_flat", 7, [0, 2, 2, 2, 2, 5], flat)
    df = prc.windows(tmp_path)
    assert df[["model", "seed", "start", "pre", "pre_base", "post", "post_base"]].values.tolist() == \
        [["TD3-ERCI-flat", 7, 4, 1.5, 1.0, 3.5, 4.0]]
    # 1 seed above before the window's end and 1 below after: a sign test cannot tell either
    s = prc.summary(df).iloc[0]
    assert (s["before: seeds above"], s["before: sign p"], s["after: sign p"]) == ("1/1", 1.0, 1.0)


def test_the_sign_test_counts_seeds_above_and_below_leaving_ties_out():
    above, below = pd.Series([2.0, 2.0, 2.0, 2.0, 2.0, 1.0]), pd.Series([1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    assert prc.sign_test(above, below) == pytest.approx(2 / 32)  # 5 of 5 (a tie left out): 2 * 0.5^5
    assert prc.sign_test(below, above) == pytest.approx(2 / 32)
    assert prc.sign_test(below, below) == 1.0
    ten = pd.Series([0.0] * 9 + [2.0])  # 1 of 10 above: 2 * 11 / 1024
    assert prc.sign_test(ten, pd.Series([1.0] * 10)) == pytest.approx(22 / 1024)


def test_the_committed_flat_controls_window_is_their_erci_runs_bit_for_bit(tmp_path):
    # the flat control equals the ERCI run of its seed until ERCI's first weights: the window
    # read from its own analyses is the one read from ERCI's weights, for every committed seed
    ref = ROOT / "results" / "reference"
    df = prc.windows(ref / "raw" / "paper" / "highway", ref / "controls" / "raw" / "paper" / "highway")
    starts = df.pivot_table(index=["algo", "seed"], columns="model", values="start")
    for algo in ("DDPG", "TD3"):
        pair = starts[[f"{algo}-ERCI", f"{algo}-ERCI-flat"]].dropna()
        assert len(pair) == 5 and (pair[f"{algo}-ERCI"] == pair[f"{algo}-ERCI-flat"]).all()
    pre = df.set_index(["model", "seed"])["pre"]
    for seed in range(5):  # bit for bit through the window: the same mean return before it
        assert pre[("TD3-ERCI", seed)] == pre[("TD3-ERCI-flat", seed)]


def test_weights_from_an_episodes_last_step_start_with_the_next_episode(tmp_path):
    records = [{"refresh": 0, "episode_ids": [0, 1], "weight_strength": [0.4]}]  # step 4 = episode 1's last
    _run(tmp_path, "ddpg-erci", 0, [2, 2, 2, 2], records, temp_capacity=4)
    steps = pd.Series(STEPS[:4], index=range(4))
    path = tmp_path / "paper" / "highway" / "ddpg-erci" / "seed_0" / "causal_records.jsonl"
    assert prc.first_weighted_episode(path, steps, 4) == 2
    # buffer.analyse_warmup=false: the temporary buffer started after 2 warm-up steps
    assert prc.first_weighted_episode(path, steps, 2, temp_start=2) == 2
    # a record whose step is not in the episode it names: refused, naming the file and line
    with pytest.raises(prc.PreRefreshError,
                       match=r"causal_records.jsonl:1: analysis 0 at env step 6 is not in episode 1"):
        prc.first_weighted_episode(path, steps, 6)


def test_a_run_that_never_weights_is_left_out(tmp_path):
    _run(tmp_path, "ddpg-uniform", 0, [1, 1])
    _run(tmp_path, "ddpg-erci", 0, [2, 2], [{"refresh": 0, "episode_ids": [0, 1], "weight_strength": [0.0]}])
    with pytest.raises(prc.PreRefreshError, match="no finished ERCI / placebo / flat run"):
        prc.windows(tmp_path)


def test_whole_run_intervals_are_the_verdicts_for_the_same_comparison():
    # the committed Highway runs: the control window's whole-run rows draw from the verdict's
    # named streams, so TD3-ERCI vs uniform gives the verdict's P(A > B) and AS change exactly
    from erci.analysis.verdict import Claim, evaluate, improvements, load_runs

    raw = ROOT / "results" / "reference" / "raw" / "paper"
    whole = prc.whole_runs(prc.windows(raw / "highway"), reps=300).set_index(["A", "B"])
    runs, norms = load_runs(raw, envs=["highway"])
    claim = [Claim("TD3-ERCI vs TD3", "td3-erci", "td3-uniform")]
    v = evaluate(runs, norms, claim, reps=300).set_index("scope").loc["highway"]
    c = improvements(runs, claim, reps=300).iloc[0]
    assert whole.loc[("TD3-ERCI", "uniform"), "P(A > B)"] == f"{v.poi:.2f} [{v.poi_lo:.2f}, {v.poi_hi:.2f}]"
    assert whole.loc[("TD3-ERCI", "uniform"), "AS change %"] == f"{c.AS:+.1f} [{c.AS_lo:+.1f}, {c.AS_hi:+.1f}]"


def test_the_committed_control_windows_whole_runs_equal_the_readings_rows():
    # window_flat_*.txt (make readings-tables) against readings.csv: the flat control and its
    # i.i.d.-draws reading against TD3 over seeds 0-9, the same interval in both files
    tables = ROOT / "results" / "reference" / "tables" / "readings"
    rows = pd.read_csv(tables / "readings.csv")
    rows = rows[(rows["scope"] == "highway") & (rows["B"] == "td3-uniform") & (rows["cpu"] == "all")
                & (rows["reading"] == "flat_stratified_false")].set_index("A")
    for name, arm in [("stratified", "td3-erci_flat"), ("iid", "td3-erci_flat@flat_stratified_false")]:
        r = rows.loc[arm]
        text = (tables / f"window_flat_{name}.txt").read_text()
        line = next(ln for ln in text.splitlines() if ln.split()[2:4] == ["TD3-ERCI-flat", "uniform"])
        assert f"{r.poi:.2f} [{r.poi_lo:.2f}, {r.poi_hi:.2f}]" in line, (name, line)
        assert f"{r.AS:+.1f} [{r.AS_lo:+.1f}, {r.AS_hi:+.1f}]" in line, (name, line)
