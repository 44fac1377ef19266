"""Numbers in prose, generated from the committed files they come from.

A Markdown file holds a generated block between two markers,

    <!-- generated:NAME -->
    ...
    <!-- /generated:NAME -->

and NAME is one of :data:`BLOCKS`, a function from the committed results to the block's
text. ``--write`` rewrites every block of the given files, ``--check`` (what the tests
run) fails naming the file and block whose text differs from what the files give:

    python -m erci.analysis.snippets --write README.md docs/results-paper.md
    python -m erci.analysis.snippets --check README.md docs/results-paper.md
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd

from erci.analysis.dose import LITERAL, MIN_SEEDS
from erci.analysis.power import LABELS, summary
from erci.analysis.same_cpu import rerun_whole

REFERENCE = Path("results/reference")
PAPER_VERDICT = REFERENCE / "tables" / "paper" / "verdict" / "verdict.csv"
ENV_ORDER = ("reacher", "highway", "humanoid", "intersection")
ENV_TITLES = {"reacher": "Reacher", "highway": "Highway (fast-v0)", "humanoid": "Humanoid",
              "intersection": "Intersection", "all": "all four", "racetrack_pilot": "Racetrack (pilot, capped)"}
CLAIM_ORDER = ("DDPG-ERCI vs DDPG", "TD3-ERCI vs TD3", "DDPG-PERCI vs DDPG-PER", "TD3-PERCI vs TD3-PER",
               "DDPG-ERCI vs DDPG-ERCI placebo", "TD3-ERCI vs TD3-ERCI placebo")
PILOT_VERDICT = REFERENCE / "tables" / "racetrack_pilot" / "verdict" / "verdict.csv"
PILOT_SCOPE = "racetrack_pilot"
MARK = re.compile(r"(<!-- generated:(?P<name>[a-z0-9_]+) -->\n)(?P<body>.*?)(<!-- /generated:(?P=name) -->)", re.S)


def _num(x: float, digits: int = 2) -> str:
    """A number as the tables print it, with a real minus sign."""
    return f"{x:.{digits}f}".replace("-", "−")


def _sig(x: float) -> str:
    """Three significant digits, a real minus sign."""
    return f"{x:.3g}".replace("-", "−")


def _pct(x: float) -> str:
    return f"{x:+.1f} %".replace("-", "−")


def short_label(label: str) -> str:
    """A verdict row's label as the README's table shows it."""
    if label in LABELS[:2]:
        return f"**{label}**"
    if label == LABELS[2]:
        return "gain excluded"
    m = re.search(r"power (\d\.\d\d)", label)
    return f"undecided, power {m.group(1)}" if m else "undecided"


def verdict_table(root: Path = REFERENCE) -> str:
    """The README's answer table: per claim and environment, P(A > B) [CI]; our AS change
    (the paper's); the row's label."""
    v = pd.read_csv(root / PAPER_VERDICT.relative_to(REFERENCE))
    scopes = [e for e in ENV_ORDER if e in set(v["scope"])] + ["all"]
    pilot_path = root / PILOT_VERDICT.relative_to(REFERENCE)
    if pilot_path.exists():  # the Racetrack pilot: a column of its own, apart from 'all'
        p = pd.read_csv(pilot_path)
        v = pd.concat([v, p[p["scope"] == "racetrack"].assign(scope=PILOT_SCOPE)], ignore_index=True)
        scopes.append(PILOT_SCOPE)
    lines = ["| claim | " + " | ".join(ENV_TITLES.get(s, s) for s in scopes) + " |",
             "|---|" + "---|" * len(scopes)]
    for claim in CLAIM_ORDER:
        rows = v[v["claim"] == claim].set_index("scope")
        if rows.empty or set(rows.index) == {PILOT_SCOPE}:
            continue
        cells = []
        for s in scopes:
            if s not in rows.index:
                cells.append("—")
                continue
            r = rows.loc[s]
            cell = f"{_num(r['poi'])} [{_num(r['poi_lo'])}, {_num(r['poi_hi'])}]"
            if np.isfinite(r.get("paper_gain_pct", np.nan)):
                cell += f"; {_pct(r['change_pct'])} ({_pct(r['paper_gain_pct'])}); {short_label(r['label'])}"
            cells.append(cell)
        name = claim.replace("-ERCI placebo", " placebo").replace(" vs DDPG placebo", " vs placebo")
        name = name.replace(" vs TD3 placebo", " vs placebo")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def verdict_power_sentence(root: Path = REFERENCE) -> str:
    """How many of the paper verdict's rows could see the paper's gain, and which exclude it."""
    v = pd.read_csv(root / PAPER_VERDICT.relative_to(REFERENCE))
    out = v[(v["scope"] != "all") & v["paper_gain_outside"].astype(bool)]
    by_env = []
    for env in ENV_ORDER:
        claims = [c.split(" vs ")[0] for c in CLAIM_ORDER if c in set(out[out["scope"] == env]["claim"])]
        if claims:
            by_env.append(f"{', '.join(claims)} on {ENV_TITLES[env].split(' (')[0]}")
    text = summary(v)
    if by_env:
        text += f" The paper's gain lies outside our interval for {'; '.join(by_env)}."
    return text + "\n"


def verdict_power_table(root: Path = REFERENCE) -> str:
    """Per claim row with a paper gain: what the row could see (docs/results-paper.md)."""
    v = pd.read_csv(root / PAPER_VERDICT.relative_to(REFERENCE))
    v = v[np.isfinite(v["paper_gain_pct"].astype(float))]
    order = {s: i for i, s in enumerate([*ENV_ORDER, "all"])}
    v = v.assign(_c=v["claim"].map({c: i for i, c in enumerate(CLAIM_ORDER)}), _s=v["scope"].map(order))
    lines = ["| claim | env | P(A > B) | AS change | paper | Welch Δ AS | power (rule / Welch) | seeds for 80 % "
             "| null rate | label |", "|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in v.sort_values(["_c", "_s"]).iterrows():
        welch = (f"{_sig(r['welch_diff'])} [{_sig(r['welch_lo'])}, {_sig(r['welch_hi'])}]"
                 if np.isfinite(r["welch_lo"]) else "—")
        n80 = f"{int(r['seeds_80']):,}" if np.isfinite(r["seeds_80"]) else "none"
        lines.append(f"| {r['claim']} | {ENV_TITLES.get(r['scope'], r['scope'])} | {_num(r['poi'])} "
                     f"[{_num(r['poi_lo'])}, {_num(r['poi_hi'])}] | {_pct(r['change_pct'])} "
                     f"[{_pct(r['change_lo'])[:-2]}, {_pct(r['change_hi'])[:-2]}] | {_pct(r['paper_gain_pct'])} "
                     f"| {welch} | {_num(r['power_rule'])} / {_num(r['power_welch'])} | {n80} "
                     f"| {r['null_rate']:.3f} | {r['label']} |")
    return "\n".join(lines) + "\n"


DOSE_SUMMARY = REFERENCE / "tables" / "dose" / "summary.csv"
DOSE_ORDER = ("baseline", "flat", "committed", "eta1", "eta1_t0.25", "eta1_t0.1", "eta1_literal", "literal", "warmup")


def _seeds(r: pd.Series) -> str:
    n = int(r["seeds"])
    return f"{n} seed" + ("" if n == 1 else "s")


def _change(r: pd.Series) -> str:
    """An arm's AS change against TD3 with its interval (none below the verdict's 5 seeds)."""
    if not np.isfinite(r.get("change_pct", np.nan)):
        return "—"
    if not np.isfinite(r["change_lo"]):
        return f"{_pct(r['change_pct'])} (too few seeds for an interval)"
    return f"{_pct(r['change_pct'])} [{_pct(r['change_lo'])[:-2]}, {_pct(r['change_hi'])[:-2]}]"


def dose_table(root: Path = REFERENCE) -> str:
    """docs/results-dose.md's table: per environment and arm, seeds, AS, its change against
    TD3 (uniform) with a 95 % bootstrap interval, P(arm > TD3), the smallest change the
    design would detect with 80 % power, and the median dose."""
    v = pd.read_csv(root / DOSE_SUMMARY.relative_to(REFERENCE))
    v = v.assign(_e=v["env"].map({e: i for i, e in enumerate(ENV_ORDER)}),
                 _a=v["arm"].map({a: i for i, a in enumerate(DOSE_ORDER)}))
    lines = ["| env | arm | seeds | AS | change vs TD3 | P(arm > TD3) | detectable (80 %) | median redirected share "
             "| CPU |", "|---|---|---|---|---|---|---|---|---|"]
    for _, r in v.sort_values(["_e", "_a"]).iterrows():
        arm = f"**{r['arm']}** (control)" if bool(r["control"]) else r["arm"]
        change, poi = _change(r), "—"
        if np.isfinite(r.get("poi", np.nan)):
            poi = _num(r["poi"]) + (f" [{_num(r['poi_lo'])}, {_num(r['poi_hi'])}]" if np.isfinite(r["poi_lo"]) else "")
        mde = f"±{r['detectable_pct']:.1f} %" if np.isfinite(r.get("detectable_pct", np.nan)) else "—"
        lines.append(f"| {ENV_TITLES.get(r['env'], r['env'])} | {arm} | {int(r['seeds'])} | {_num(r['AS'])} "
                     f"| {change} | {poi} | {mde} | {_num(r['median_share'])} | {r['cpus']} |")
    return "\n".join(lines) + "\n"


def dose_answer(root: Path = REFERENCE) -> str:
    """What the dose study shows so far, per environment, in one sentence each."""
    v = pd.read_csv(root / DOSE_SUMMARY.relative_to(REFERENCE))
    out = []
    for env in [e for e in ENV_ORDER if e in set(v["env"])]:
        cell = v[(v["env"] == env) & (v["arm"] != "baseline")]
        base = v[(v["env"] == env) & (v["arm"] == "baseline")]
        parts = []
        for _, r in cell.sort_values("median_share").iterrows():
            if not np.isfinite(r.get("change_pct", np.nan)):
                continue
            what = "the known-harm control" if bool(r["control"]) else r["arm"]
            verdict = "" if not np.isfinite(r["poi_lo"]) else f", {r['outcome']}"
            parts.append(f"{what} (median share {_num(r['median_share'])}, {_seeds(r)}) "
                         f"{_change(r)}{verdict}")
        if parts:
            n = int(base["seeds"].iloc[0]) if len(base) else 0
            mde = cell["detectable_pct"].dropna() if "detectable_pct" in cell else pd.Series(dtype=float)
            sees = (f"; the Welch test would detect ±{mde.min():.0f}–{mde.max():.0f} % with 80 % power at the rows "
                    f"with {MIN_SEEDS} seeds") if len(mde) else ""
            out.append(f"- **{ENV_TITLES[env].split(' (')[0]}** (against TD3, {n} seeds{sees}): " + "; ".join(parts)
                       + ".")
    return "\n".join(out) + "\n"


DOSE_PATH = ("eta1", "eta1_t0.25", "eta1_t0.1", "eta1_literal")  # scripts/dose_study.py's PATH
PATH_TARGET = 0.5


def dose_path(root: Path = REFERENCE) -> str:
    """docs/results-dose.md's sentence per environment on where ERCI's dose path stands:
    the target share reached, the path ended below it (and what holds the share there), or
    the doses still to come."""
    v = pd.read_csv(root / DOSE_SUMMARY.relative_to(REFERENCE))
    out = []
    for env in [e for e in ENV_ORDER if e in set(v["env"])]:
        have = v[(v["env"] == env) & v["arm"].isin(DOSE_PATH)].set_index("arm")
        done = [d for d in DOSE_PATH if d in have.index]
        if not done:
            continue
        name = ENV_TITLES[env].split(" (")[0]
        shares = ", ".join(f"{d} {_num(have.loc[d, 'median_share'])}" for d in done)
        reached = [d for d in done if have.loc[d, "median_share"] >= PATH_TARGET]
        last = have.loc[done[-1]]
        lo, hi = int(have.loc[done, "seeds"].min()), int(have.loc[done, "seeds"].max())
        seeds = f"{lo} seed{'s' if hi > 1 else ''} per dose" if lo == hi else f"{lo}–{hi} seeds per dose"
        if reached:
            text = f"the path reached a median share of {PATH_TARGET} at {reached[0]}"
        elif done[-1] == DOSE_PATH[-1]:
            top = max(done, key=lambda d: have.loc[d, "median_share"])
            text = (f"the path ended at {done[-1]} below {PATH_TARGET}, its largest share at {top} (median TV(w, q) "
                    f"{_num(have.loc[top, 'median_tv'])}, median μ {_num(have.loc[top, 'median_mu'])})")
            # the doses at the end of the path whose weights are already as far from q as they get
            flat = len(done)
            while flat > 1 and abs(have.loc[done[flat - 2], "median_tv"] - last["median_tv"]) < 0.01:
                flat -= 1
            if flat < len(done):
                text += (f"; from {done[flat - 1]} on the median TV(w, q) stays at {_num(last['median_tv'])}, so "
                         "sharper weights redirect no more")
        else:
            text = f"the path goes on ({DOSE_PATH[len(done)]} next), below {PATH_TARGET} so far"
        out.append(f"- **{name}**: median redirected share {shares} ({seeds}); {text}.")
    return "\n".join(out) + "\n" if out else "No dose of the path is committed yet.\n"


def dose_control(root: Path = REFERENCE) -> str:
    """The README's sentence on the positive control and the largest ERCI dose run so far."""
    v = pd.read_csv(root / DOSE_SUMMARY.relative_to(REFERENCE))
    parts = []
    for env in [e for e in ENV_ORDER if e in set(v["env"])]:
        c = v[(v["env"] == env) & v["control"].astype(bool)]
        doses = v[(v["env"] == env) & ~v["control"].astype(bool) & ~v["arm"].isin(["baseline", "flat"])]
        if c.empty:
            continue
        r = c.iloc[0]
        text = (f"on {ENV_TITLES[env].split(' (')[0]} it redirects a median {_num(r['median_share'])} of the draws "
                f"and changes AS by {_change(r)} ({_seeds(r)}; {r.get('outcome', '—')})")
        # the largest dose with an interval (the verdict's 5 seeds) says more than a larger one without
        full = doses[doses["seeds"].astype(int) >= MIN_SEEDS]
        if len(doses):
            d = (full if len(full) else doses).sort_values("median_share").iloc[-1]
            which = f"ERCI's largest dose at {MIN_SEEDS} seeds" if len(full) else "ERCI's largest dose run so far"
            text += (f", while {which} ({d['arm']}, median share {_num(d['median_share'])}, "
                     f"{_seeds(d)}) changes it by {_change(d)}")
        parts.append(text)
    if not parts:
        return "No positive-control cell is committed yet.\n"
    return "The known-harm positive control (the causal half of the batch on the random warm-up only): " + \
        "; ".join(parts) + ".\n"


def record_schema(root: Path = REFERENCE) -> str:
    """docs/causal.md's table of the causal record's keys (erci.causal.records.SCHEMA)."""
    from erci.causal.records import SCHEMA

    lines = ["| key | type | in | meaning |", "|---|---|---|---|"]
    for key, spec in SCHEMA.items():
        kind = {"fallback": "every record", "tscfs": "records with TSCFs", "ok": "complete analyses"}[spec.kind]
        lines.append(f"| `{key}` | {spec.type} | {kind}{' (optional)' if spec.optional else ''} | {spec.meaning} |")
    return "\n".join(lines) + "\n"


PAPER_RUNS_CSV = REFERENCE / "tables" / "paper" / "runs.csv"
PLAN_SEEDS = (10, 20, 40)
AFFORDABLE_SEEDS = 20  # issue 41's ceiling per arm for a row's further seeds


def seed_plan(root: Path = REFERENCE) -> str:
    """docs/results-paper.md's table for fixing seed counts in advance (issue 41): per
    per-environment claim row, the Welch power at the paper's gain with more seeds per
    arm, from the committed per-seed spreads (runs.csv) and erci/data/paper_table1.csv."""
    from erci.analysis.power import PaperGains, welch_power
    from erci.analysis.tables import load_paper_table1

    runs = pd.read_csv(root / PAPER_RUNS_CSV.relative_to(REFERENCE))
    runs = runs.assign(arm=runs["algo"] + "-" + runs["buffer"])
    v = pd.read_csv(root / PAPER_VERDICT.relative_to(REFERENCE))
    v = v[(v["scope"] != "all") & np.isfinite(v["paper_gain_pct"].astype(float))]
    gains = PaperGains(load_paper_table1())
    head = " | ".join(f"power at {n}" for n in PLAN_SEEDS)
    from erci.analysis.seeds import REGISTERED

    registered = {(r.claim, r.env): r.per_arm for r in REGISTERED}
    lines = [f"| claim | env | seeds now | {head} | seeds for 80 % | at the paper's gain |",
             "|---|---|---|" + "---|" * len(PLAN_SEEDS) + "---|---|"]
    order = {c: i for i, c in enumerate(CLAIM_ORDER)}
    for _, r in v.assign(_c=v["claim"].map(order), _e=v["scope"].map({e: i for i, e in enumerate(ENV_ORDER)})) \
            .sort_values(["_c", "_e"]).iterrows():
        a = runs[(runs["env"] == r["scope"]) & (runs["arm"] == r["A"])]["AS"].to_numpy(float)
        b = runs[(runs["env"] == r["scope"]) & (runs["arm"] == r["B"])]["AS"].to_numpy(float)
        delta = gains.gain(r["A"], r["B"], r["scope"]) * abs(b.mean())
        powers = " | ".join(_num(welch_power(delta, a.std(ddof=1), b.std(ddof=1), n, n)) for n in PLAN_SEEDS)
        n80 = f"{int(r['seeds_80']):,}" if np.isfinite(r["seeds_80"]) else "none"
        need = r["seeds_80"] if np.isfinite(r["seeds_80"]) else np.inf
        verdict = ("decidable now" if need <= r["seeds_A"] else
                   f"decidable at {int(need)} per arm" if need <= AFFORDABLE_SEEDS else
                   f"no affordable count (over {AFFORDABLE_SEEDS} per arm)")
        if (r["claim"], r["scope"]) in registered:
            verdict += f"; registered at {registered[(r['claim'], r['scope'])]}"
        lines.append(f"| {r['claim']} | {ENV_TITLES.get(r['scope'], r['scope'])} | {int(r['seeds_A'])} | {powers} "
                     f"| {n80} | {verdict} |")
    return "\n".join(lines) + "\n"


SEED_PROGRESS = REFERENCE / "tables" / "seeds" / "progress.csv"


def seed_progress(root: Path = REFERENCE) -> str:
    """docs/results-paper.md's table of the registered seed rows (issue 41): the count fixed
    in advance, the AMD seeds committed per arm, and the row's numbers so far (intervals from
    the verdict's minimum seed count per arm on)."""
    path = root / SEED_PROGRESS.relative_to(REFERENCE)
    if not path.exists():
        return "No registered row has a committed verdict yet (`make seeds-reference`).\n"
    v = pd.read_csv(path)
    lines = ["| claim | env | registered per arm | AMD seeds (A / B) | status | P(A > B) | AS change | paper | label |",
             "|---|---|---|---|---|---|---|---|---|"]
    for _, r in v.iterrows():
        if not np.isfinite(r.get("poi", np.nan)):
            poi = change = paper = label = "—"
        else:
            paper, label = _pct(r["paper_gain_pct"]), r["label"]
            if min(int(r["seeds_A"]), int(r["seeds_B"])) < MIN_SEEDS:
                poi, change = _num(r["poi"]), f"{_pct(r['change_pct'])} (too few seeds for an interval)"
            else:
                poi = f"{_num(r['poi'])} [{_num(r['poi_lo'])}, {_num(r['poi_hi'])}]"
                change = f"{_pct(r['change_pct'])} [{_pct(r['change_lo'])[:-2]}, {_pct(r['change_hi'])[:-2]}]"
        lines.append(f"| {r['claim']} | {ENV_TITLES.get(r['env'], r['env'])} | {int(r['registered_per_arm'])} "
                     f"| {int(r['seeds_A'])} / {int(r['seeds_B'])} | {r['status']} | {poi} | {change} | {paper} "
                     f"| {label} |")
    return "\n".join(lines) + "\n"


def seed_progress_sentence(root: Path = REFERENCE) -> str:
    """The README's one line on the registered seed counts (issue 41), how far each is, and
    a complete row's verdict in the answer table's form."""
    path = root / SEED_PROGRESS.relative_to(REFERENCE)
    if not path.exists():
        return "No registered seed row is committed yet.\n"
    parts = []
    for _, r in pd.read_csv(path).iterrows():
        n = min(int(r["seeds_A"]), int(r["seeds_B"]))
        state = "interim"
        if r["status"] == "complete":  # its verdict, as the README's answer table gives a row's
            state = (f"done: {_num(r['poi'])} [{_num(r['poi_lo'])}, {_num(r['poi_hi'])}]; "
                     f"{_pct(r['change_pct'])} ({_pct(r['paper_gain_pct'])}); {short_label(r['label'])}")
        parts.append(f"{ENV_TITLES.get(r['env'], r['env']).split(' (')[0]} {r['claim']} {n} of "
                     f"{int(r['registered_per_arm'])} ({state})")
    return "Seeds fixed in advance (issue 41; AMD seeds per arm): " + "; ".join(parts) + ".\n"


READINGS = REFERENCE / "tables" / "readings"


def _arm_cpus(*arm_dirs: Path, runs: tuple[Path, ...] = ()) -> str:
    """The CPU types an arm's runs recorded (those of ``arm_dirs`` and ``runs``), with their
    counts ("AMD family 25 model 1 (5)")."""
    from erci.analysis.readings import cpu_counts, cpu_of

    dirs = [*runs, *(d for a in arm_dirs for d in sorted(a.glob("seed_*")))]
    return cpu_counts(pd.Series([cpu_of(d) for d in dirs], dtype=object)) or "none"


def _poi_change(r: pd.Series) -> str:
    """A readings row as 'P [CI]; AS change [CI]', without intervals below the verdict's seeds."""
    if not bool(r["min_seeds_met"]):
        n = int(min(r["seeds_A"], r["seeds_B"]))
        return f"{_num(r['poi'])}; {_pct(r['AS'])} (no CI: {n} seed{'s' if n != 1 else ''})"
    return (f"{_num(r['poi'])} [{_num(r['poi_lo'])}, {_num(r['poi_hi'])}]; "
            f"{_pct(r['AS'])} [{_pct(r['AS_lo'])[:-2]}, {_pct(r['AS_hi'])[:-2]}]")


def literal_reading(root: Path = REFERENCE) -> str:
    """docs/results-readings.md's table of the paper's literal weights on every model
    (``buffer.strength_scale=none``): per model and environment the seeds, the median
    redirected share (committed reading -> literal), the readings' verdict against the
    baseline and against the committed reading, each with its runs' CPU types, and the same
    from readings_same_cpu where that swaps the arm for its whole rerun on AMD EPYC."""
    tables = root / READINGS.relative_to(REFERENCE)
    rows = pd.read_csv(tables / "readings.csv")
    same = pd.read_csv(tables.parent / "readings_same_cpu" / "readings.csv")
    causal = pd.read_csv(tables / "causal.csv")
    paper = root / "raw" / "paper"

    def pick(v: pd.DataFrame, a: str, b: str, env: str) -> pd.Series | None:
        hit = v[(v["reading"] == LITERAL) & (v["A"] == a) & (v["B"] == b) & (v["scope"] == env) & (v["cpu"] == "all")]
        return hit.iloc[0] if len(hit) else None

    def share(reading: str, env: str, arm: str) -> str:
        hit = causal[(causal["reading"] == reading) & (causal["env"] == env) & (causal["arm"] == arm)]
        return _num(float(hit["median_share"].iloc[0])) if len(hit) and np.isfinite(hit["median_share"].iloc[0]) \
            else "—"

    def against(mine: str, other: str, env: str) -> str:
        r = pick(rows, mine, other, env)
        if r is None:
            return "—"
        # the readings' baselines: the paper's arm and, for a baseline, the roots make
        # readings-tables adds (controls, extra seeds; mk/study.mk READINGS_BASELINES)
        extra = [root / g / "raw" / "paper" / env / other for g in ("controls", "extra_seeds")] \
            if other.endswith("-uniform") else []
        text = f"{_poi_change(r)} ({_arm_cpus(paper / env / other, *extra)})"
        swapped = rerun_whole(root, env, other)
        rerun = pick(same, mine, other, env) if swapped else None
        if rerun is not None:
            text += f"; rerun: {_poi_change(rerun)} ({_arm_cpus(*extra, runs=tuple(swapped))})"
        return text

    lines = ["| model | env | seeds | median redirected share: committed → literal | vs the baseline (its CPU; "
             "rerun: its whole rerun, readings_same_cpu) | vs the committed reading (same) | literal runs' CPU |",
             "|---|---|---|---|---|---|---|"]
    lit = rows[(rows["reading"] == LITERAL) & rows["A"].str.endswith(f"@{LITERAL}") & (rows["scope"] != "all")]
    for algo in ("ddpg", "td3"):
        arm, mine = f"{algo}-erci", f"{algo}-erci@{LITERAL}"
        for env in [e for e in ENV_ORDER if e in set(lit[lit["A"] == mine]["scope"])]:
            r = pick(rows, mine, f"{algo}-uniform", env)
            if r is None:
                continue
            lines.append(f"| {algo.upper()}-ERCI | {ENV_TITLES.get(env, env)} | {int(r['seeds_A'])} "
                         f"| {share('committed', env, arm)} → {share(LITERAL, env, arm)} "
                         f"| {against(mine, f'{algo}-uniform', env)} | {against(mine, arm, env)} "
                         f"| {_arm_cpus(root / 'readings' / LITERAL / 'raw' / 'paper' / env / arm)} |")
    return "\n".join(lines) + "\n"


BLOCKS: dict[str, Callable[[Path], str]] = {
    "literal_reading": literal_reading,
    "seed_progress_sentence": seed_progress_sentence,
    "seed_progress": seed_progress,
    "seed_plan": seed_plan,
    "record_schema": record_schema,
    "dose_control": dose_control,
    "dose_answer": dose_answer,
    "dose_path": dose_path,
    "dose_table": dose_table,
    "verdict_power_table": verdict_power_table,
    "verdict_table": verdict_table,
    "verdict_power": verdict_power_sentence,
}


def render(text: str, root: Path = REFERENCE, path: str = "") -> str:
    """``text`` with every generated block rewritten from the files under ``root``."""
    def sub(m: re.Match[str]) -> str:
        name = m.group("name")
        if name not in BLOCKS:
            raise ValueError(f"{path}: unknown generated block {name!r} (known: {', '.join(BLOCKS)})")
        return m.group(1) + BLOCKS[name](root) + m.group(4)

    return MARK.sub(sub, text)


def stale(path: Path, root: Path = REFERENCE) -> list[str]:
    """The names of ``path``'s generated blocks whose text differs from the files."""
    text = path.read_text()
    fresh = render(text, root, str(path))
    old = {m.group("name"): m.group("body") for m in MARK.finditer(text)}
    new = {m.group("name"): m.group("body") for m in MARK.finditer(fresh)}
    return [n for n in old if old[n] != new[n]]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.snippets", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", type=Path, nargs="+")
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--write", action="store_true", help="rewrite the generated blocks")
    mode.add_argument("--check", action="store_true", help="fail if a generated block is out of date")
    ap.add_argument("--reference", type=Path, default=REFERENCE)
    args = ap.parse_args(argv)
    bad = 0
    for f in args.files:
        if args.write:
            f.write_text(render(f.read_text(), args.reference, str(f)))
            continue
        for name in stale(f, args.reference):
            print(f"{f}: generated block {name!r} differs from the committed files "
                  f"(python -m erci.analysis.snippets --write {f})", file=sys.stderr)
            bad += 1
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
