"""erci.analysis.readings sets a reading's runs against the committed paper runs (and the
runs of any extra baseline root: controls, extra seeds).

Checked on the committed Reacher TD3-ERCI cells, where the truth is known: a copy of them
as a "reading" equals the committed reading exactly, and the same copy with every return
raised beats it in every pair.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from erci.analysis import readings as R
from tests.conftest import ROOT

PAPER = ROOT / "results" / "reference" / "raw" / "paper"


def reading(tmp: Path, name: str, arm: str = "td3-erci", shift: float = 0.0) -> Path:
    root = tmp / "readings"
    dst = root / name / "raw" / "paper" / "reacher" / arm
    shutil.copytree(PAPER / "reacher" / arm, dst)
    if shift:
        for f in dst.glob("seed_*/episodes.csv"):
            df = pd.read_csv(f)
            df["return"] = df["return"] + shift
            df.to_csv(f, index=False)
    return root


def test_a_copy_of_the_committed_runs_equals_them_and_a_raised_copy_beats_them(tmp_path):
    root = reading(tmp_path, "copy")
    reading(tmp_path, "raised", shift=5.0)
    v, d = R.analyse(PAPER, root, reps=500)
    rows = v[v["scope"] == "all"].set_index(["reading", "claim"])
    same = rows.loc[("copy", "TD3-ERCI [copy] vs TD3-ERCI")]
    assert same["poi"] == 0.5 and same["AS"] == pytest.approx(0.0, abs=1e-12)
    # against the baseline the copy gives the committed verdict's P(A > B) (0.48)
    assert rows.loc[("copy", "TD3-ERCI [copy] vs TD3")]["poi"] == pytest.approx(0.48)
    raised = rows.loc[("raised", "TD3-ERCI [raised] vs TD3-ERCI")]
    assert raised["poi"] == 1.0 and raised["poi_lo"] == 1.0 and raised["outcome"] == "reproduced"
    assert raised["AS"] > 0
    # the causal diagnostics of the copy are the committed runs'
    diag = d.set_index(["reading", "arm"])
    assert diag.loc[("copy", "td3-erci")].equals(diag.loc[("committed", "td3-erci")])


def test_cli_writes_the_report_and_refuses_bad_input(tmp_path, capsys):
    root = reading(tmp_path, "copy")
    out = tmp_path / "out"
    assert R.main(["--paper", str(PAPER), "--readings", str(root), "--out", str(out), "--reps", "200"]) == 0
    text = (out / "readings.md").read_text()
    assert "| copy | TD3-ERCI [copy] vs TD3-ERCI | all | all | 5 / 5 | 0.50" in text
    assert (out / "readings.csv").exists() and (out / "causal.csv").exists()
    # the summary row: the committed verdict against TD3, nothing changed against the committed
    # reading, and the causal module's figures unchanged (the committed TD3-ERCI's)
    row = next(ln for ln in (out / "summary.md").read_text().splitlines() if ln.startswith("| copy |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[:3] == ["copy", "TD3-ERCI (reacher)", "5 / 5"]
    assert cells[3].startswith("0.48 [") and cells[4] == "not reproduced at this scale"
    assert cells[5].startswith("0.50 [") and "; +0.0 % [" in cells[5]
    # the committed reading against the same baseline: the committed verdict again, with its seeds
    assert cells[6].startswith("5 / 5: 0.48 [")
    assert cells[7] == "reacher: ESS 0.64 → 0.64, path to R 92% → 92%, abs(z) 0.39 → 0.39, share 0.06 → 0.06"
    # below the minimum seed count no interval is printed, only the point estimate
    assert R.main(["--paper", str(PAPER), "--readings", str(root), "--out", str(out), "--reps", "200",
                   "--min-seeds", "6"]) == 0
    assert "| all | all | 5 / 5 | 0.50 (no CI: too few seeds) | +0.0 % (no CI: too few seeds) |" in \
        (out / "readings.md").read_text()
    with pytest.raises(SystemExit, match="--readings .*: no such directory"):
        R.main(["--paper", str(PAPER), "--readings", str(tmp_path / "nope"), "--out", str(out)])
    bad = reading(tmp_path / "bad", "uniform_reading", arm="td3-uniform")
    with pytest.raises(SystemExit, match="must be ERCI, PERCI or flat-control runs"):
        R.main(["--paper", str(PAPER), "--readings", str(bad), "--out", str(out), "--reps", "200"])


CONTROLS = ROOT / "results" / "reference" / "controls" / "raw" / "paper"


def test_a_flat_control_reading_is_set_against_the_flat_runs_of_a_baselines_root(tmp_path):
    root = tmp_path / "readings"
    arm = Path("highway") / "td3-erci_flat"
    shutil.copytree(CONTROLS / arm, root / "flat_copy" / "raw" / "paper" / arm)
    # extra seeds of a baseline join the paper's: a second root holding TD3 seed 5
    extra = tmp_path / "extra" / "paper"
    shutil.copytree(PAPER / "highway" / "td3-uniform" / "seed_0", extra / "highway" / "td3-uniform" / "seed_5")
    v, _ = R.analyse(PAPER, root, reps=500, baselines=[CONTROLS, extra])
    rows = v[v["scope"] == "all"].set_index("claim")
    same = rows.loc["TD3-ERCI-flat [flat_copy] vs TD3-ERCI-flat"]
    assert same["poi"] == 0.5 and same["AS"] == pytest.approx(0.0, abs=1e-12)
    vs_td3 = rows.loc["TD3-ERCI-flat [flat_copy] vs TD3"]
    assert (vs_td3["seeds_A"], vs_td3["seeds_B"]) == (5, 6)
    # without the extra seed: the flat control's committed AS change against TD3 (docs/results-paper.md)
    v5, _ = R.analyse(PAPER, root, reps=500, baselines=[CONTROLS])
    five = v5[v5["scope"] == "all"].set_index("claim").loc["TD3-ERCI-flat [flat_copy] vs TD3"]
    assert five["AS"] == pytest.approx(-12.7, abs=0.05)


def test_a_models_committed_claim_covers_only_the_environments_its_reading_ran_in(tmp_path):
    # a reading part way through: DDPG-ERCI on Reacher and Highway, TD3-ERCI on Reacher alone
    root = reading(tmp_path, "partial")
    arm = Path("highway") / "ddpg-erci"
    for a in (Path("reacher") / "ddpg-erci", arm):
        shutil.copytree(PAPER / a, root / "partial" / "raw" / "paper" / a)
    v, d = R.analyse(PAPER, root, reps=200)
    rows = v[(v["scope"] == "all") & (v["cpu"] == R.ALL_CPUS)].set_index("claim")
    assert rows.loc["TD3-ERCI vs TD3", "n_envs"] == 1  # Reacher, not Highway's committed TD3 runs too
    assert rows.loc["TD3-ERCI vs TD3", "poi"] == pytest.approx(0.48)  # the committed Reacher verdict
    assert rows.loc["DDPG-ERCI vs DDPG", "n_envs"] == 2
    assert set(v[v["claim"] == "TD3-ERCI vs TD3"]["scope"]) == {"reacher", "all"}
    # each environment's row carries that environment's AS change: the copies give the committed
    # per-environment changes (README: Highway DDPG-ERCI -7.9 %, Reacher +0.1 %)
    env_rows = v[v["cpu"] == R.ALL_CPUS].set_index(["claim", "scope"])
    assert env_rows.loc[("DDPG-ERCI [partial] vs DDPG", "highway"), "AS"] == pytest.approx(-7.9, abs=0.05)
    assert env_rows.loc[("DDPG-ERCI [partial] vs DDPG", "reacher"), "AS"] == pytest.approx(0.1, abs=0.05)
    assert env_rows.loc[("DDPG-ERCI [partial] vs DDPG-ERCI", "highway"), "AS"] == pytest.approx(0.0, abs=1e-12)
    # and the causal module's committed side compares the same runs
    committed = d[d["reading"] == "committed"]
    assert set(committed[committed["arm"] == "td3-erci"]["env"]) == {"reacher"}
    assert set(committed[committed["arm"] == "ddpg-erci"]["env"]) == {"reacher", "highway"}


def as_amd(run: Path, shift: float) -> None:
    """Make ``run`` read as an AMD run whose every return is raised by ``shift``."""
    cfg = run / "config.yaml"
    text = cfg.read_text()
    for old, new in (("vendor: GenuineIntel", "vendor: AuthenticAMD"), ("family: '6'", "family: '23'"),
                     ("model: '167'", "model: '49'")):
        assert old in text, (cfg, old)
        text = text.replace(old, new)
    cfg.write_text(text)
    df = pd.read_csv(run / "episodes.csv")
    df["return"] = df["return"] + shift
    df.to_csv(run / "episodes.csv", index=False)


def test_every_claim_is_also_decided_on_each_cpu_type_where_it_mixes_types(tmp_path):
    # the committed Reacher TD3 and TD3-ERCI ran on Intel; five more TD3 seeds "ran on AMD",
    # every return raised: over all runs TD3 gains, on Intel alone the committed verdict stands
    root = reading(tmp_path, "copy")
    extra = tmp_path / "extra" / "paper"
    for s in range(5):
        dst = extra / "reacher" / "td3-uniform" / f"seed_{s + 5}"
        shutil.copytree(PAPER / "reacher" / "td3-uniform" / f"seed_{s}", dst)
        as_amd(dst, shift=5.0)
    v, _ = R.analyse(PAPER, root, reps=500, baselines=[extra])
    rows = v[v["scope"] == "all"].set_index(["cpu", "claim"])
    intel = "Intel family 6 model 167"
    assert set(rows.index.get_level_values("cpu")) == {"all", intel}
    committed = rows.loc[("all", "TD3-ERCI vs TD3")]
    assert (committed["seeds_A"], committed["seeds_B"]) == (5, 10) and committed["poi"] < 0.48
    # on Intel alone, both the reading and the committed reading meet the committed verdict
    for claim in ("TD3-ERCI [copy] vs TD3", "TD3-ERCI vs TD3"):
        one = rows.loc[(intel, claim)]
        assert (one["seeds_A"], one["seeds_B"]) == (5, 5) and one["poi"] == pytest.approx(0.48)
    # the copy against the committed reading ran on one type only: no row repeats its 'all' row,
    # and AMD holds no TD3-ERCI run, so it decides nothing
    assert (intel, "TD3-ERCI [copy] vs TD3-ERCI") not in rows.index
    summary = R.summary(v, pd.DataFrame(columns=["reading", "env", "arm"]))
    assert f"| copy | TD3-ERCI (reacher) | {intel} | 5 / 5: 0.48 [" in summary


def test_a_run_in_two_baseline_roots_is_refused_naming_both(tmp_path):
    root = reading(tmp_path, "copy")
    extra = tmp_path / "extra" / "paper"
    shutil.copytree(PAPER / "reacher" / "td3-uniform" / "seed_3", extra / "reacher" / "td3-uniform" / "seed_3")
    with pytest.raises(ValueError, match=r"reacher td3-uniform seed 3 is in two baseline roots: "
                                         r"\S+/raw/paper/reacher/td3-uniform/seed_3 and \S+/extra/paper/"):
        R.analyse(PAPER, root, reps=200, baselines=[extra])


def assert_same_files(out: Path, committed: Path) -> None:
    """The rebuilt tables directory holds the committed one's files, summary.md among them,
    byte for byte."""
    names = sorted(p.name for p in committed.iterdir())
    assert names == sorted(p.name for p in out.iterdir()) and "summary.md" in names
    for name in names:
        assert (out / name).read_bytes() == (committed / name).read_bytes(), name


def make_target(target: str, tmp: Path) -> subprocess.CompletedProcess:
    """Run a Makefile target with this interpreter into ``tmp / 'mine'``."""
    stamp = tmp / "installed"
    stamp.touch()  # newer than pyproject.toml: make uses this interpreter, builds no .venv
    proc = subprocess.run(["make", "--no-print-directory", target, f"PY={sys.executable}", f"STAMP={stamp}",
                           f"RESULTS={tmp / 'mine'}"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc


def test_the_committed_readings_tables_rebuild_byte_for_byte(tmp_path):
    # what make readings-tables writes from the committed cells (with part 3's control
    # windows, python -m erci.analysis.pre_refresh) is what is committed
    make_target("readings-tables", tmp_path)
    out = tmp_path / "mine" / "tables" / "readings"
    assert {"window_flat_stratified.txt", "window_flat_iid.txt"} <= {p.name for p in out.iterdir()}
    assert_same_files(out, ROOT / "results" / "reference" / "tables" / "readings")


def test_the_same_cpu_overlay_swaps_an_arm_only_for_a_whole_rerun(tmp_path):
    # erci.analysis.same_cpu: an arm is swapped for the first rerun group holding every one
    # of its seeds (cross_cpu before seeds), an arm rerun in part stays, and the swapped
    # arm holds exactly the paper's seeds (a rerun group's extra seeds stay out)
    from erci.analysis.same_cpu import build_overlay, main, rerun_whole

    ref = tmp_path / "ref"

    def runs(group: str, arm: str, seeds: range, tag: str) -> None:
        for s in seeds:
            d = ref / group / "raw" / "paper" / arm / f"seed_{s}"
            d.mkdir(parents=True)
            (d / "who").write_text(tag)

    runs("", "reacher/td3-uniform", range(3), "paper")
    runs("", "reacher/td3-per", range(3), "paper")
    runs("", "highway/td3-uniform", range(2), "paper")
    runs("cross_cpu", "reacher/td3-uniform", range(3), "cross")
    runs("seeds", "reacher/td3-uniform", range(5), "seeds")
    runs("cross_cpu", "reacher/td3-per", range(2), "cross")   # in part: stays
    runs("seeds", "highway/td3-uniform", range(4), "seeds")   # whole, with extra seeds
    assert rerun_whole(ref, "reacher", "td3-per") == []
    assert rerun_whole(ref, "humanoid", "td3-per") == []
    swapped = build_overlay(ref, tmp_path / "out")
    assert swapped == {"highway/td3-uniform": ref / "seeds" / "raw" / "paper",
                       "reacher/td3-uniform": ref / "cross_cpu" / "raw" / "paper"}

    def tags(arm: str) -> dict[str, str]:
        return {p.parent.name: p.read_text() for p in sorted((tmp_path / "out" / arm).glob("seed_*/who"))}

    assert tags("reacher/td3-uniform") == {f"seed_{s}": "cross" for s in range(3)}
    assert tags("reacher/td3-per") == {f"seed_{s}": "paper" for s in range(3)}
    assert tags("highway/td3-uniform") == {f"seed_{s}": "seeds" for s in range(2)}
    # an overlay goes into a new directory; a reference without paper runs is named
    assert main(["--reference", str(ref), "--out", str(tmp_path / "out")]) == 2
    assert main(["--reference", str(tmp_path / "none"), "--out", str(tmp_path / "o2")]) == 2


def test_the_same_cpu_readings_tables_swap_whole_rerun_arms_and_rebuild_byte_for_byte(tmp_path):
    # make readings-same-cpu: the cross-CPU reruns replace a baseline arm only where they rerun
    # every seed of it (Humanoid DDPG-PER and DDPG-PERCI, Reacher DDPG-PER, TD3-ERCI and, since
    # issue 40, TD3-uniform, all AMD; arms rerun in part stay), and what it writes is
    # what is committed
    proc = make_target("readings-same-cpu", tmp_path)
    swapped = [ln.split()[1] for ln in proc.stdout.splitlines() if ln.startswith("readings-same-cpu: ")]
    assert {"humanoid/ddpg-per", "humanoid/ddpg-perci", "reacher/ddpg-per", "reacher/td3-erci",
            "reacher/td3-uniform"} <= set(swapped)
    out = tmp_path / "mine" / "tables" / "readings_same_cpu"
    assert not (tmp_path / "mine" / "readings_overlay").exists()
    causal = pd.read_csv(out / "causal.csv")

    def committed_cpu(env: str, arm: str) -> list[str]:
        rows = causal[(causal["reading"] == "committed") & (causal["arm"] == arm) & (causal["env"] == env)]
        return rows["cpu"].tolist()

    assert committed_cpu("reacher", "td3-erci") == ["AMD family 23 model 49 (5)"]
    assert committed_cpu("humanoid", "ddpg-perci") == ["AMD family 26 model 2 (5)"]
    committed = ROOT / "results" / "reference" / "tables" / "readings_same_cpu"
    assert_same_files(out, committed)
