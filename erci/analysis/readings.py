"""The verdict per reading of the paper's open steps (docs/causal.md, "Readings").

    python -m erci.analysis.readings --paper results/reference/raw/paper \
        --readings results/reference/readings --out results/tables/readings

Each reading's runs live in a tree of their own, ``<readings>/<name>/raw/paper/<env>/
<algo>-<buffer>/seed_<n>`` (run directories named as ERCI's, PERCI's or the flat
control's), made with that reading's switches. The baselines are the committed
paper-protocol runs under ``--paper``, joined by the runs of every ``--baselines`` root
(e.g. the flat control's runs, or a baseline's extra seeds): nothing is rerun. For every
reading arm (e.g. ``td3-erci``) two claims are set up, on every environment where both
arms have runs:

- the reading against the paper's baseline (X-ERCI vs X, X-PERCI vs X-PER, X-ERCI-flat
  vs X): does the verdict change under this reading?
- the reading against the committed reading of the same model: does the reading itself
  change anything?

and, beside them, the committed reading against the same baseline on the same baseline
runs (e.g. at the extra seeds a reading brings), so the three sides of one question are
decided on one seed set.

    python -m erci.analysis.readings --paper results/reference/raw/paper \
        --baselines results/reference/controls/raw/paper results/reference/extra_seeds/raw/paper \
        --readings results/reference/readings --out results/tables/readings

Both with the verdict's own rule and statistics (erci.analysis.verdict: P(A > B) with
95 % stratified-bootstrap CIs over seeds, IQM of normalised AS, relative AS change),
normalised with the paper runs' environments (their random warm-up floor and best run).
Beside them, what the reading did to the causal module: the median over runs of each
run's smallest causal ESS / pool, the share of analyses that found a TSCF with a path to
R, the share that fell back, the mean |z| of the weights' strengths, and the median share
of draws redirected off the base sampler (erci.analysis.dose: logged, or rebuilt from the
records; none for PERCI, whose base sampler no file records).

Runs of two CPU types are draws of one process, never bit-for-bit pairs
(docs/reproducibility.md). So every claim is also decided on each CPU type alone, wherever
that type holds at least the minimum seed count of both arms in every environment of the
claim (the ``cpu`` column; ``all`` is every run).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from erci.analysis.dose import rebuild
from erci.analysis.runs import model_name, recorded, recorded_cpu
from erci.analysis.verdict import (
    DEFAULT_MIN_SEEDS,
    DEFAULT_REPS,
    Claim,
    evaluate,
    improvements,
    load_runs,
)
from erci.run.episodes import read_episodes
from erci.run.layout import CAUSAL_RECORDS, find_runs, parse_run_dir, read_causal_records
from erci.run.memo import memoising

BASELINE = {"erci": "uniform", "perci": "per", "erci_flat": "uniform"}


ALL_CPUS = "all"


def baseline_of(arm: str) -> str:
    """The paper's baseline arm a reading arm ``<algo>-<erci|perci|erci_flat>`` is set against."""
    algo, buffer = arm.split("-", 1)
    return f"{algo}-{BASELINE[buffer]}"


def cpu_of(run_dir: Path) -> str:
    """The CPU type a run recorded ("not recorded" where none)."""
    return recorded_cpu(recorded(Path(run_dir))) or "not recorded"


def cpu_counts(cpus: pd.Series) -> str:
    """The CPU types of a set of runs with how many ran on each ("AMD family 25 model 1 (5)")."""
    return ", ".join(f"{k} ({n})" for k, n in sorted(cpus.value_counts().items()))


def reading_claims(name: str, arms: list[str]) -> list[Claim]:
    """For each reading arm ``<algo>-<erci|perci|erci_flat>``: the reading vs the paper's
    baseline and vs the committed reading of the same model; then, for each arm, the
    committed reading vs that baseline (each row draws its own bootstrap stream,
    erci.analysis.stats.stream, so the order is only the files')."""
    out, committed = [], []
    for arm in sorted(arms):
        algo, buffer = arm.split("-", 1)
        if buffer not in BASELINE:
            raise ValueError(f"{name}: {arm}: a reading's runs must be ERCI, PERCI or flat-control runs "
                             f"(<algo>-erci, <algo>-perci or <algo>-erci_flat), got {arm}")
        label = f"{model_name(algo, buffer)} [{name}]"
        base = baseline_of(arm)
        out += [Claim(f"{label} vs {model_name(algo, BASELINE[buffer])}", f"{arm}@{name}", base),
                Claim(f"{label} vs {model_name(algo, buffer)}", f"{arm}@{name}", arm)]
        committed.append(Claim(f"{model_name(algo, buffer)} vs {model_name(algo, BASELINE[buffer])}", arm, base))
    return out + committed


def with_cpu(runs: pd.DataFrame) -> pd.DataFrame:
    """``runs`` with the CPU type each run recorded ("not recorded" where none)."""
    return runs.assign(cpu=[cpu_of(d) for d in runs["run_dir"]])


def decide(runs: pd.DataFrame, norms: pd.DataFrame, claims: list[Claim], reps: int,
           min_seeds: int) -> pd.DataFrame:
    """The verdict rows of ``claims`` over every run (cpu ``all``), then over each CPU
    type's runs alone, keeping a claim's rows of one type only where that type holds at
    least ``min_seeds`` of both arms in every environment of the claim. The normalisation
    stays the paper runs' (``norms``) throughout."""
    out: list[pd.DataFrame] = []
    n_envs: dict[str, int] = {}
    # a type that ran every one of a claim's runs would repeat its 'all' rows: left out
    mixed = {c.name for c in claims if _mixed(runs, c)}
    for cpu in [ALL_CPUS, *(sorted(set(runs["cpu"])) if mixed else [])]:
        sub = runs if cpu == ALL_CPUS else runs[runs["cpu"] == cpu]
        v = evaluate(sub, norms, claims, reps=reps, min_seeds=min_seeds)
        if v.empty:
            continue
        v = v.merge(_as_changes(sub, claims, reps), on=["claim", "scope"], how="left").assign(cpu=cpu)
        alls = v[v["scope"] == "all"]
        if cpu == ALL_CPUS:
            n_envs = dict(zip(alls["claim"], alls["n_envs"].astype(int), strict=True))
        else:
            keep = alls[alls["min_seeds_met"].astype(bool)
                        & (alls["n_envs"].astype(int) == alls["claim"].map(n_envs))]["claim"]
            v = v[v["claim"].isin(set(keep) & mixed)]
        out.append(v)
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame()


def _as_changes(runs: pd.DataFrame, claims: list[Claim], reps: int) -> pd.DataFrame:
    """Each claim's AS change with its interval per scope: over all its environments
    ('all') and in each environment alone, so an environment's row says how far apart the
    two arms are there, not only which is ahead."""
    cols = ["claim", "AS", "AS_lo", "AS_hi"]
    out = []
    for scope in ["all", *sorted(set(runs["env"]))]:
        impr = improvements(runs if scope == "all" else runs[runs["env"] == scope], claims, reps)
        if not impr.empty:  # no claim with both arms there (one CPU type's runs, say)
            out.append(impr[cols].assign(scope=scope))
    return pd.concat(out, ignore_index=True) if out else pd.DataFrame(columns=[*cols, "scope"])


def _mixed(runs: pd.DataFrame, claim: Claim) -> bool:
    """Whether the runs of ``claim``'s two arms (in the environments holding both) ran on
    more than one CPU type."""
    arms = runs[runs["arm"].isin({claim.a, claim.b})]
    envs = [e for e, g in arms.groupby("env") if {claim.a, claim.b} <= set(g["arm"])]
    return arms[arms["env"].isin(envs)]["cpu"].nunique() > 1


def causal_diagnostics(root: Path) -> pd.DataFrame:
    """Per run of ``root``: its smallest causal ESS / pool, over its analyses the share with
    a path to R, the share that fell back and the mean |z| of the weights' strengths, and its
    median redirected share (NaN where erci.analysis.dose cannot give it)."""
    rows = []
    for run in find_runs(root):
        ids = parse_run_dir(run)
        eps = read_episodes(run)
        ess = float(eps["causal_ess"].min()) if "causal_ess" in eps else np.nan
        path, fallback, z = [], [], []
        records = read_causal_records(run / CAUSAL_RECORDS)
        for r in records:
            fallback.append(r.get("fallback") is not None)
            path.append(any(abs(v) > 0 for v in (r.get("tscf_strength") or {}).values()))
            z += [abs(float(v)) for v in (r.get("weight_strength") or {}).values()]
        dose, how = rebuild(run, eps)
        rows.append({"env": ids["env"], "arm": f"{ids['algo']}-{ids['buffer']}", "seed": ids["seed"],
                     "cpu": cpu_of(run), "min_ess": ess, "analyses": len(records),
                     "path_to_R": float(np.mean(path)) if path else np.nan,
                     "fallback": float(np.mean(fallback)) if fallback else np.nan,
                     "mean_abs_z": float(np.mean(z)) if z else np.nan,
                     "share": float(dose["redirected_share"].median()) if dose is not None else np.nan,
                     "share_source": how})
    return pd.DataFrame(rows)


def readings_of(root: Path) -> list[tuple[str, Path]]:
    """(name, run root) of each reading under ``root``: ``<name>/raw/<profile>``."""
    out = []
    for d in sorted(p for p in root.iterdir() if p.is_dir()):
        profiles = sorted(p for p in (d / "raw").glob("*") if p.is_dir())
        if len(profiles) != 1:
            raise ValueError(f"{d}: expected one profile directory under {d / 'raw'}, found "
                             f"{[p.name for p in profiles] or 'none'}")
        out.append((d.name, profiles[0]))
    return out


def load_baselines(paper: Path, baselines: Sequence[Path] = ()) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The baseline runs: the paper runs joined by every extra root's, and the
    normalisation of the paper runs alone (so extra seeds or controls never move the
    scale a reading is judged on). A run (env, arm, seed) found in two roots is an error
    naming both, never one silently chosen."""
    runs, norms = load_runs(paper)
    if runs.empty:
        raise ValueError(f"{paper}: no finished paper-protocol runs")
    for root in baselines:
        extra, _ = load_runs(root)
        if extra.empty:
            raise ValueError(f"{root}: no finished runs (a --baselines root)")
        both = pd.concat([runs, extra], ignore_index=True)
        dup = both[both.duplicated(["env", "arm", "seed"], keep=False)]
        if not dup.empty:
            r = dup.iloc[0]
            same = (dup["env"] == r["env"]) & (dup["arm"] == r["arm"]) & (dup["seed"] == r["seed"])
            where = list(dup[same]["run_dir"])
            raise ValueError(f"{r['env']} {r['arm']} seed {r['seed']} is in two baseline roots: {' and '.join(where)}")
        runs = both
    return runs, norms


@memoising
def analyse(paper: Path, readings: Path, reps: int = DEFAULT_REPS,
            min_seeds: int = DEFAULT_MIN_SEEDS,
            baselines: Sequence[Path] = ()) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The verdict rows (one per reading claim and scope) and the causal diagnostics (one
    per reading and model, the committed reading's included for comparison). Each run's
    files are parsed once, though its scores and its diagnostics both read them."""
    base_runs, norms = load_baselines(paper, baselines)
    verdicts, diagnostics = [], []
    committed: dict[str, pd.DataFrame] = {}
    for name, root in readings_of(readings):
        runs, _ = load_runs(root)
        if runs.empty:
            print(f"warning: {root}: no finished runs yet", file=sys.stderr)
            continue
        envs = set(runs["env"])
        missing = envs - set(base_runs["env"])
        if missing:
            raise ValueError(f"{root}: environments {sorted(missing)} have no paper runs under {paper}")
        claims = reading_claims(name, sorted(set(runs["arm"])))
        both = with_cpu(pd.concat([_baselines_for(base_runs, runs),
                                   runs.assign(arm=runs["arm"] + "@" + name)], ignore_index=True))
        verdicts.append(decide(both, norms[norms["env"].isin(envs)], claims, reps, min_seeds).assign(reading=name))
        diag = causal_diagnostics(root)
        diagnostics.append(diag.assign(reading=name))
        for env in sorted(envs - set(committed)):  # each committed environment read once
            committed[env] = pd.concat([causal_diagnostics(r / env) for r in (paper, *baselines) if (r / env).is_dir()],
                                       ignore_index=True)
        mine = pd.concat([committed[e] for e in sorted(envs)], ignore_index=True)
        ran = set(zip(runs["env"], runs["arm"], strict=True))
        diagnostics.append(mine[[(e, a) in ran for e, a in zip(mine["env"], mine["arm"], strict=True)]]
                           .assign(reading="committed"))
    v = pd.concat(verdicts, ignore_index=True) if verdicts else pd.DataFrame()
    d = pd.concat(diagnostics, ignore_index=True) if diagnostics else pd.DataFrame()
    if not d.empty:
        d = (d.drop_duplicates(["reading", "env", "arm", "seed"])
             .groupby(["reading", "env", "arm"], as_index=False)
             .agg(runs=("seed", "size"), median_min_ess=("min_ess", "median"), path_to_R=("path_to_R", "mean"),
                  fallback=("fallback", "mean"), mean_abs_z=("mean_abs_z", "mean"),
                  median_share=("share", "median"),
                  share_source=("share_source", lambda c: "; ".join(sorted(set(c)))),
                  cpu=("cpu", cpu_counts)))
    return v, d


def _baselines_for(base_runs: pd.DataFrame, runs: pd.DataFrame) -> pd.DataFrame:
    """The baseline runs a reading's ``runs`` are set against: for each reading arm, its
    baseline arm and its committed arm in the environments that arm ran in. So a reading
    that has run DDPG on two environments but TD3 on one yet sets the committed TD3 arm
    against its baseline on that one environment alone, as its own TD3 claim is."""
    need: dict[str, set[str]] = {}
    for arm, envs in runs.groupby("arm")["env"]:
        for b in (arm, baseline_of(arm)):
            need.setdefault(b, set()).update(envs)
    keep = [env in need.get(arm, ()) for arm, env in zip(base_runs["arm"], base_runs["env"], strict=True)]
    return base_runs[keep]


def _ci(est: float, lo: float, hi: float, pct: bool = False) -> str:
    if not np.isfinite(est):
        return "—"
    f = "{:+.1f} %" if pct else "{:.2f}"
    g = "{:+.1f}" if pct else "{:.2f}"
    return f"{f.format(est)} [{g.format(lo)}, {g.format(hi)}]"


def _fmt(fmt: str, x: float) -> str:
    """``x`` formatted, a dash where it is missing (e.g. PERCI's redirected share)."""
    return fmt.format(x) if np.isfinite(x) else "—"


def _verdict_cell(r: pd.Series) -> str:
    """P(A > B) and the AS change of one 'all' row; points only below the minimum seed
    count, where a bootstrap interval is not an honest one."""
    if bool(r["min_seeds_met"]):
        return f"{_ci(r['poi'], r['poi_lo'], r['poi_hi'])}; {_ci(r['AS'], r['AS_lo'], r['AS_hi'], pct=True)}"
    n = int(r["seeds_A"])
    return f"{r['poi']:.2f}; {r['AS']:+.1f} % (no CI: {n} seed{'s' if n != 1 else ''})"


def report(verdicts: pd.DataFrame, diagnostics: pd.DataFrame) -> str:
    """The readings' verdicts and causal diagnostics as Markdown."""
    lines = ["# The verdict per reading", "",
             "P(A > B) and the AS change with 95 % stratified-bootstrap CIs over seeds; the rule of "
             "erci.analysis.verdict (reproduced when the CI of P(A > B) lies above 0.5, contradicted when "
             "below, not reproduced at this scale otherwise or with fewer seeds than the minimum). CPU: "
             "'all' is every run; a CPU type's rows use that type's runs alone, where it holds the minimum "
             "seed count of both arms in every environment of the claim.", "",
             "| reading | claim | scope | CPU | seeds A / B | P(A > B) | AS change | outcome |",
             "|---|---|---|---|---|---|---|---|"]
    for _, r in verdicts.iterrows():
        # below the minimum seed count a bootstrap interval is not an honest one: point only
        enough = bool(r["min_seeds_met"])
        poi = _ci(r["poi"], r["poi_lo"], r["poi_hi"]) if enough else f"{r['poi']:.2f} (no CI: too few seeds)"
        change = (_ci(r["AS"], r["AS_lo"], r["AS_hi"], pct=True) if enough
                  else f"{r['AS']:+.1f} % (no CI: too few seeds)")
        lines.append(f"| {r['reading']} | {r['claim']} | {r['scope']} | {r['cpu']} | {r['seeds_A']} / "
                     f"{r['seeds_B']} | {poi} | {change} | {r['outcome']} |")
    lines += ["", "AS change: the mean relative change of AS, (A - B) / |B|, over the row's environments "
              "(an environment's row: that environment alone; 'all': every environment of the claim).", "",
              "## What the reading did to the causal module", "",
              "| reading | env | model | runs | median of per-run min ESS / pool | analyses with a path to R | "
              "fell back | mean abs(z) | median redirected share | CPU (runs) |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for _, r in diagnostics.iterrows():
        lines.append(f"| {r['reading']} | {r['env']} | {r['arm']} | {r['runs']} | {r['median_min_ess']:.2f} | "
                     f"{r['path_to_R']:.0%} | {r['fallback']:.0%} | {r['mean_abs_z']:.2f} | "
                     f"{_fmt('{:.2f}', r['median_share'])} | {r['cpu']} |")
    lines += ["", "Median redirected share: the median over runs of each run's median share of draws taken "
              "off the base sampler, mu * TV(w, q) (erci.analysis.dose); — where no file gives it "
              "(causal.csv's share_source says why: PERCI's TD priorities, weight_scope=refresh).", "",
              "CPU: the CPU type each group's runs recorded. Runs of two CPU types are draws of the same "
              "process, never bit-comparable (docs/reproducibility.md); a reading whose runs ran on another "
              "CPU type than the committed baselines compares across CPU types."]
    return "\n".join(lines) + "\n"


def _sides(g: pd.DataFrame, a: str) -> tuple[pd.Series | None, pd.Series | None, pd.Series | None]:
    """Of one reading's 'all' rows on one CPU scope, for its arm ``a`` (``<arm>@<reading>``):
    the reading vs the baseline, the reading vs the committed reading, the committed reading
    vs the baseline (None where absent)."""
    arm = a.split("@", 1)[0]
    base = baseline_of(arm)

    def one(x: str, y: str) -> pd.Series | None:
        hit = g[(g["A"] == x) & (g["B"] == y)]
        return hit.iloc[0] if len(hit) else None
    return one(a, base), one(a, arm), one(arm, base)


def _with_seeds(r: pd.Series | None) -> str:
    """A verdict cell that names its own seed counts ("—" where the side is absent)."""
    return f"{r['seeds_A']} / {r['seeds_B']}: {_verdict_cell(r)}" if r is not None else "—"


def summary(verdicts: pd.DataFrame, diagnostics: pd.DataFrame) -> str:
    """One row per reading and model: its verdict against the paper's baseline, against
    the committed reading, and the committed reading's against the same baseline on the same
    runs (over all its environments), and per environment how the causal module moved from
    the committed runs' (median smallest causal ESS / pool, share of analyses with a path to
    R, mean |z|). Then the same verdicts on one CPU type alone, where one holds enough seeds.
    The README's table of readings is taken from this one."""
    lines = ["| reading | model | seeds | vs the baseline: P(A > B); AS change | outcome | "
             "vs the committed reading: P(A > B); AS change | the committed reading vs the baseline | "
             "causal module, committed → reading |",
             "|---|---|---|---|---|---|---|---|"]
    one_cpu = []
    alls = verdicts[verdicts["scope"] == "all"]
    for (reading, a), _ in verdicts[verdicts["A"].str.contains("@")].groupby(["reading", "A"], sort=True):
        arm = a.split("@", 1)[0]
        mine = alls[alls["reading"] == reading]
        vs_base, vs_same, committed = _sides(mine[mine["cpu"] == ALL_CPUS], a)
        if vs_base is None:  # no environment holds both the reading and its baseline
            continue
        d = diagnostics[diagnostics["arm"] == arm]
        g = verdicts[(verdicts["reading"] == reading) & (verdicts["A"] == a) & (verdicts["cpu"] == ALL_CPUS)]
        envs = sorted(set(g["scope"]) - {"all"})
        moved = []
        for env in envs:
            c = d[(d["reading"] == "committed") & (d["env"] == env)]
            m = d[(d["reading"] == reading) & (d["env"] == env)]
            if m.empty:
                continue
            m = m.iloc[0]
            parts = [f"{label} {_fmt(fmt, c.iloc[0][col]) if len(c) else '—'} → {_fmt(fmt, m[col])}"
                     for label, col, fmt in (("ESS", "median_min_ess", "{:.2f}"), ("path to R", "path_to_R", "{:.0%}"),
                                             ("abs(z)", "mean_abs_z", "{:.2f}"), ("share", "median_share", "{:.2f}"))]
            moved.append(f"{env}: {', '.join(parts)}")
        model = f"{model_name(*arm.split('-', 1))} ({', '.join(envs)})"
        cell = [_verdict_cell(r) if r is not None else "—" for r in (vs_base, vs_same)] + [_with_seeds(committed)]
        lines.append(f"| {reading} | {model} | {vs_base['seeds_A']} / {vs_base['seeds_B']} | {cell[0]} | "
                     f"{vs_base['outcome']} | {cell[1]} | {cell[2]} | {'; '.join(moved)} |")
        for cpu in sorted(set(mine["cpu"]) - {ALL_CPUS}):
            sides = _sides(mine[mine["cpu"] == cpu], a)
            if any(r is not None for r in sides):
                one_cpu.append(f"| {reading} | {model} | {cpu} | {' | '.join(_with_seeds(r) for r in sides)} |")
    lines += ["", "Seeds: the reading's / the baseline's (the committed reading's column names its own). "
              "ESS: the median over runs of each run's smallest causal "
              "ESS / pool; path to R: the share of analyses that found a TSCF with a path to the "
              "return; abs(z): the mean |z| of the weights' strengths; share: the median redirected share "
              "(mu * TV(w, q); — where no file gives it, e.g. PERCI). Full rows, per environment: readings.md."]
    if one_cpu:
        lines += ["", "On one CPU type alone (runs of two CPU types are draws of one process, never bit-for-bit "
                  "pairs; a side is shown where that type holds at least the minimum seed count of both arms "
                  "in every environment):", "",
                  "| reading | model | CPU | vs the baseline | vs the committed reading | "
                  "the committed reading vs the baseline |",
                  "|---|---|---|---|---|---|", *one_cpu]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.readings", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--paper", type=Path, required=True,
                    help="the paper-protocol runs, e.g. results/reference/raw/paper")
    ap.add_argument("--baselines", type=Path, nargs="*", default=[],
                    help="more baseline run roots (one profile each) whose runs join --paper's, e.g. "
                         "results/reference/controls/raw/paper")
    ap.add_argument("--readings", type=Path, required=True,
                    help="a directory of readings, each <name>/raw/<profile>/..., e.g. results/reference/readings")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--reps", type=int, default=DEFAULT_REPS, help="bootstrap resamples")
    ap.add_argument("--min-seeds", type=int, default=DEFAULT_MIN_SEEDS,
                    help="fewest seeds per arm and environment for a decided verdict")
    args = ap.parse_args(argv)
    for flag, path in (("--paper", args.paper), *(("--baselines", b) for b in args.baselines),
                       ("--readings", args.readings)):
        if not path.is_dir():
            raise SystemExit(f"error: {flag} {path}: no such directory")
    try:
        verdicts, diagnostics = analyse(args.paper, args.readings, args.reps, args.min_seeds, args.baselines)
    except ValueError as e:
        raise SystemExit(f"error: {e}") from None
    if verdicts.empty:
        raise SystemExit(f"error: {args.readings}: no reading has finished runs")
    args.out.mkdir(parents=True, exist_ok=True)
    verdicts.to_csv(args.out / "readings.csv", index=False)
    diagnostics.to_csv(args.out / "causal.csv", index=False)
    (args.out / "readings.md").write_text(report(verdicts, diagnostics))
    (args.out / "summary.md").write_text(summary(verdicts, diagnostics))
    print(f"readings written to {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
