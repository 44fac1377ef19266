"""Tables 1-3 of the paper, ours beside the paper's, as CSV, Markdown and LaTeX.

    python -m erci.analysis.tables --runs results/raw/quick --out results/tables/quick
    python -m erci.analysis.tables --table1 erci/data/paper_table1.csv --out /tmp/paper_tables

Table 1 is laid out like the paper's: models x environments, one block per metric, each
cell our mean over seeds (± std) with the paper's value beside it; ``table1.csv`` holds
every statistic in long form (mean, std, n seeds, min, max, a Student-t 95 % CI where
n >= 3, SAS floor counts). Table 2: per metric, the relative change (new - base) / |base|
of X-ERCI over X in percent, averaged over the environments; Table 3: the same for
X-PERCI over X-PER. For SAS lower is better.

Statistics say what they are. Every cell reports its number of seeds. A Table 2/3 entry
built from runs carries the 2.5-97.5 percentiles of a bootstrap over seeds (resampled
within each cell); with fewer than ``MIN_SEEDS_CI`` seeds in some cell those percentiles
are the extremes of a handful of resampled means, so they are reported as a *range* and no
significance is claimed. SAS cannot be smaller than the moving-average window: a cell whose
every run sits there is flagged, and Tables 2/3 say in how many environments both models
of a pair sit at that floor (a change of 0 by construction).

With ``--table1`` the numbers are the input file's, labelled "input", not "ours".
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pandas as pd

from erci.analysis.metrics import HIGHER_IS_BETTER, METRICS
from erci.analysis.noise import table_noise_floor
from erci.analysis.runs import (
    ENVS,
    MODELS,
    add_envs_option,
    expected_envs,
    no_runs_error,
    of_envs,
    run_metrics,
    warn_absent_envs,
)
from erci.analysis.table1 import (
    MIN_SEEDS_CI,
    PAIRS_T2,
    PAIRS_T3,
    PAPER_T2,
    PAPER_T3,
    PAPER_TABLE1,
    NoiseFloor,
    load_paper_table1,
    relative_changes,
    seed_spread,
    t_interval,
    table1_from_runs,
)

__all__ = ["MIN_SEEDS_CI", "PAIRS_T2", "PAIRS_T3", "PAPER_T2", "PAPER_T3", "PAPER_TABLE1", "NoiseFloor",
           "load_paper_table1", "relative_changes", "seed_spread", "t_interval", "table1_from_runs"]

# Decimals per metric in Table 1 (the paper prints integers; our quick-profile scores are
# small, so AS/BS/SAS keep one decimal; ACS, a sum over episodes, none).
DECIMALS = {"AS": 1, "BS": 1, "SAS": 1, "ACS": 0}
ENV_TITLES = {"highway": "Highway", "intersection": "Intersection", "racetrack": "Racetrack",
              "reacher": "Reacher", "humanoid": "Humanoid"}
ARROW = {True: "↑", False: "↓"}
FLOOR_MARK = "‡"
FEW_SEEDS_MARK = "†"



# ---------------------------------------------------------------- formatting


def fmt_num(v: float, digits: int, minus: str = "−") -> str:
    """A number with fixed decimals, no thousands separator, a proper minus sign; — for NaN."""
    if not np.isfinite(v):
        return "—"
    s = f"{v:.{digits}f}"
    if s.startswith("-") and float(s) == 0:
        s = s[1:]  # no "−0.0"
    return s.replace("-", minus)


def fmt_paper(v: float, minus: str = "−") -> str:
    """The paper's value as printed (integers stay integers)."""
    if not np.isfinite(v):
        return "—"
    s = str(int(v)) if float(v).is_integer() else f"{v:g}"
    return s.replace("-", minus)


def fmt_pct(v: float, digits: int = 2, minus: str = "−") -> str:
    if not np.isfinite(v):
        return "—"
    return (f"{v:+.{digits}f}").replace("-", minus)


def _cell(r: pd.Series, minus: str, pm: str, floor_mark: str, few_mark: str) -> str:
    digits = DECIMALS[r["metric"]]
    if not np.isfinite(r["value"]):
        s = "—"
    else:
        s = fmt_num(r["value"], digits, minus)
        if np.isfinite(r.get("std", np.nan)):
            s += f" {pm} {fmt_num(r['std'], digits, minus)}"
        if r.get("at_floor", False):
            s += floor_mark
        if "n_expected" in r and r["n_seeds"] < r["n_expected"]:
            s += few_mark.format(n=int(r["n_seeds"]))
    if "paper" in r and np.isfinite(r["paper"]):
        s += f" ({fmt_paper(r['paper'], minus)})"
    return s


def table1_blocks(t1: pd.DataFrame, minus: str = "−", pm: str = "±", floor_mark: str = FLOOR_MARK,
                  few_mark: str = FEW_SEEDS_MARK + "n={n}") -> dict[str, pd.DataFrame]:
    """One models x environments frame per metric, cells 'mean ± std (paper)'."""
    rows = {(r["model"], r["env"], r["metric"]): r for _, r in t1.iterrows()}
    blocks = {}
    for metric in METRICS:
        df = pd.DataFrame(index=pd.Index(MODELS, name="model"))
        for env in ENVS:
            df[ENV_TITLES[env]] = [_cell(rows[(m, env, metric)], minus, pm, floor_mark, few_mark)
                                   if (m, env, metric) in rows else "—" for m in MODELS]
        blocks[metric] = df
    return blocks


def seeds_note(t1: pd.DataFrame, mark: str = FEW_SEEDS_MARK + "n=k") -> str:
    """How many seeds the cells hold, in words."""
    if "n_seeds" not in t1:
        return "seeds per cell not given"
    n = t1.drop_duplicates(["model", "env"])["n_seeds"]
    if n.nunique() == 1:
        return f"n = {int(n.iloc[0])} seeds in every cell"
    return f"n = {int(n.min())}–{int(n.max())} seeds per cell ({mark} marks a cell with only k)"


def to_markdown(df: pd.DataFrame) -> str:
    cols = [df.index.name or ""] + [str(c) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for idx, row in df.iterrows():
        lines.append("| " + " | ".join([str(idx)] + [str(v) for v in row.tolist()]) + " |")
    return "\n".join(lines)


def _tex_escape(s: str) -> str:
    return s.replace("%", r"\%").replace("&", r"\&").replace("_", r"\_")


def _tex_cell(s: str) -> str:
    """A Markdown-formatted cell for LaTeX: math minus and ±, marks as superscripts."""
    s = _tex_escape(s)
    s = s.replace("−", "$-$").replace(" ± ", r" $\pm$ ").replace("±", r"$\pm$").replace("—", "--")
    s = re.sub(FLOOR_MARK + r"(\d+|k)?", lambda m: rf"$^{{\ddagger{m.group(1) or ''}}}$", s)
    if FEW_SEEDS_MARK in s:
        head, _, tail = s.partition(FEW_SEEDS_MARK)
        n, _, rest = tail.partition(" ")
        s = head + rf"$^{{\dagger{n.replace('n=', '')}}}$" + (" " + rest if rest else "")
    return s


def latex_table(header: list[str], blocks: list[tuple[str | None, list[list[str]]]], caption: str,
                label: str, align: str, wide: bool = True) -> str:
    """A booktabs table: a header row, then blocks (an optional block title over its rows)."""
    env = "table*" if wide else "table"
    ncol = len(header)
    lines = [rf"\begin{{{env}}}[t]", r"\centering", r"\small", rf"\caption{{{caption}}}", rf"\label{{{label}}}",
             rf"\begin{{tabular}}{{{align}}}", r"\toprule", " & ".join(header) + r" \\"]
    for title, rows in blocks:
        lines.append(r"\midrule")
        if title is not None:
            lines.append(rf"\multicolumn{{{ncol}}}{{l}}{{{title}}} \\")
        lines += [" & ".join(r) + r" \\" for r in rows]
    lines += [r"\bottomrule", r"\end{tabular}", rf"\end{{{env}}}", ""]
    return "\n".join(lines)


def _n_runs(n: int) -> str:
    return f"{n} run" if n == 1 else f"{n} runs"


def _table1_column_by_env(per_run: pd.DataFrame, column: str) -> Iterator[tuple[str, pd.Series]]:
    """``column`` of Table 1's finished runs, environment by environment (ENVS order; an
    environment without such runs is left out): what the tables' notes say the runs ran on."""
    runs = per_run[per_run["complete"] & per_run["model"].isin(MODELS)]
    for env in ENVS:
        col = runs.loc[runs["env"] == env, column]
        if not col.empty:
            yield env, col


def env_ids_note(per_run: pd.DataFrame) -> str:
    """Which Gymnasium id each environment column's finished runs trained on, from their
    recorded configs (e.g. Highway on highway-fast-v0 rather than the paper's highway-v0).
    A column whose runs trained on different ids is named as mixed, with a warning: its
    mean would average two tasks."""
    if "env_id" not in per_run:
        return ""
    parts = []
    for env, col in _table1_column_by_env(per_run, "env_id"):
        ids = col.dropna().value_counts()
        listed = [f"{i} ({_n_runs(int(n))})" for i, n in ids.items()]
        if col.isna().any():
            listed.append(f"not recorded ({_n_runs(int(col.isna().sum()))})")
        if len(ids) > 1:
            print(f"warning: the {env} runs trained on different environments: {', '.join(listed)}",
                  file=sys.stderr)
            parts.append(f"{ENV_TITLES[env]} MIXED: {', '.join(listed)}")
        else:
            parts.append(f"{ENV_TITLES[env]} {', '.join(listed)}")
    return ("Environments as run (from each run's config.yaml): " + "; ".join(parts) + ".") if parts else ""


def cpus_note(per_run: pd.DataFrame) -> str:
    """Which CPU type each environment column's finished runs ran on, from their recorded
    provenance: runs are bit for bit reproducible only on one CPU type, so a column whose
    runs span two types is named as such (its runs are still draws of the same process:
    docs/reproducibility.md)."""
    if "cpu" not in per_run or per_run["cpu"].isna().all():
        return ""  # runs made before provenance was recorded (the quick reference)
    parts = []
    for env, col in _table1_column_by_env(per_run, "cpu"):
        counts = col.fillna("not recorded").value_counts()
        listed = ", ".join(f"{c} ({_n_runs(int(n))})" for c, n in sorted(counts.items()))
        types = col.dropna().nunique()
        parts.append(f"{ENV_TITLES[env]}{f' on {types} CPU models' if types > 1 else ''}: {listed}")
    return ("CPUs as run (from each run's provenance): " + "; ".join(parts) + ".") if parts else ""


def write_table1(out: Path, t1: pd.DataFrame, label: str, window: int, env_note: str = "") -> None:
    """table1.csv (long statistics), table1.md (one table per metric), table1.tex (booktabs);
    ``env_note`` (see :func:`env_ids_note`) is appended to the note under the tables."""
    out.mkdir(parents=True, exist_ok=True)
    t1.to_csv(out / "table1.csv", index=False)
    blocks = table1_blocks(t1)
    has_paper = "paper" in t1 and t1["paper"].notna().any()
    beside = " (the paper's value in parentheses)" if has_paper else ""
    floor = (f" {FLOOR_MARK}: every run of the cell sits at SAS's floor, the {window}-episode window "
             "(the first full window already reaches the run's mean), so SAS says nothing there.")
    note = (f"{label.capitalize()}: mean ± std over seeds{beside}; {seeds_note(t1)}; — no finished run."
            + floor + " Every statistic (n, std, min, max, t-interval where n ≥ 3, floor counts) "
            "is in table1.csv." + (f" {env_note}" if env_note else ""))
    md = ["# Table 1", ""]
    for metric, df in blocks.items():
        md += [f"## {metric} {ARROW[HIGHER_IS_BETTER[metric]]}", "", to_markdown(df), ""]
    md.append(note)
    (out / "table1.md").write_text("\n".join(md) + "\n")
    tex_blocks = []
    for metric, df in blocks.items():
        rows = [[m] + [_tex_cell(c) for c in df.loc[m].tolist()] for m in df.index]
        arrow = r"$\uparrow$" if HIGHER_IS_BETTER[metric] else r"$\downarrow$"
        tex_blocks.append((rf"\textbf{{{metric}}} {arrow}", rows))
    seeds = seeds_note(t1, r"$^{\dagger k}$").replace("–", "--")
    caption = (f"Training performance of ERCI across environments: {label} mean $\\pm$ std over seeds"
               f"{beside}; {seeds}. $^{{\\ddagger}}$ every run at SAS's floor ({window} episodes, the "
               "moving-average window)." + (f" {_tex_escape(env_note)}" if env_note else ""))
    (out / "table1.tex").write_text(latex_table(["Model"] + list(ENV_TITLES.values()), tex_blocks, caption,
                                                "tab:table1", "l" + "r" * len(ENVS)))


SAME_ENVS_ROW = "paper, same envs (its Table 1)"


def paper_over_our_envs(t1: pd.DataFrame, pairs: list[tuple[str, str]]) -> pd.DataFrame | None:
    """The paper's Table 2/3 entries recomputed from its own Table 1 over exactly the
    environments each of our entries averages (both models of the pair present in ours);
    None when ``t1`` carries no paper values. The printed entries average all five
    environments, so beside a partial grid they compare different things."""
    if "paper" not in t1:
        return None
    masked = t1.assign(value=np.where(np.isfinite(t1["value"].to_numpy(float)), t1["paper"], np.nan))
    return relative_changes(masked, pairs)


def changes_table(ours: pd.DataFrame, paper: dict[str, dict[str, float]], spread: pd.DataFrame | None,
                  label: str = "ours", noise_floor: NoiseFloor | None = None,
                  paper_same: pd.DataFrame | None = None, pilot: pd.DataFrame | None = None) -> pd.DataFrame:
    """Tables 2/3 as printed: a column per metric, and per model pair a row of our change,
    then (when known) its seed interval and its noise floor, then the paper's printed value
    and, where ours covers fewer than five environments, the paper's own change over the
    same environments (``paper_same``, from :func:`paper_over_our_envs`); last, with a
    ``pilot`` (:func:`pilot_rows`), the Racetrack pilot's change, apart from the
    average."""
    partial = bool((ours[[f"{m}_n_envs" for m in METRICS]] < len(ENVS)).to_numpy().any())
    rows = []
    for _, r in ours.iterrows():
        pair = f"{r['model']} vs {r['base']}" if "base" in r else str(r["model"])
        srow = spread[spread["model"] == r["model"]].iloc[0] if spread is not None else None
        change, interval, floor, printed = {}, {}, {}, {}
        for metric in METRICS:
            col = f"{metric} {ARROW[HIGHER_IS_BETTER[metric]]}"
            s = fmt_pct(r[metric])
            if np.isfinite(r[metric]):
                s += " %"
                if srow is not None and srow[f"{metric}_significant"]:
                    s += " *"
                if r[f"{metric}_n_envs"] < len(ENVS):
                    s += f" ({r[f'{metric}_n_envs']} envs)"
                if metric == "SAS" and r.get("SAS_n_floor_envs", 0):
                    s += f" {FLOOR_MARK}{int(r['SAS_n_floor_envs'])}"
            change[col] = s
            if srow is not None:
                lo, hi = srow[f"{metric}_lo"], srow[f"{metric}_hi"]
                interval[col] = f"[{fmt_pct(lo, 1)}, {fmt_pct(hi, 1)}]" if np.isfinite(lo) else "—"
            if noise_floor is not None:
                nf = noise_floor(str(r["model"]), metric)
                floor[col] = "—" if nf is None else f"±{nf:.1f} %"
            printed[col] = fmt_pct(paper[r["model"]][metric]) + " %"
        rows.append({"model": pair, "": label, **change})
        if srow is not None:
            n = int(min(srow[f"{m}_n_seeds_min"] for m in METRICS))
            kind = "95 % CI" if n >= MIN_SEEDS_CI else f"range, n = {n}"
            rows.append({"model": "", "": f"seed interval ({kind})", **interval})
        if noise_floor is not None:
            rows.append({"model": "", "": "noise floor", **floor})
        rows.append({"model": "", "": "paper (printed)", **printed})
        if paper_same is not None and partial:
            prow = paper_same[paper_same["model"] == r["model"]].iloc[0]
            same = {f"{m} {ARROW[HIGHER_IS_BETTER[m]]}":
                    (fmt_pct(prow[m]) + f" % ({prow[f'{m}_n_envs']} envs)") if np.isfinite(prow[m]) else "—"
                    for m in METRICS}
            rows.append({"model": "", "": SAME_ENVS_ROW, **same})
        if pilot is not None:
            rows.append(_pilot_row(pilot, pair))
    return pd.DataFrame(rows).set_index("model")


def pilot_rows(pilot: Path) -> pd.DataFrame:
    """The pilot's entries for Tables 2-3, from a pilot tables directory (erci.analysis.pilot's
    ``--out``): per claim its relative changes with seed intervals (verdict/improvements.csv),
    its seeds per arm and its cap."""
    impr = pd.read_csv(pilot / "verdict" / "improvements.csv")
    verdict = pd.read_csv(pilot / "verdict" / "verdict.csv")
    cells = pd.read_csv(pilot / "cells.csv")
    seeds = verdict[verdict["scope"] != "all"].set_index("claim")
    impr = impr.assign(seeds_A=impr["claim"].map(seeds["seeds_A"]), seeds_B=impr["claim"].map(seeds["seeds_B"]))
    caps = sorted({int(c) for c in cells["cap"].dropna()})
    return impr.assign(cap=", ".join(map(str, caps)))


def _pilot_row(pilot: pd.DataFrame, pair: str) -> dict[str, str]:
    """A model pair's Racetrack pilot row: its change [seed interval] per metric, or 'not run'."""
    hit = pilot[pilot["claim"] == pair]
    cols = [f"{m} {ARROW[HIGHER_IS_BETTER[m]]}" for m in METRICS]
    if hit.empty:
        return {"model": "", "": f"{PILOT_ROW} (cap {pilot['cap'].iloc[0]})", **dict.fromkeys(cols, "not run")}
    r = hit.iloc[0]
    n = min(int(r["seeds_A"]), int(r["seeds_B"]))
    kind = "" if n >= MIN_SEEDS_CI else "; interval: a range"
    label = f"{PILOT_ROW} (cap {r['cap']}; {int(r['seeds_A'])} / {int(r['seeds_B'])} seeds{kind})"
    cells = {f"{m} {ARROW[HIGHER_IS_BETTER[m]]}": (f"{fmt_pct(r[m])} % [{fmt_pct(r[f'{m}_lo'], 1)}, "
                                                   f"{fmt_pct(r[f'{m}_hi'], 1)}]") if np.isfinite(r[m]) else "—"
             for m in METRICS}
    return {"model": "", "": label, **cells}


def changes_note(label: str, spread: pd.DataFrame | None, has_floor: bool, noise: bool,
                 same_envs: bool = False) -> str:
    parts = [f"{label.capitalize()}: relative change (new − base) / |base| in percent, averaged over the "
             "environments; for SAS lower is better. The paper's row is its printed Table 2/3; its "
             "SAS signs disagree with its own Table 1 (e.g. TD3-ERCI: +7.28 % by the formula, printed "
             "−7.28 %): compare SAS in magnitude."]
    if same_envs:
        parts.append("The printed row averages all five environments; \"paper, same envs\" recomputes the "
                     "paper's change from its own Table 1 over the environments of our entry, the row to "
                     "compare with.")
    if spread is not None:
        n = int(min(spread[[f"{m}_n_seeds_min" for m in METRICS]].min()))
        if n >= MIN_SEEDS_CI:
            parts.append(f"Seed interval: 95 % bootstrap CI over seeds (≥ {n} per cell); * the CI excludes 0.")
        else:
            parts.append(f"Seed interval: the spread of a bootstrap over seeds (resampled within each cell), "
                         f"with as few as {n} seeds per cell: a range, not a 95 % CI, so no change is "
                         f"marked significant (that needs ≥ {MIN_SEEDS_CI} seeds per cell).")
    if has_floor:
        parts.append(f"{FLOOR_MARK}k: in k environments both models sit at SAS's floor (a change of 0 "
                     "by construction).")
    if noise:
        parts.append("Noise floor: how far the entry moves when only chance changes (erci.analysis.noise: "
                     "disjoint seed halves, or a rerun on other hardware where one exists); a change inside "
                     "it is not evidence.")
    return " ".join(parts)


def write_changes(out: Path, name: str, title: str, ours: pd.DataFrame, paper: dict[str, dict[str, float]],
                  spread: pd.DataFrame | None, label: str, noise_floor: NoiseFloor | None = None,
                  paper_same: pd.DataFrame | None = None, env_note: str = "",
                  pilot: pd.DataFrame | None = None) -> None:
    """<name>.csv (numbers), .md and .tex of Table 2 or 3; ``env_note`` (which environment ids
    the runs trained on, :func:`env_ids_note`) ends the note, as under Table 1."""
    out.mkdir(parents=True, exist_ok=True)
    raw = ours if spread is None else ours.merge(spread, on="model")
    if paper_same is not None:
        raw = raw.merge(paper_same[["model", *METRICS]].rename(columns={m: f"paper_same_envs_{m}" for m in METRICS}),
                        on="model")
    raw.to_csv(out / f"{name}.csv", index=False)
    df = changes_table(ours, paper, spread, label, noise_floor, paper_same, pilot)
    has_floor = "SAS_n_floor_envs" in ours and bool(ours["SAS_n_floor_envs"].sum())
    note = changes_note(label, spread, has_floor, noise_floor is not None,
                        same_envs=SAME_ENVS_ROW in set(df[""]))
    note = " ".join(n for n in (note, PILOT_NOTE if pilot is not None else "", env_note) if n)
    (out / f"{name}.md").write_text(f"# {title}\n\n" + to_markdown(df) + "\n\n" + note + "\n")
    header = ["Model", ""] + [_tex_escape(c).replace("↑", r"$\uparrow$").replace("↓", r"$\downarrow$")
                              for c in df.columns[1:]]
    blocks: list[tuple[str | None, list[list[str]]]] = []
    for i, row in zip(df.index, df.itertuples(index=False), strict=True):
        if i:  # a new model pair: a \midrule before it
            blocks.append((None, []))
        blocks[-1][1].append([_tex_escape(str(i))] + [_tex_cell(str(c)).replace(" *", "$^{*}$") for c in row])
    caption = _tex_cell(f"{title}. {note}").replace("≥", r"$\geq$")
    (out / f"{name}.tex").write_text(latex_table(header, blocks, caption, f"tab:{name}",
                                                 "ll" + "r" * (len(df.columns) - 1)))


PILOT_ROW = "Racetrack pilot"
PILOT_NOTE = ("Racetrack pilot: the change on Racetrack alone, from the pilot's cells (results/reference/"
              "racetrack_pilot: episodes capped at the steps shown, a stated reading; not part of the average "
              "above) with its seed interval (a 95 % CI from 5 seeds per arm on, a range below); "
              "'not run' where the pilot has no such pair "
              "(tables/racetrack_pilot/summary.md).")
TITLE_T2 = "Relative change of X-ERCI over X (Table 2)"
TITLE_T3 = "Relative change of X-PERCI over X-PER (Table 3)"


def verdict_note(verdict: pd.DataFrame | None, pairs: list[tuple[str, str]]) -> str:
    """The verdict's label of each pair's all-environment AS row (erci.analysis.power), for
    the note under Table 2 or 3; empty without a verdict that carries labels."""
    if verdict is None or "label" not in verdict.columns:
        return ""
    agg = verdict[verdict["scope"] == "all"].set_index("claim")
    parts = [f"{m} vs {b}: {agg.loc[f'{m} vs {b}', 'label']}" for b, m in pairs if f"{m} vs {b}" in agg.index]
    if not parts:
        return ""
    return ("Verdict on AS over the same environments (verdict/verdict.csv; what the row could see at the "
            "paper's own gain): " + "; ".join(parts) + ".")


def build_from_table1(t1: pd.DataFrame, out: Path, per_run: pd.DataFrame | None = None, label: str = "ours",
                      noise_floor: NoiseFloor | None = None, env_note: str = "",
                      verdict: pd.DataFrame | None = None, pilot: pd.DataFrame | None = None
                      ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Tables 2 and 3 from a long-form Table 1 (with seed spreads when the runs are given);
    ``env_note`` (:func:`env_ids_note` of the runs) ends their notes, as under Table 1, after
    the verdict's labels when a ``verdict`` (verdict.csv) is given."""
    t2, t3 = relative_changes(t1, PAIRS_T2), relative_changes(t1, PAIRS_T3)
    s2 = seed_spread(per_run, PAIRS_T2) if per_run is not None else None
    s3 = seed_spread(per_run, PAIRS_T3) if per_run is not None else None
    n2 = " ".join(n for n in (verdict_note(verdict, PAIRS_T2), env_note) if n)
    n3 = " ".join(n for n in (verdict_note(verdict, PAIRS_T3), env_note) if n)
    write_changes(out, "table2", TITLE_T2, t2, PAPER_T2, s2, label, noise_floor, paper_over_our_envs(t1, PAIRS_T2),
                  n2, pilot)
    write_changes(out, "table3", TITLE_T3, t3, PAPER_T3, s3, label, noise_floor, paper_over_our_envs(t1, PAIRS_T3),
                  n3, pilot)
    return t2, t3


def _noise_floor(per_run: pd.DataFrame) -> NoiseFloor:
    """The noise floor of Tables 2/3 measured on these runs (seed halves; erci.analysis.noise)."""
    return table_noise_floor(per_run)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.tables", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    src = ap.add_mutually_exclusive_group(required=True)
    src.add_argument("--runs", type=Path, help="a profile's run root, e.g. results/raw/quick")
    src.add_argument("--table1", type=Path, help="a Table 1 in long form (model,algo,buffer,env,metric,value)")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--paper", type=Path, default=PAPER_TABLE1, help="the paper's Table 1 (long form)")
    ap.add_argument("--seeds", default=None, help="expected seeds, e.g. 0,1 (default: those found)")
    ap.add_argument("--window", type=int, default=10, help="moving-average window of BS/SAS")
    ap.add_argument("--verdict", type=Path, default=None,
                    help="verdict.csv of the same runs (python -m erci.analysis.verdict): its labels go into "
                         "the notes of Tables 2-3")
    ap.add_argument("--pilot", type=Path, default=None,
                    help="the Racetrack pilot's tables (python -m erci.analysis.pilot --out): Tables 2-3 gain its "
                         "rows, apart from the average")
    add_envs_option(ap)
    args = ap.parse_args(argv)
    verdict = None
    if args.verdict is not None:
        if not args.verdict.is_file():
            raise SystemExit(f"error: --verdict {args.verdict}: no such file (run python -m erci.analysis.verdict "
                             "first)")
        verdict = pd.read_csv(args.verdict)
    pilot = None
    if args.pilot is not None:
        if not (args.pilot / "verdict" / "improvements.csv").is_file():
            raise SystemExit(f"error: --pilot {args.pilot}: no verdict/improvements.csv under it (python -m "
                             "erci.analysis.pilot first)")
        pilot = pilot_rows(args.pilot)
    if args.table1 is not None:
        if not args.table1.exists():
            raise SystemExit(f"error: {args.table1}: no such file")
        t1 = pd.read_csv(args.table1)
        need = {"model", "env", "metric", "value"}
        if not need <= set(t1.columns):
            raise SystemExit(f"error: {args.table1}: needs columns {sorted(need)}, has {list(t1.columns)}")
        t2, t3 = build_from_table1(t1, args.out, label="input")
        print(to_markdown(changes_table(t2, PAPER_T2, None, "input")))
        print(to_markdown(changes_table(t3, PAPER_T3, None, "input")))
        return 0
    try:
        paper = load_paper_table1(args.paper)
    except (FileNotFoundError, ValueError) as e:
        raise SystemExit(f"error: {e}") from None
    if not args.runs.is_dir():
        raise SystemExit(no_runs_error(args.runs, "no such directory"))
    warn_absent_envs(args.runs, args.envs)
    per_run = run_metrics(args.runs, args.window, args.envs)
    if per_run.empty:
        raise SystemExit(no_runs_error(args.runs, "no runs (episodes.csv) under it" + of_envs(args.envs)))
    seeds = [int(s) for s in args.seeds.split(",")] if args.seeds else sorted(per_run["seed"].unique().tolist())
    # only cells the runs could hold are missing (not another environment's, under an env root)
    expected = expected_envs(args.runs, args.envs)
    t1, missing = table1_from_runs(per_run, seeds, paper, args.window, expected)
    if missing:
        print(f"warning: {len(missing)} of {len(MODELS) * len(expected or ENVS) * len(seeds)} cells are missing or "
              f"unfinished (marked {FEW_SEEDS_MARK}n=k where some seeds exist, — where none):", file=sys.stderr)
        for m in missing:
            print(f"  missing: {m}", file=sys.stderr)
    args.out.mkdir(parents=True, exist_ok=True)
    per_run.to_csv(args.out / "runs.csv", index=False)
    t1[["model", "algo", "buffer", "env", "metric", "value"]].to_csv(args.out / "table1_long.csv", index=False)
    # Highway's runs are highway-fast-v0, not the paper's highway-v0: every table says so
    env_note = env_ids_note(per_run)
    write_table1(args.out, t1, "ours", args.window, " ".join(n for n in (env_note, cpus_note(per_run)) if n))
    build_from_table1(t1, args.out, per_run, noise_floor=_noise_floor(per_run), env_note=env_note,
                      verdict=verdict, pilot=pilot)
    print(f"tables written to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
