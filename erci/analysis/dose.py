"""The dose of a causal replay run and the dose–response study (docs/results-dose.md).

The dose is the share of draws a causal sampler redirects off its base sampler q,
``redirected_share = TV(p, q) = mu * TV(w, q)``. Runs made since issue 40 log it per
episode (``episodes.csv``: ``redirected_share``, ``causal_tv``). For older ERCI runs it is
rebuilt here from their causal records: TICC labels every analysed transition, so a
refresh's TSCFs cover its transitions exactly (``n_segments * mean_length`` each), and the
causal weights of ERCI's default reading (``weight_scope=slots``) are a step function over
the pool: ``exp((z - max z) / T)`` for each analysed transition of a TSCF with strength
z (``|z|`` unless ``signed_strength``), the mean of those for the rest. With q uniform
over the N stored transitions after each episode (``env_steps``), TV(w, q) follows, and
mu from paper Eq. 6. Where that cannot be done (PERCI: q is the TD priorities, not
recorded; ``weight_scope=refresh``; a pool that wrapped around) the reason is given.

    python -m erci.analysis.dose --out results/tables/dose --figures results/figures/dose
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from erci.analysis.markdown import md_table
from erci.analysis.power import detectable_shift
from erci.analysis.runs import load_episodes, recorded, recorded_config, recorded_cpu
from erci.analysis.stats import OUTCOMES, outcome, stratified_poi, stratified_relative_change, stream
from erci.run.layout import CAUSAL_RECORDS, find_runs, is_finished, parse_run_dir, read_causal_records

REFERENCE = Path("results/reference")
ARM_COLORS = {"baseline": "#000000", "flat": "#999999", "committed": "#0072B2", "eta1": "#56B4E9",
              "eta1_t0.25": "#009E73", "eta1_t0.1": "#CC79A7", "eta1_literal": "#E69F00", "literal": "#8C564B",
              "warmup": "#D55E00"}
LOGGED = ("causal_tv", "redirected_share")
LITERAL = "strength_scale_none"  # the readings study's name for the paper's literal weights (softmax of raw tau)
MIN_SEEDS = 5  # the verdict's minimum for an interval and a decided outcome
# the verdict's rule, read for an arm against TD3: P(arm > TD3) above / below 0.5, or neither
VERDICT_WORDS = {OUTCOMES[0]: "above TD3", OUTCOMES[2]: "below TD3", OUTCOMES[1]: "no difference detected"}


def curriculum_mu(eta: float, episode: np.ndarray, episodes: int) -> np.ndarray:
    """Paper Eq. 6 per episode (erci.replay.samplers.curriculum_mu, vectorised)."""
    e = np.clip(np.asarray(episode, float), 0, episodes)
    return eta * np.sqrt(np.maximum(episodes**2 - e**2, 0.0)) / episodes


def rebuild(run_dir: Path, episodes: pd.DataFrame | None = None) -> tuple[pd.DataFrame | None, str]:
    """(per episode: episode, mu, causal_tv, redirected_share; how it was obtained) for one
    run, or (None, why not); ``episodes``: the run's episodes.csv where the caller has read it."""
    run_dir = Path(run_dir)
    df = load_episodes(run_dir) if episodes is None else episodes
    if set(LOGGED) <= set(df.columns):
        return df[["episode", "mu", *LOGGED]].copy(), "logged"
    cfg = recorded_config(run_dir)
    buf = cfg.get("buffer") or {}
    name = buf.get("name")
    if name == "perci":
        return None, "PERCI: its base sampler is the TD priorities, which no file records"
    if name != "erci":
        return None, f"buffer {name!r} has no causal weights"
    if buf.get("weight_scope", "slots") != "slots":
        return None, f"weight_scope={buf.get('weight_scope')}: not rebuilt (only the default 'slots')"
    if buf.get("strengths", "causal") == "warmup":
        return None, "the warm-up control logs its dose (a run without the columns predates it)"
    capacity = int(buf.get("capacity", 1_000_000))
    if int(df["env_steps"].max()) > capacity:
        return None, "the pool wrapped around: which slots were overwritten is not recorded"
    temperature, signed = float(buf.get("temperature", 1.0)), bool(buf.get("signed_strength", False))
    eta, episodes = float(buf.get("eta", 0.5)), int((cfg.get("profile") or {}).get("episodes", len(df)))
    records = read_causal_records(run_dir / CAUSAL_RECORDS)
    steps: list[tuple[int, np.ndarray, np.ndarray]] = []  # (episode applied, strengths, counts)
    for rec in records:
        if rec.get("fallback") is not None or "weight_strength" not in rec:
            continue
        cover = {t["name"]: t["n_segments"] * t["mean_length"] for t in rec["tscfs"]}
        names = sorted(rec["weight_strength"])
        if set(names) != set(cover) or abs(sum(cover.values()) - rec["n_transitions"]) > 1e-6 * rec["n_transitions"]:
            return None, f"refresh {rec['refresh']}: its TSCFs do not cover its transitions"
        z = np.array([rec["weight_strength"][n] for n in names], float)
        steps.append((int(rec["episode_ids"][1]), z if signed else np.abs(z), np.array([cover[n] for n in names])))
    tv = np.zeros(len(df))
    episode, pool = df["episode"].to_numpy(int), df["env_steps"].to_numpy(int)
    # The weights change only at a refresh: the strengths, their exponentials and the fill
    # value are computed once per span between refreshes, and each episode only redoes what
    # its pool size n changes (the same sums, in the same order, as before).
    span = np.searchsorted(np.sort([s[0] for s in steps]), episode, side="right")
    for k in np.unique(span[span > 0]):
        rows = np.flatnonzero(span == k)
        done = [s for s in steps if s[0] <= episode[rows[0]]]
        x = np.concatenate([s[1] for s in done]) / temperature
        c = np.concatenate([s[2] for s in done])
        terms = np.exp(x - x.max())
        fill = float((terms * c).sum() / c.sum())
        values, covered = np.append(terms, fill), c.sum()
        for i in rows:
            n = pool[i]
            counts = np.append(c, n - covered)
            total = float((values * counts).sum())
            tv[i] = 0.5 * float((np.abs(values / total - 1.0 / n) * counts).sum())
    mu = curriculum_mu(eta, df["episode"].to_numpy(), episodes)
    return (pd.DataFrame({"episode": df["episode"], "mu": mu, "causal_tv": tv, "redirected_share": mu * tv}),
            "rebuilt from causal_records.jsonl")


# ----------------------------------------------------------------- the study


@dataclass(frozen=True)
class Arm:
    """One arm of the dose–response figure: where its runs are and what it is."""

    env: str
    name: str  # dose name (baseline, committed, eta1, ..., warmup)
    root: Path  # the directory holding <algo>-<buffer>/seed_<n>
    run: str  # <algo>-<buffer>
    control: bool = False
    seeds: tuple[int, ...] | None = None  # the design's seeds where the directory holds more


# Highway's design (docs/results-dose.md): seeds 5-9, those of its AMD TD3 baseline; the
# seeds group's AMD reruns of seeds 0-4 (issue 41) are not part of it
HIGHWAY_SEEDS = (5, 6, 7, 8, 9)


def arms(reference: Path = REFERENCE) -> list[Arm]:
    """The study's arms over the committed files (baselines and committed reading included)."""
    dose = reference / "dose"
    out = [Arm("reacher", "baseline", reference / "cross_cpu/raw/paper/reacher", "td3-uniform"),
           Arm("reacher", "committed", reference / "cross_cpu/raw/paper/reacher", "td3-erci"),
           Arm("highway", "baseline", reference / "extra_seeds/raw/paper/highway", "td3-uniform"),
           Arm("highway", "committed", reference / "seeds/raw/paper/highway", "td3-erci", seeds=HIGHWAY_SEEDS),
           Arm("highway", "flat", reference / "extra_seeds/raw/paper/highway", "td3-erci_flat")]
    for env in ("reacher", "highway"):
        for name in ("eta1", "eta1_t0.25", "eta1_t0.1", "eta1_literal"):
            out.append(Arm(env, name, dose / name / "raw/paper" / env, "td3-erci"))
        out.append(Arm(env, "warmup", dose / "warmup/raw/paper" / env, "td3-erci_warmup", control=True))
        out.append(Arm(env, "literal", reference / "readings" / LITERAL / "raw/paper" / env, "td3-erci"))
    return out


# each arm's bootstrap draws the stream the verdict and the readings draw for the same runs
# (erci.analysis.stats.stream, keyed by arm ids): the committed reading is the verdict's
# td3-erci, the literal one the readings study's strength_scale_none, a dose <arm>@<dose>
STREAM_ARMS = {"committed": "td3-erci", "flat": "td3-erci_flat", "warmup": "td3-erci_warmup",
               "literal": f"td3-erci@{LITERAL}"}


def stream_arm(name: str) -> str:
    """The arm id a dose arm's intervals are keyed by (erci.analysis.stats.stream)."""
    return STREAM_ARMS.get(name, f"td3-erci@{name}")


def runs_table(reference: Path = REFERENCE) -> pd.DataFrame:
    """One row per finished run of the study: env, arm, seed, AS, median and mean dose, CPU."""
    rows = []
    for arm in arms(reference):
        base = arm.root / arm.run
        if not base.is_dir():
            continue
        for run_dir in sorted(base.glob("seed_*")):
            if not is_finished(run_dir):
                continue
            if arm.seeds is not None and int(parse_run_dir(run_dir)["seed"]) not in arm.seeds:
                continue
            df = load_episodes(run_dir)
            dose, how = rebuild(run_dir, df) if arm.name not in ("baseline",) else (None, "uniform replay: dose 0")
            none = pd.Series([0.0] if arm.name == "baseline" else [np.nan])
            share, tv, mu = ((dose["redirected_share"], dose["causal_tv"], dose["mu"]) if dose is not None
                             else (none, none, none))
            rows.append({"env": arm.env, "arm": arm.name, "control": arm.control,
                         "seed": int(parse_run_dir(run_dir)["seed"]), "AS": float(df["return"].mean()),
                         "median_share": float(share.median()), "mean_share": float(share.mean()),
                         "max_share": float(share.max()), "median_tv": float(tv.median()),
                         "median_mu": float(mu.median()), "dose_source": how,
                         "cpu": recorded_cpu(recorded(run_dir)) or "unknown", "run_dir": str(run_dir)})
    return pd.DataFrame(rows)


def summary(runs: pd.DataFrame, min_seeds: int = MIN_SEEDS, reps: int = 10_000) -> pd.DataFrame:
    """Per env and arm: seeds, mean AS, and against the env's TD3 baseline the verdict's
    statistics (relative AS change and P(arm > TD3) with 95 % stratified-bootstrap
    intervals, the rule's outcome; intervals only where both arms have ``min_seeds``), the
    smallest AS change the Welch test would detect with 80 % power at these seeds and
    spreads (percent of TD3's mean; erci.analysis.power.detectable_shift), and the arm's
    median dose."""
    rows = []
    for env, cell in runs.groupby("env", sort=False):
        base = cell[cell["arm"] == "baseline"]["AS"].to_numpy()
        for arm, g in cell.groupby("arm", sort=False):
            a = g["AS"].to_numpy()
            row: dict[str, object] = {"env": env, "arm": arm, "control": bool(g["control"].iloc[0]), "seeds": len(a),
                                      "AS": float(a.mean()), "median_share": float(g["median_share"].median()),
                                      "median_tv": float(g["median_tv"].median()),
                                      "median_mu": float(g["median_mu"].median()),
                                      "cpus": ", ".join(sorted(set(g["cpu"])))}
            if base.size and arm != "baseline":
                key = (stream_arm(str(arm)), "td3-uniform", env)
                change, lo, hi = stratified_relative_change([a], [base], stream(0, "change", "AS", *key), reps)
                poi, plo, phi = stratified_poi([a], [base], stream(0, "poi", "AS", *key), reps)
                enough = min(a.size, base.size) >= min_seeds
                if not enough:
                    lo = hi = plo = phi = float("nan")
                # what "no difference detected" could see here: the Welch test's 80 %-power shift
                shift = detectable_shift(float(a.std(ddof=1)), float(base.std(ddof=1)), a.size, base.size) \
                    if enough else float("nan")
                row.update({"change_pct": change, "change_lo": lo, "change_hi": hi, "poi": poi, "poi_lo": plo,
                            "poi_hi": phi, "outcome": VERDICT_WORDS[outcome(plo, phi, enough)],
                            "detectable_pct": 100 * shift / abs(float(base.mean()))})
            rows.append(row)
    return pd.DataFrame(rows)


def plot(runs: pd.DataFrame, out: Path) -> Path:
    """dose_response.png: per environment, each run's AS change against its baseline's
    mean over the median redirected share, seeds as points (a bar: the arm's mean), the
    control marked with a cross."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    envs = [e for e in ("reacher", "highway") if e in set(runs["env"])]
    fig, axes = plt.subplots(1, len(envs), figsize=(5.2 * len(envs), 4.2), squeeze=False)
    for ax, env in zip(axes[0], envs, strict=True):
        cell = runs[runs["env"] == env]
        base = cell[cell["arm"] == "baseline"]["AS"].mean()
        for arm, g in cell.groupby("arm", sort=False):
            y = 100 * (g["AS"] - base) / abs(base)
            color = ARM_COLORS.get(str(arm), "#333333")
            marker = "X" if bool(g["control"].iloc[0]) else "o"
            ax.scatter(g["median_share"], y, label=f"{arm} (n={len(g)})", alpha=0.8, color=color, marker=marker,
                       s=60 if marker == "X" else 26)
            x = float(g["median_share"].median())  # the arm's mean change: a short bar at its median dose
            ax.plot([x - 0.025, x + 0.025], [y.mean()] * 2, color=color, lw=2.2)
        ax.axhline(0, color="black", lw=0.8, ls=":")
        ax.set_xlabel("median share of draws redirected off the base sampler (μ·TV(w, q))")
        ax.set_ylabel("AS change against TD3 (uniform), % of its mean")
        ax.set_xlim(-0.03, 1.0)
        ax.set_title(f"{env}: TD3-ERCI along its dose path; × = known-harm control", fontsize=9)
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle("Dose–response at the paper's protocol (1000 episodes; AMD EPYC; seeds as points)", fontsize=10)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / "dose_response.png"
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def committed_doses(root: Path) -> pd.DataFrame:
    """Per committed ERCI/PERCI run under ``root``: its dose, or why it cannot be given."""
    rows = []
    for run_dir in find_runs(root):
        ids = parse_run_dir(run_dir)
        if not str(ids["buffer"]).startswith(("erci", "perci")) or not is_finished(run_dir):
            continue
        dose, how = rebuild(run_dir)
        share = dose["redirected_share"] if dose is not None else None
        rows.append({"env": ids["env"], "arm": f"{ids['algo']}-{ids['buffer']}", "seed": ids["seed"],
                     "median_share": float(share.median()) if share is not None else math.nan,
                     "max_share": float(share.max()) if share is not None else math.nan, "source": how})
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.dose", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reference", type=Path, default=REFERENCE)
    ap.add_argument("--out", type=Path, required=True, help="where runs.csv, summary.csv/.md and committed.csv go")
    ap.add_argument("--figures", type=Path, default=None, help="where dose_response.png goes (default: --out)")
    args = ap.parse_args(argv)
    runs = runs_table(args.reference)
    if runs.empty:
        raise SystemExit(f"error: no finished run of the dose study under {args.reference}")
    args.out.mkdir(parents=True, exist_ok=True)
    runs.drop(columns="run_dir").to_csv(args.out / "runs.csv", index=False)
    s = summary(runs)
    s.to_csv(args.out / "summary.csv", index=False)
    (args.out / "summary.md").write_text(md_table(s) + "\n")
    committed = committed_doses(args.reference / "raw" / "paper")
    committed.to_csv(args.out / "committed.csv", index=False)
    print(s.to_string(index=False))
    print(f"figure: {plot(runs, args.figures or args.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
