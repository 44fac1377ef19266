"""Why did the causal module weight what it weighted? A report of one run's analyses.

    python -m erci.explain RUN_DIR [--out DIR]

Reads ``RUN_DIR/causal_records.jsonl`` (one record per refresh of an ERCI/PERCI run) and
writes ``DIR/explain.md`` with figures: the causal strength of each TSCF over training,
the share of the causal replay weight each TSCF received at each refresh, the PAG and
resolved DAG of every refresh, and the time spent per stage. A plain-text summary is
printed, then where the report went. Reads files only; imports no torch.

Without --out, DIR is RUN_DIR/explain for your own runs, and for a run of the committed
reference (results/reference/...) results/explain/<its path under results/reference>
(git-ignored), so that explaining a reference run leaves the tracked tree as it was.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from erci.analysis.runs import recorded_config
from erci.explain.tracks import track_tscfs

RECORDS = "causal_records.jsonl"
# The committed reference (changed only by `make update-reference`) and the git-ignored
# place its runs' reports go to instead, both in this checkout.
ROOT = Path(__file__).resolve().parents[2]
REFERENCE = ROOT / "results" / "reference"
REFERENCE_EXPLAIN = ROOT / "results" / "explain"


class ExplainError(RuntimeError):
    """The run directory cannot be explained; the message says why."""


def load_records(run_dir: Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    run_dir = Path(run_dir)
    if not run_dir.is_dir() or not (run_dir / "episodes.csv").exists():
        raise ExplainError(f"{run_dir} is not a run directory (no episodes.csv)")
    config: dict[str, Any] = recorded_config(run_dir)
    path = run_dir / RECORDS
    if not path.exists():
        buffer = config.get("buffer", {}).get("name", "?")
        raise ExplainError(f"{run_dir} has no causal records ({RECORDS}): it uses buffer={buffer}; "
                           "only ERCI and PERCI runs run the causal module")
    records = []
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError as exc:
            raise ExplainError(f"{path}:{n}: corrupt record ({exc.msg})") from exc
        if not isinstance(rec, dict) or "refresh" not in rec or "fallback" not in rec:
            raise ExplainError(f"{path}:{n}: corrupt record (missing 'refresh' or 'fallback')")
        records.append(rec)
    if not records:
        raise ExplainError(f"{path} is empty: the temporary buffer never filled in this run")
    return records, config


def weight_shares(rec: dict[str, Any], temperature: float, signed: bool) -> dict[str, float]:
    """Share of the causal replay weight (softmax(tau / T) over transitions) per TSCF,
    among the transitions this refresh analysed."""
    tscfs = rec.get("tscfs") or []
    tau = rec.get("tscf_strength") or {}
    if not tscfs or not tau:
        return {}
    counts = np.array([t["n_segments"] * t["mean_length"] for t in tscfs])
    t = np.array([tau[s["name"]] for s in tscfs], dtype=float)
    t = t if signed else np.abs(t)
    w = counts * np.exp((t - t.max()) / temperature)
    return {s["name"]: float(v) for s, v in zip(tscfs, w / w.sum(), strict=True)}


def summary_text(records: list[dict[str, Any]], config: dict[str, Any]) -> str:
    ok = [r for r in records if r["fallback"] is None]
    lines = [f"{len(records)} causal analyses, {len(ok)} complete, {len(records) - len(ok)} fell back."]
    for r in records:
        if r["fallback"] is not None:
            lines.append(f"  refresh {r['refresh']}: fell back: {r['fallback']}")
    if ok:
        last = ok[-1]
        tau = last.get("tscf_strength", {})
        lines.append(f"Latest complete analysis (refresh {last['refresh']}, {last['n_episodes']} episodes, "
                     f"{last.get('segments_per_episode', 0):.1f} segments per episode):")
        for e in last.get("pag", []):
            lines.append(f"  PAG  {e['text']}")
        for e in last.get("dag", []):
            lines.append(f"  DAG  {e['source']} -> {e['target']}  {e['strength']:+.3f}  ({e['rule']})")
        nonzero = {k: v for k, v in tau.items() if v}
        if nonzero:
            top = max(nonzero, key=lambda k: abs(nonzero[k]))
            paths = last.get("paths", {}).get(top, [])
            # the record keeps the strongest paths only; tau is the sum over all n_paths
            n_all = last.get("n_paths", {}).get(top, len(paths))
            listed = "; ".join(" -> ".join(p["path"]) + f" ({p['strength']:+.3f})" for p in paths)
            via = (f"{n_all} directed path(s): {listed}" if n_all <= len(paths)
                   else f"{n_all} directed paths, of which the record keeps {len(paths)} (the strongest, "
                        f"and the direct edge): {listed}")
            direction = "raises" if nonzero[top] > 0 else "lowers"
            lines.append(f"  {top} {direction} the return most: tau({top} -> R) = {nonzero[top]:+.3f}, "
                         f"the sum over {via}")
        else:
            lines.append("  No TSCF has a directed path to the return: all transitions keep equal weight.")
        for lat in last.get("latent", []):
            lines.append(f"  latent confounder: {lat} (no strength)")
    return "\n".join(lines)


def _figures(records: list[dict[str, Any]], out: Path, temperature: float, signed: bool) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from erci.analysis.plots import save_figure
    from erci.explain.figures import TSCF_COLORS

    made = []
    refresh = np.array([r["refresh"] for r in records])
    tracks = track_tscfs(records)
    n_tracks = 1 + max((t for m in tracks for t in m.values()), default=-1)
    if n_tracks:
        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
        shares = [weight_shares(r, temperature, signed) for r in records]
        bottom = np.zeros(len(records))
        palette = TSCF_COLORS if n_tracks <= len(TSCF_COLORS) else [
            matplotlib.colormaps["tab20"](i % 20) for i in range(n_tracks)]
        for k in range(n_tracks):
            color = palette[k]
            # NaN where the track is absent, so a line joins only consecutive refreshes that have it
            tau, share, names = np.full(len(records), np.nan), np.zeros(len(records)), [""] * len(records)
            for i, (r, m) in enumerate(zip(records, tracks, strict=True)):
                for name, t in m.items():
                    if t == k:
                        tau[i] = (r.get("tscf_strength") or {}).get(name, np.nan)
                        share[i] = shares[i].get(name, 0.0)
                        names[i] = name
            axes[0].plot(refresh, tau, "o-", color=color, ms=4, lw=1.2, label=f"track {k + 1}")
            # only factors with a path to R are named: the many at 0 would pile up
            for i in np.flatnonzero(np.isfinite(tau) & (tau != 0)):
                axes[0].annotate(names[i], (refresh[i], tau[i]), xytext=(3, 3), textcoords="offset points",
                                 fontsize=6.5, color=color)
            axes[1].bar(refresh, share, bottom=bottom, color=color, label=f"track {k + 1}")
            bottom += share
        axes[0].axhline(0, color="black", lw=0.7)
        axes[0].set(xlabel="refresh", ylabel="tau(F -> R)",
                    title="Causal strength per TSCF, matched across refreshes by centroid")
        axes[1].set(xlabel="refresh", ylabel="share", ylim=(0, 1),
                    title="Share of the causal replay weight per TSCF")
        for ax in axes:
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            ax.title.set_fontsize(9)
        axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                       title="point labels: the\nrefresh's own names", title_fontsize=6.5)
        fig.tight_layout()
        save_figure(fig, out, "strengths", dpi=120)
        made.append("strengths.png")
    stages = ["ticc_s", "dtw_kmeans_s", "gfci_s", "strengths_s"]
    fig, ax = plt.subplots(figsize=(6, 3.5))
    bottom = np.zeros(len(records))
    for st in stages:
        v = np.array([r.get("timings", {}).get(st, 0.0) for r in records])
        ax.bar(refresh, v, bottom=bottom, label=st.removesuffix("_s"))
        bottom += v
    ax.set(xlabel="refresh", ylabel="seconds", title="Time per stage")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, out, "timings", dpi=120)
    made.append("timings.png")
    return made


def default_out(run_dir: Path, reference: Path = REFERENCE, reference_explain: Path = REFERENCE_EXPLAIN) -> Path:
    """Where a run's report goes when no --out is given: ``RUN_DIR/explain`` for a user's run;
    ``reference_explain/<path under reference>`` for a run inside the committed reference,
    whose tree no command but `make update-reference` may change."""
    if in_reference(run_dir, reference):
        return Path(reference_explain) / Path(run_dir).resolve().relative_to(Path(reference).resolve())
    return Path(run_dir) / "explain"


def in_reference(run_dir: Path, reference: Path = REFERENCE) -> bool:
    """Whether ``run_dir`` lies inside the committed reference tree (symlinks resolved)."""
    return Path(run_dir).resolve().is_relative_to(Path(reference).resolve())


def write_report(run_dir: Path, out: Path | None = None) -> Path:
    """Write the report of ``run_dir``'s causal analyses (explain.md and its figures) into
    ``out`` (default: :func:`default_out`); return the path of explain.md."""
    records, config = load_records(run_dir)
    out = Path(out) if out is not None else default_out(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    buffer = config.get("buffer", {})
    temperature = float(buffer.get("temperature", 1.0))
    signed = bool(buffer.get("signed_strength", False))
    figs = _figures(records, out, temperature, signed)
    md = [f"# Causal analysis of `{run_dir}`", "", "```", summary_text(records, config), "```", ""]
    md += [f"![{f}]({f})" for f in figs]
    md += ["", "## Every refresh", ""]
    for r in records:
        md.append(f"### Refresh {r['refresh']} (episodes {r['episode_ids'][0]}–{r['episode_ids'][1]}, "
                  f"{r['n_episodes']} episodes)")
        if r["fallback"] is not None:
            md += [f"Fell back: {r['fallback']}", ""]
            continue
        md.append("| TSCF | segments | presence | mean length | mean start | tau(F -> R) |")
        md.append("|---|---|---|---|---|---|")
        for t in r.get("tscfs", []):
            pos = t.get("mean_first_position")
            md.append(f"| {t['name']} | {t['n_segments']} | {t['presence_rate']:.2f} | {t['mean_length']:.1f} | "
                      f"{pos if pos is None else round(pos, 2)} | {r['tscf_strength'].get(t['name'], 0):+.3f} |")
        md.append("")
        md.append("PAG: " + (", ".join(f"`{e['text']}`" for e in r.get("pag", [])) or "no edges"))
        md.append("")
        md.append("DAG: " + (", ".join(f"`{e['source']} -> {e['target']}` {e['strength']:+.3f} ({e['rule']})"
                                       for e in r.get("dag", [])) or "no edges"))
        md.append("")
        tm = r.get("timings", {})
        md.append("Time: " + ", ".join(f"{k.removesuffix('_s')} {v:.2f} s" for k, v in tm.items()))
        md.append("")
    path = out / "explain.md"
    path.write_text("\n".join(md))
    return path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.explain", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--out", type=Path, default=None,
                    help="directory of the report (default: RUN_DIR/explain; for a run of the committed "
                         "reference results/explain/<its path under results/reference>)")
    args = ap.parse_args(argv)
    try:
        records, config = load_records(args.run_dir)
        print(summary_text(records, config))
        out = args.out if args.out is not None else default_out(args.run_dir)
        path = write_report(args.run_dir, out)
    except ExplainError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"report: {_shown(path)}")
    if args.out is None and in_reference(args.run_dir):
        print(f"(a run of the committed reference {_shown(REFERENCE)}, which stays unchanged: the report "
              f"is in {_shown(out)}; --out DIR puts it elsewhere)")
    return 0


def _shown(path: Path) -> Path:
    """``path`` relative to the working directory where it lies below it (shorter to read)."""
    try:
        return Path(path).resolve().relative_to(Path.cwd().resolve())
    except ValueError:
        return Path(path)


if __name__ == "__main__":
    sys.exit(main())
