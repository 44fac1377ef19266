"""ERCI before and after its first causal weights: a control window inside every run.

Until its first analysis whose strengths are not all zero, an ERCI (or placebo) run's
causal weights are all equal, so every element of a replay batch is equally likely to be
any stored transition, as in uniform replay: p_i = (1 - mu)/N + mu/N = 1/N. Two things
still differ from the uniform run of the same seed: chance (the runs share their random
stream, so they are identical through the warm-up and part from the first update on) and
the share mu of each batch that ERCI draws from its weights, which the sum tree draws
stratified (one draw per slice), so that part of the batch is spread evenly over the
buffer (over transition age, before the buffer wraps). So the gap over these episodes is
chance plus that stratification, never the causal weights. The placebo's window is
ERCI's, bit for bit. The flat control (buffer=erci_flat) sets every strength to 0, so its
weights never become non-uniform; its window ends where an ERCI run would take its first
weights: at its first analysis that found a TSCF strength (its records keep them). With
ERCI's draws that is the ERCI run's window of the same seed, bit for bit; it is read from
the flat run's own records, so a flat control without an ERCI run of its seed, or with
other draws (buffer.stratified=false, whose episodes part from ERCI's), has its own.

This module sets each ERCI / placebo / flat run beside the same seed's uniform run over
the episodes before the weights and over the episodes from then on. PERCI has no such
window (before its weights it still mixes uniform draws into PER) and is left out.

    python -m erci.analysis.pre_refresh results/reference/raw/paper/humanoid
    python -m erci.analysis.pre_refresh results/reference/raw/paper/highway \
        results/reference/controls/raw/paper/highway     # with the flat control's runs
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd
from scipy.stats import binomtest

from erci.analysis.runs import (
    find_runs,
    load_episodes,
    model_name,
    parse_run_dir,
    recorded_config,
)
from erci.analysis.stats import DEFAULT_REPS, stratified_poi, stratified_relative_change, stream
from erci.run.layout import CAUSAL_RECORDS, CONFIG, is_finished, numbered_causal_records

VARIANTS = ("erci", "erci_placebo", "erci_flat")


class PreRefreshError(ValueError):
    """The runs cannot be set beside their uniform runs; the message names the file or run."""


def first_weighted_episode(records_path: Path, env_steps: pd.Series, temp_capacity: int,
                           temp_start: int = 0, field: str = "weight_strength") -> int | None:
    """The first episode that trains with non-uniform causal weights; None if the run has none.
    ``field`` is the record's strengths that decide it: the weights' (``weight_strength``),
    or for the flat control, whose weights stay uniform, the analysis' TSCF strengths
    (``tscf_strength``: where ERCI would first weight).

    Analysis k runs when the temporary buffer fills for the (k+1)-th time, at env step
    temp_start + (k+1) * temp_capacity (temp_start: the warm-up's steps when the run kept
    them out of the temporary buffer, buffer.analyse_warmup=false; else 0). Its episode is
    the one holding that step (the record's last episode id). If that step ends the episode,
    the episode trained before the weights (but for its last update), so the next one is
    the first with them."""
    if not records_path.exists():
        return None
    for n, record in numbered_causal_records(records_path):
        z = record.get(field)
        values = z.values() if isinstance(z, dict) else (z or [])
        if not any(abs(float(v)) > 0 for v in values):
            continue
        step = temp_start + (int(record["refresh"]) + 1) * temp_capacity
        episode = int(record["episode_ids"][1])
        ends = env_steps.get(episode)
        if ends is None or not env_steps.get(episode - 1, 0) < step <= ends:
            raise PreRefreshError(f"{records_path}:{n}: analysis {record['refresh']} at env step {step} "
                             f"is not in episode {episode}, its last episode id (temp_capacity {temp_capacity})")
        return episode + 1 if step == ends else episode
    return None


def _start(run: Path, episodes: pd.DataFrame, field: str = "weight_strength") -> int | None:
    """The run's first weighted episode (by ``field``, as first_weighted_episode), from its
    recorded temp_capacity and its episodes (indexed by episode)."""
    config = recorded_config(run)
    temp_capacity = config.get("buffer", {}).get("temp_capacity")
    if not isinstance(temp_capacity, int):
        raise PreRefreshError(f"{run / CONFIG}: no buffer.temp_capacity recorded")
    warmup_kept_out = config.get("buffer", {}).get("analyse_warmup") is False
    temp_start = int(config.get("env", {}).get("learning_starts") or 0) if warmup_kept_out else 0
    return first_weighted_episode(run / CAUSAL_RECORDS, episodes["env_steps"], temp_capacity, temp_start, field)


def windows(*roots: Path) -> pd.DataFrame:
    """One row per finished ERCI / placebo / flat run with a finished uniform run of its
    profile, environment and seed: the first episode with causal weights, and both runs'
    mean return before it and from it on."""
    runs: dict[tuple, Path] = {}
    for root in roots:
        for run in find_runs(root):
            ids = parse_run_dir(run)
            key = (ids["profile"], ids["env"], ids["algo"], ids["buffer"], ids["seed"])
            if key in runs:
                raise PreRefreshError(f"{run} and {runs[key]}: the same run in two trees")
            runs[key] = run
    rows = []
    for (profile, env, algo, buffer, seed), run in sorted(runs.items()):
        base = runs.get((profile, env, algo, "uniform", seed))
        if buffer not in VARIANTS or base is None or not all(is_finished(r) for r in (run, base)):
            continue
        episodes = load_episodes(run).set_index("episode")
        # the flat control never weights: its window ends where ERCI would first weight
        start = _start(run, episodes, "tscf_strength" if buffer == "erci_flat" else "weight_strength")
        if start is None:
            continue
        ours = episodes["return"]
        theirs = load_episodes(base).set_index("episode")["return"]
        rows.append({"profile": profile, "env": env, "algo": algo, "model": model_name(str(algo), str(buffer)),
                     "arm": f"{algo}-{buffer}", "seed": seed,
                     "start": start, "pre": ours.loc[:start - 1].mean(), "pre_base": theirs.loc[:start - 1].mean(),
                     "post": ours.loc[start:].mean(), "post_base": theirs.loc[start:].mean(),
                     "n_post": len(ours.loc[start:]), "AS": ours.mean(), "AS_base": theirs.mean()})
    if not rows:
        raise PreRefreshError("no finished ERCI / placebo / flat run with a finished uniform run of its seed "
                         f"under {', '.join(map(str, roots))}")
    return pd.DataFrame(rows)


def share_before(g: pd.DataFrame) -> float:
    """How much of the runs' whole difference in summed return (over all episodes and
    seeds) accrues before the weights, in percent; NaN when the two parts differ in sign
    (then no share of a whole is meant)."""
    before = ((g.pre - g.pre_base) * g.start).sum()
    after = ((g.post - g.post_base) * g.n_post).sum()
    return 100.0 * before / (before + after) if before * after > 0 else float("nan")


def sign_test(a: pd.Series, b: pd.Series) -> float:
    """The two-sided sign test's p-value of seeds above against seeds below (ties left out;
    1.0 when every seed ties): how often chance alone splits the seeds at least this
    unevenly."""
    above, below = int((a > b).sum()), int((a < b).sum())
    return float(binomtest(above, above + below, 0.5).pvalue) if above + below else 1.0


def summary(df: pd.DataFrame) -> pd.DataFrame:
    """Per profile, environment and model: the relative change of the mean return over
    seeds, in percent of the uniform runs' mean over the same episodes, before and after."""
    def change(a: pd.Series, b: pd.Series) -> float:
        return 100.0 * (a.mean() - b.mean()) / abs(b.mean())

    out = []
    for (profile, env, model), g in df.groupby(["profile", "env", "model"], sort=True):
        out.append({"profile": profile, "env": env, "model": model, "seeds": len(g),
                    "first weighted episode": f"{g.start.min()}-{g.start.max()}",
                    "before: change %": round(change(g.pre, g.pre_base), 1),
                    "before: seeds above": f"{int((g.pre > g.pre_base).sum())}/{len(g)}",
                    "before: sign p": round(sign_test(g.pre, g.pre_base), 3),
                    "after: change %": round(change(g.post, g.post_base), 1),
                    "after: seeds above": f"{int((g.post > g.post_base).sum())}/{len(g)}",
                    "after: sign p": round(sign_test(g.post, g.post_base), 3),
                    "gap before, % of the run's": round(share_before(g), 0)})
    return pd.DataFrame(out)


def whole_runs(df: pd.DataFrame, reps: int = DEFAULT_REPS, seed: int = 0, reading: str | None = None) -> pd.DataFrame:
    """Whole-run AS, per profile and environment: each variant against uniform replay and,
    where the flat control ran, ERCI and its placebo against the flat control (the weights'
    effect, given a history shared up to them): P(A > B) and the relative AS change, with
    95 % bootstrap intervals over seeds. Each interval draws from the verdict's own named
    stream (erci.analysis.stats.stream, keyed by the two arms and the environment), so a
    comparison the verdict also makes over the same runs gets the verdict's interval. With
    ``reading`` (the runs other than uniform are that reading's of the readings study) their
    arms are keyed as erci.analysis.readings keys them (``<arm>@<reading>``), so the rows
    equal readings.md's."""
    tag = f"@{reading}" if reading else ""
    out = []
    for (profile, env), g in df.groupby(["profile", "env"], sort=True):
        arms = {a: h.set_index("seed")["AS"] for a, h in g.groupby("arm")}
        names = dict(zip(g["arm"], g["model"], strict=False))
        pairs = [(a, f"{h['algo'].iloc[0]}-uniform", "uniform", h.set_index("seed")["AS_base"])
                 for a, h in g.groupby("arm")]
        for (algo, a), _ in g.groupby(["algo", "arm"], sort=True):
            flat = f"{algo}-erci_flat"
            if flat in arms and a != flat:
                pairs.append((a, flat, names[flat], arms[flat]))
        for a, b_arm, b_name, b in pairs:
            x, y = arms[a].to_numpy(), b.to_numpy()
            key_a, key_b = a + tag, b_arm if b_arm.endswith("-uniform") else b_arm + tag
            poi, lo, hi = stratified_poi([x], [y], stream(seed, "poi", "AS", key_a, key_b, env), reps)
            ch, clo, chi = stratified_relative_change([x], [y], stream(seed, "change", "AS", key_a, key_b, env), reps)
            out.append({"profile": profile, "env": env, "A": names[a], "B": b_name, "seeds": f"{len(x)}/{len(y)}",
                        "P(A > B)": f"{poi:.2f} [{lo:.2f}, {hi:.2f}]",
                        "AS change %": f"{ch:+.1f} [{clo:+.1f}, {chi:+.1f}]"})
    return pd.DataFrame(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", type=Path, nargs="+",
                    help="trees of runs, taken together, e.g. results/reference/raw/paper/highway "
                         "results/reference/controls/raw/paper/highway")
    ap.add_argument("--per-seed", action="store_true", help="also print every run's windows")
    ap.add_argument("--reading", metavar="NAME",
                    help="the runs other than uniform are the readings study's reading NAME: their whole-run "
                         "intervals are drawn as readings.md draws that reading's")
    args = ap.parse_args()
    try:
        df = windows(*args.runs)
    except ValueError as exc:  # a damaged record or a run without its uniform peer
        raise SystemExit(f"error: {exc}") from exc
    if args.per_seed:
        print(df.drop(columns="arm").round(1).to_string(index=False), end="\n\n")
    print(summary(df).to_string(index=False))
    print("\nwhole runs (AS):")
    print(whole_runs(df, reading=args.reading).to_string(index=False))
    print("\nbefore: the episodes before the run's first non-uniform causal weights (the flat control's: where "
          "ERCI would take them, its first analysis with a TSCF strength; each batch element "
          "is any transition with probability 1/N, as in uniform replay; the gap is chance plus ERCI's "
          "stratified draws); after: from that episode on. Change: of the mean return over seeds, against "
          "the same seed's uniform run over the same episodes. Sign p: the two-sided sign test of seeds above "
          "against below. Gap before: the share of the whole-run "
          "difference in summed return (all episodes and seeds) that accrues before the weights "
          "(NaN where the two parts differ in sign).")


if __name__ == "__main__":
    main()
