"""Why did the causal module weight what it weighted? A report of one run's analyses.

    python -m erci.explain RUN_DIR [--out DIR]

Reads ``RUN_DIR/causal_records.jsonl`` (one record per refresh of an ERCI/PERCI run) and
writes ``DIR/explain.md``, a page that says per refresh what the agent does in each
time-series causal factor (TSCF: its centroid in action space, how long it lasts, in
which share of the episodes it occurs), which factors raise or lower the return and
through which paths, and how much of the replay weight each received, with figures:
``strengths.png`` (the weight strength z of each TSCF over the refreshes, the value the
replay weights are computed from, and each TSCF's share of the causal replay weight),
``refresh_<k>_graphs.png`` (the PAG beside the resolved DAG of every complete refresh)
and ``timings.png`` (the time per stage). A plain-text summary is printed, then where the
report went. Reads files only; imports no torch.

Without --out, DIR is RUN_DIR/explain for your own runs, and for a run of the committed
reference (results/reference/...) results/explain/<its path under results/reference>
(git-ignored), so that explaining a reference run leaves the tracked tree as it was.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

from erci.analysis.runs import model_name, recorded_config, recorded_env_id
from erci.explain.tracks import track_tscfs
from erci.run.episodes import read_episodes
from erci.run.layout import CAUSAL_RECORDS, EPISODES, numbered_causal_records, parse_run_dir

# The committed reference (changed only by `make update-reference`) and the git-ignored
# place its runs' reports go to instead, both in this checkout.
ROOT = Path(__file__).resolve().parents[2]
REFERENCE = ROOT / "results" / "reference"
REFERENCE_EXPLAIN = ROOT / "results" / "explain"
# What each action dimension of the environments the project ships drives (long, short):
# the MuJoCo models' actuators in their XML order (gymnasium's reacher.xml: joint0 at the
# base, joint1 between the links; humanoid.xml: 17 motors), Pendulum-v1's one torque.
# highway-env's ContinuousAction is read from the recorded config (action_names).
ACTION_NAMES: dict[str, list[tuple[str, str]]] = {
    "Reacher-v5": [("shoulder torque", "shoulder"), ("elbow torque", "elbow")],
    "Pendulum-v1": [("torque", "torque")],
    "Humanoid-v5": [(f"{j} torque", j) for j in (
        "abdomen_y", "abdomen_z", "abdomen_x", "right_hip_x", "right_hip_z", "right_hip_y", "right_knee",
        "left_hip_x", "left_hip_z", "left_hip_y", "left_knee", "right_shoulder1", "right_shoulder2",
        "right_elbow", "left_shoulder1", "left_shoulder2", "left_elbow")],
}
ACTION_NOTES = {"Reacher-v5": "the shoulder is joint0, at the arm's base; the elbow joint1, between its links"}
# A centroid dimension whose mean lies this many standard deviations from the refresh's
# mean action reads as high / low, and one whose last third differs from its first by as
# much reads as rising / falling.
LEVEL_SD = 0.5


class ExplainError(RuntimeError):
    """The run directory cannot be explained; the message says why."""


def load_records(run_dir: Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The run's causal records (one per refresh, in order) and its recorded config;
    ExplainError names what is missing or corrupt."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ExplainError(f"{run_dir}: no such directory")
    config: dict[str, Any] = recorded_config(run_dir)
    path = run_dir / CAUSAL_RECORDS
    if not path.exists():
        if not (run_dir / EPISODES).exists():
            raise ExplainError(f"{run_dir} holds neither causal records ({CAUSAL_RECORDS}, what a training run, "
                               "CausalReplay(records_path=...) or the SB3 buffer writes) nor a run's episodes.csv")
        buffer = config.get("buffer", {}).get("name", "?")
        raise ExplainError(f"{run_dir} has no causal records ({CAUSAL_RECORDS}): it uses buffer={buffer}; "
                           "only ERCI and PERCI runs run the causal module")
    records = []
    try:
        for n, rec in numbered_causal_records(path):
            if "refresh" not in rec or "fallback" not in rec:
                raise ExplainError(f"{path}:{n}: not a causal record (missing 'refresh' or 'fallback')")
            records.append(rec)
    except ValueError as exc:  # names the file:line that is not a JSON object
        raise ExplainError(str(exc)) from exc
    if not records:
        raise ExplainError(f"{path} is empty: the temporary buffer never filled in this run")
    return records, config


# ----------------------------------------------------------------- what a TSCF is


def action_names(config: dict[str, Any], dims: int) -> list[tuple[str, str]]:
    """(long, short) names of the ``dims`` action dimensions of the run's environment:
    highway-env's ContinuousAction from the recorded action config (acceleration if
    longitudinal, steering if lateral), the shipped MuJoCo / classic-control ones from
    ACTION_NAMES; ``action 1``, ``a1``, ... where neither says (or the count differs)."""
    env = config.get("env") if isinstance(config.get("env"), dict) else {}
    action = ((env.get("highway_config") or {}).get("action") or {}) if env else {}
    names: list[tuple[str, str]] = []
    if action.get("type") == "ContinuousAction":
        names = ([("acceleration", "accel.")] if action.get("longitudinal", True) else []) + \
                ([("steering", "steer")] if action.get("lateral", True) else [])
    else:
        names = ACTION_NAMES.get(recorded_env_id(config) or "", [])
    if len(names) != dims:
        names = [(f"action {k + 1}", f"a{k + 1}") for k in range(dims)]
    return names


def _centroid(t: dict[str, Any]) -> np.ndarray | None:
    """A TSCF's centroid as (steps, action dims), NaN rows dropped; None without one."""
    c = t.get("centroid")
    if c is None:
        return None
    c = np.asarray(c, dtype=float)
    c = c.reshape(len(c), -1)
    c = c[np.isfinite(c).all(axis=1)]
    return c if len(c) else None


def centroid_levels(centroid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per action dimension of a centroid (in standard deviations of the refresh's
    actions): its mean over the centroid's steps, and its change from the first third of
    the steps to the last."""
    c = np.asarray(centroid, dtype=float)
    third = max(1, len(c) // 3)
    # rounded as the page prints them, so that a word and its number always agree
    return np.round(c.mean(axis=0), 1), np.round(c[-third:].mean(axis=0) - c[:third].mean(axis=0), 1)


def _sd(v: float) -> str:
    return f"{v:+.1f} sd".replace("-", "−")


def describe_actions(t: dict[str, Any], names: list[tuple[str, str]], most: int = 4) -> str:
    """What the agent does in a TSCF, from its centroid: per action dimension whether it
    is high, low or near the refresh's mean action (LEVEL_SD) and whether it rises or
    falls over the segment. With more than ``most`` dimensions only the ``most`` farthest
    from the mean are named."""
    c = _centroid(t)
    if c is None:
        return "no centroid recorded"
    level, change = centroid_levels(c)
    order = np.argsort(-np.abs(level), kind="stable")[:most] if len(level) > most else range(len(level))
    parts = []
    for k in order:
        word = "high" if level[k] >= LEVEL_SD else "low" if level[k] <= -LEVEL_SD else "near the mean"
        trend = ", rising" if change[k] >= LEVEL_SD else ", falling" if change[k] <= -LEVEL_SD else ""
        parts.append(f"{names[k][0]} {word} ({_sd(level[k])}{trend})")
    rest = len(level) - len(parts)
    return "; ".join(parts) + (f"; {rest} other dimensions nearer the mean" if rest > 0 else "")


def short_reading(t: dict[str, Any], names: list[tuple[str, str]], most: int = 2) -> str:
    """A TSCF's centroid in a few words for a graph's node: each action dimension's level
    (in sd, e.g. ``shoulder +1.3, elbow −0.9``), or with more than ``most`` dimensions the
    ``most`` farthest from the mean."""
    c = _centroid(t)
    if c is None:
        return ""
    level, _ = centroid_levels(c)
    # the dimensions in their own order when all are shown, else the farthest first
    order = range(len(level)) if len(level) <= most else np.argsort(-np.abs(level), kind="stable")[:most]
    return ", ".join(f"{names[k][1]} {level[k]:+.1f}".replace("-", "−") for k in order)


def weight_strength(rec: dict[str, Any]) -> dict[str, float]:
    """The per-TSCF strength the replay weights were computed from (the record's
    ``weight_strength``: z = tau / sd(R), the placebo's deranged or the flat control's
    zeros); for a record written before it was kept, tau over the refresh's return sd
    (``outcome_sd``) or tau itself."""
    if rec.get("weight_strength") is not None:
        return {k: float(v) for k, v in rec["weight_strength"].items()}
    tau = rec.get("tscf_strength") or {}
    sd = rec.get("outcome_sd")
    return {k: float(v) / sd if sd else float(v) for k, v in tau.items()}


def weight_shares(rec: dict[str, Any], temperature: float, signed: bool) -> dict[str, float]:
    """Share of the causal replay weight per TSCF among the transitions this refresh
    analysed: a transition of TSCF F weighs exp(z_F / T) (|z_F| unless signed), as the
    sampler's softmax over slots gives it, times the transitions in F."""
    tscfs = rec.get("tscfs") or []
    z = weight_strength(rec)
    if not tscfs or not z:
        return {}
    counts = np.array([t["n_segments"] * t["mean_length"] for t in tscfs])
    s = np.array([z.get(t["name"], 0.0) for t in tscfs], dtype=float)
    s = s if signed else np.abs(s)
    w = counts * np.exp((s - s.max()) / temperature)
    return {t["name"]: float(v) for t, v in zip(tscfs, w / w.sum(), strict=True)}


def transition_shares(rec: dict[str, Any]) -> dict[str, float]:
    """Share of the refresh's analysed transitions that belong to each TSCF."""
    tscfs = rec.get("tscfs") or []
    counts = np.array([t["n_segments"] * t["mean_length"] for t in tscfs], dtype=float)
    if not tscfs or counts.sum() <= 0:
        return {}
    return {t["name"]: float(v) for t, v in zip(tscfs, counts / counts.sum(), strict=True)}


def _episode_length(rec: dict[str, Any]) -> float | None:
    n = rec.get("n_episodes")
    return rec["n_transitions"] / n if n and rec.get("n_transitions") else None


def _num(v: float, digits: int = 2) -> str:
    return f"{v:+.{digits}f}".replace("-", "−")


def _pct(v: float) -> str:
    """A share as a whole percentage; one above 0 that rounds to 0 as ``<1%``."""
    return "<1%" if 0 < v < 0.005 else f"{v:.0%}"


def _paths(rec: dict[str, Any], name: str) -> str:
    """The directed paths from ``name`` to R the record keeps, with their strengths."""
    paths = (rec.get("paths") or {}).get(name, [])
    n_all = (rec.get("n_paths") or {}).get(name, len(paths))
    listed = "; ".join(" → ".join(p["path"]) + f" ({_num(p['strength'])})" for p in paths)
    if n_all > len(paths):
        return f"{n_all} directed paths, the strongest kept: {listed}"
    return f"path{'s' if len(paths) > 1 else ''} {listed}" if paths else "no path kept"


def factor_notes(rec: dict[str, Any]) -> dict[str, str]:
    """Why a TSCF has no place in the refresh's graph: left out (present in every episode
    or in none, or too rarely: no information), or a copy / complement of another."""
    out = {}
    rates = {t["name"]: t.get("presence_rate", np.nan) for t in rec.get("tscfs") or []}
    for name in rec.get("excluded_tscfs") or []:
        r = rates.get(name, np.nan)
        out[name] = ("in every episode:\nno information" if r >= 1 else "in no episode" if r <= 0
                     else "too rare or too common:\nno strength")
    for name, (other, sign) in (rec.get("aliased_tscfs") or {}).items():
        out[name] = (f"in the same episodes\nas {other}: one factor" if sign > 0 else
                     f"in exactly the episodes\n{other} is not: its mirror" if sign < 0 else
                     f"not told apart\nfrom {other}")
    return out


# ----------------------------------------------------------------- text


def summary_text(records: list[dict[str, Any]], config: dict[str, Any]) -> str:
    """The plain-text summary the CLI prints: how many analyses completed, every
    fallback, and for the latest complete one its graphs and the factor that moves the
    return most, described by what the agent does in it."""
    ok = [r for r in records if r["fallback"] is None]
    lines = [f"{len(records)} causal analyses, {len(ok)} complete, {len(records) - len(ok)} fell back."]
    for r in records:
        if r["fallback"] is not None:
            lines.append(f"  refresh {r['refresh']}: fell back: {r['fallback']}")
    if ok:
        last = ok[-1]
        tau = last.get("tscf_strength", {})
        z = weight_strength(last)
        lines.append(f"Latest complete analysis (refresh {last['refresh']}, {last['n_episodes']} episodes, "
                     f"{last.get('segments_per_episode', 0):.1f} segments per episode):")
        for e in last.get("pag", []):
            lines.append(f"  PAG  {e['text']}")
        for e in last.get("dag", []):
            lines.append(f"  DAG  {e['source']} -> {e['target']}  {e['strength']:+.3f}  ({e['rule']})")
        nonzero = {k: v for k, v in tau.items() if v}
        if nonzero:
            top = max(nonzero, key=lambda k: abs(nonzero[k]))
            tscf = next((t for t in last.get("tscfs", []) if t["name"] == top), {})
            c = _centroid(tscf) if tscf else None
            names = action_names(config, c.shape[1] if c is not None else 1)
            direction = "raises" if nonzero[top] > 0 else "lowers"
            lines.append(f"  {top} ({describe_actions(tscf, names) if tscf else '?'}) {direction} the return most: "
                         f"tau({top} -> R) = {nonzero[top]:+.3f} (return units), weight strength z = "
                         f"{z.get(top, 0.0):+.3f}, the sum over its {_paths(last, top)}")
        else:
            lines.append("  No TSCF has a directed path to the return: all transitions keep equal weight.")
        for lat in last.get("latent", []):
            lines.append(f"  latent confounder: {lat} (no strength)")
    return "\n".join(lines)


def _intro(records: list[dict[str, Any]], config: dict[str, Any], run_dir: Path) -> list[str]:
    """The page's opening: what ran, and how to read what follows."""
    buffer = config.get("buffer", {}) if isinstance(config.get("buffer"), dict) else {}
    algo = (config.get("algo") or {}).get("name", "?") if isinstance(config.get("algo"), dict) else "?"
    try:  # the run directory's <algo>-<buffer> names the controls (a flat run's config says erci)
        ids = parse_run_dir(Path(run_dir).resolve())
        model = model_name(str(ids["algo"]), str(ids["buffer"]))
    except ValueError:
        try:
            model = model_name(str(algo), str(buffer.get("name", "?")))
        except ValueError:
            model = f"{str(algo).upper()} with {buffer.get('name', '?')} replay"
    env_id = recorded_env_id(config) or "?"
    temperature = float(buffer.get("temperature", 1.0))
    signed = bool(buffer.get("signed_strength", False))
    source = next((r.get("strength_source") for r in records if r.get("strength_source")), "causal")
    ok = [r for r in records if r["fallback"] is None]
    control = {"shuffled": " **This is the placebo control**: each TSCF's weight strength is another TSCF's "
                           "(a derangement per refresh), so the table's z is not its own τ / sd(R).",
               "zero": " **This is the flat control**: every weight strength is 0, so the weights stay equal "
                       "whatever τ says."}.get(str(source), "")
    sign = ("z itself (buffer.signed_strength=true): a factor that raises the return is replayed more, one "
            "that lowers it less" if signed else
            "|z| (buffer.signed_strength=false): a factor that lowers the return is replayed more, as one "
            "that raises it by as much")
    if config:
        what = f"{model} on {env_id}"
        t_text = f"T = {temperature:g}"
    else:  # records only: an own training loop or the SB3 buffer wrote them
        what = ("Causal records without a training run's config.yaml (an own training loop's or the "
                "stable-baselines3 buffer's; model, environment and buffer keys are not recorded here)")
        t_text = "T the buffer's temperature (not recorded; 1 unless set)"
    return [
        f"# Why `{run_dir}` weighted what it weighted", "",
        f"{what}: {len(records)} causal refreshes, "
        f"{len(ok)} complete, {len(records) - len(ok)} fell back.{control}", "",
        f"Action dimensions: {_dimensions(records, config)}.", "",
        "**How to read this page.** At each refresh the causal module takes the episodes in the temporary "
        "buffer, cuts each episode's actions into segments (TICC) and groups similar segments into "
        "time-series causal factors, TSCFs (DTW k-means). F1, F2, ... are numbered within a refresh by when "
        "they first occur in an episode, so F2 in one refresh need not be F2 in the next; the figures follow "
        "a factor across refreshes by its centroid (a *track*). A TSCF is described here by its **centroid**: "
        "the typical action sequence of its segments, per action dimension in standard deviations (sd) of "
        "the actions that refresh analysed, so *high* / *low* mean above / below the refresh's mean action by "
        f"at least {LEVEL_SD} sd. GFCI then learns a PAG over the TSCFs' presence in an episode and the "
        "episode's return R, the PAG is resolved into a DAG, and τ(F → R), the total effect of F on R along "
        "the DAG's directed paths, is in return units: episodes with F score τ more, other factors as the "
        "DAG has them. The replay weights use the **weight strength** z = τ / sd(R) of the refresh: each "
        f"transition of F gets weight ∝ exp(s / T), {t_text}, with s = {sign}. A TSCF with no "
        "directed path to R has z = 0. These weights draw the causal share μ of each batch (μ = η at the first "
        "episode, falling to 0 at the last); the rest is drawn "
        + ("by PER's TD priorities." if str(buffer.get("name", "")).startswith("perci") else "uniformly."), ""]


def _dimensions(records: list[dict[str, Any]], config: dict[str, Any]) -> str:
    """The run's action dimensions as the page names them, with what each drives."""
    dims = next((c.shape[1] for r in records for c in map(_centroid, r.get("tscfs") or []) if c is not None), 0)
    if not dims:
        return "none recorded"
    names = action_names(config, dims)
    note = ACTION_NOTES.get(recorded_env_id(config) or "") if names != action_names({}, dims) else None
    return ", ".join(long for long, _ in names) + (f" ({note})" if note else "")


def _refresh_section(rec: dict[str, Any], config: dict[str, Any], temperature: float, signed: bool,
                     figure: str | None) -> list[str]:
    """One refresh: its TSCFs described by what the agent does, their effects and weights,
    the PAG and DAG (as a figure and as lists), and the time it took."""
    first, last = rec["episode_ids"]
    md = [f"## Refresh {rec['refresh']}: episodes {first}–{last}", ""]
    if rec["fallback"] is not None:
        return md + [f"The analysis fell back: {rec['fallback']}. The transitions it covered keep the weights "
                     "they had (those never weighted, the mean weight).", ""]
    length = _episode_length(rec)
    sd = rec.get("outcome_sd")
    md += [f"{rec['n_episodes']} episodes, {rec['n_transitions']} transitions"
           + (f" (an episode lasts {length:.0f} steps on average)" if length else "")
           + f", {rec.get('segments_per_episode', 0):.1f} segments per episode"
           + (f"; the return's sd over these episodes is {sd:.3g}." if sd else "."), ""]
    tscfs = rec.get("tscfs") or []
    dims = next((c.shape[1] for c in map(_centroid, tscfs) if c is not None), 1)
    names = action_names(config, dims)
    tau = rec.get("tscf_strength") or {}
    z = weight_strength(rec)
    share_w, share_t = weight_shares(rec, temperature, signed), transition_shares(rec)
    md += ["| TSCF | what the agent does (its centroid) | in episodes | lasts | first occurs | "
           "τ(F → R) | z | share of transitions → of weight |", "|---|---|---|---|---|---|---|---|"]
    for t in tscfs:
        n = t["name"]
        lasts = (f"{t['mean_length']:.0f} step{'' if round(t['mean_length']) == 1 else 's'}"
                 + (f" ({_pct(t['mean_length'] / length)})" if length else ""))
        pos = t.get("mean_first_position")
        segs = f"{t['n_segments']} segment{'' if t['n_segments'] == 1 else 's'}"
        md.append(f"| {n} | {describe_actions(t, names)} | {_pct(t['presence_rate'])} ({segs}) | "
                  f"{lasts} | {'—' if pos is None else f'{_pct(pos)} into it'} | {_num(tau.get(n, 0.0))} | "
                  f"{_num(z.get(n, 0.0))} | {_pct(share_t.get(n, 0))} → {_pct(share_w.get(n, 0))} |")
    md += ["", "_lasts_: the mean segment length (and its share of a mean episode); _first occurs_: how far into "
           "an episode (where it occurs) the factor first appears.", ""]
    nonzero = sorted((k for k, v in tau.items() if v), key=lambda k: -abs(tau[k]))
    by_name = {t["name"]: t for t in tscfs}
    for k in nonzero:
        verb = "raises" if tau[k] > 0 else "lowers"
        md.append(f"- **{k}** ({describe_actions(by_name.get(k, {}), names)}) {verb} the return: "
                  f"τ = {_num(tau[k])}, z = {_num(z.get(k, 0.0))}, through its {_paths(rec, k)}.")
    zero = [k for k, v in tau.items() if not v]
    notes = factor_notes(rec)
    if zero:
        md.append(f"- No directed path to R: {', '.join(zero)} (τ = 0; their transitions get the base weight"
                  + (", exp(0)" if not signed else "") + ").")
    for k, why in notes.items():
        md.append(f"- {k} has no place in the graph: {why.replace(chr(10), ' ')}.")
    for lat in rec.get("latent", []):
        md.append(f"- `{lat}`: a hidden common cause of its two ends (no directed path between them); "
                  "it carries no strength.")
    if rec.get("placebo_mapping"):
        md.append("- Placebo: each TSCF's weight strength is that of another, "
                  + ", ".join(f"{a} gets {b}'s" for a, b in rec["placebo_mapping"].items()) + ".")
    for n in rec.get("notes", []):
        md.append(f"- Temporal order: {n}.")
    md.append("")
    if figure:
        md += [f"![PAG and DAG of refresh {rec['refresh']}]({figure})", ""]
    md.append("PAG: " + (", ".join(f"`{e['text']}`" for e in rec.get("pag", [])) or "no edges"))
    md.append("")
    md.append("DAG: " + (", ".join(f"`{e['source']} -> {e['target']}` {e['strength']:+.3f} ({e['rule']})"
                                   for e in rec.get("dag", [])) or "no edges")
              + " (an edge into R in return units, one between factors as a regression coefficient of "
                "presence on presence).")
    md.append("")
    tm = rec.get("timings", {})
    md += ["Time: " + ", ".join(f"{k.removesuffix('_s')} {v:.2f} s" for k, v in tm.items()), ""]
    return md


# ----------------------------------------------------------------- figures


def _palette(n: int) -> list[str]:
    """One colour per track (or TSCF), as every figure of the report draws them."""
    from erci.explain.figures import tscf_color

    return [tscf_color(i) for i in range(n)]


def track_series(records: list[dict[str, Any]], config: dict[str, Any], temperature: float,
                 signed: bool) -> list[dict[str, Any]]:
    """Per track (a TSCF followed across refreshes by its centroid, erci.explain.tracks),
    what strengths.png draws: ``z`` (its weight strength at each refresh, the record's
    weight_strength, NaN where the track is absent), ``share`` (its share of the causal
    replay weight), ``names`` (its name in each refresh) and ``label`` (the track and its
    latest centroid's levels)."""
    tracks = track_tscfs(records)
    n_tracks = 1 + max((t for m in tracks for t in m.values()), default=-1)
    shares = [weight_shares(r, temperature, signed) for r in records]
    out = []
    for k in range(n_tracks):
        z, share, names = np.full(len(records), np.nan), np.zeros(len(records)), [""] * len(records)
        reading = ""
        for i, (r, m) in enumerate(zip(records, tracks, strict=True)):
            for name, t in m.items():
                if t != k:
                    continue
                z[i] = weight_strength(r).get(name, np.nan)
                share[i] = shares[i].get(name, 0.0)
                names[i] = name
                tscf = next(x for x in r.get("tscfs", []) if x["name"] == name)
                c = _centroid(tscf)
                reading = short_reading(tscf, action_names(config, c.shape[1])) if c is not None else ""
        out.append({"z": z, "share": share, "names": names,
                    "label": f"track {k + 1}" + (f": {reading}" if reading else "")})
    return out


def _figures(records: list[dict[str, Any]], out: Path, temperature: float, signed: bool,
             config: dict[str, Any], run_dir: Path | None = None) -> list[str]:
    """strengths.png (z per track and each track's share of the weight), timings.png and,
    where ``run_dir`` has an episodes.csv, training.png; returns their file names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from erci.analysis.plots import save_figure

    made = []
    refresh = np.array([r["refresh"] for r in records])
    series = track_series(records, config, temperature, signed)
    if series:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.0))
        bottom = np.zeros(len(records))
        for k, tr in enumerate(series):
            color = _palette(len(series))[k]
            axes[0].plot(refresh, tr["z"], "o-", color=color, ms=4, lw=1.2, label=tr["label"])
            # only factors with a path to R are named: the many at 0 would pile up
            for i in np.flatnonzero(np.isfinite(tr["z"]) & (tr["z"] != 0)):
                axes[0].annotate(tr["names"][i], (refresh[i], tr["z"][i]), xytext=(3, 3),
                                 textcoords="offset points", fontsize=6.5, color=color)
            axes[1].bar(refresh, tr["share"], bottom=bottom, color=color, label=tr["label"])
            bottom += tr["share"]
        axes[0].axhline(0, color="black", lw=0.7)
        axes[0].set(xlabel="refresh", ylabel="z = τ / sd(R)",
                    title="Weight strength z per TSCF (what the replay weights use"
                          + (")" if signed else ", as |z|)"))
        axes[1].set(xlabel="refresh", ylabel="share", ylim=(0, 1),
                    title="Share of the causal replay weight per TSCF")
        for ax in axes:
            ax.xaxis.set_major_locator(MaxNLocator(integer=True))
            ax.title.set_fontsize(9)
        axes[1].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                       title="tracks: a TSCF followed by its\ncentroid (its latest centroid's\n"
                             "levels, in sd); point labels:\nthe refresh's own names", title_fontsize=6.5)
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
    if run_dir is not None and (Path(run_dir) / EPISODES).exists():
        made += _training_figure(Path(run_dir), records, out)
    return made


def _has_dose(run_dir: Path) -> bool:
    path = Path(run_dir) / EPISODES
    return path.exists() and "redirected_share" in path.read_text().split("\n", 1)[0].split(",")


def _training_figure(run_dir: Path, records: list[dict[str, Any]], out: Path) -> list[str]:
    """training.png: the return (10-episode moving average) and mu (and the dose, where
    logged) per episode, the refreshes marked; [] when episodes.csv has no return."""
    import matplotlib.pyplot as plt

    from erci.analysis.metrics import moving_average
    from erci.analysis.plots import save_figure

    df = read_episodes(run_dir)
    if "return" not in df or df.empty:
        return []
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    axes[0].plot(df["episode"], df["return"], color="#bbbbbb", lw=0.6, label="return")
    ma = moving_average(df["return"].to_numpy(float), 10)  # trailing: from the 10th episode on
    axes[0].plot(df["episode"].to_numpy()[len(df) - len(ma):], ma, color="#0072B2", lw=1.4,
                 label="moving average (10)")
    axes[0].set(xlabel="episode", ylabel="return", title="Return per episode")
    if "mu" in df:
        axes[1].plot(df["episode"], df["mu"], color="#009E73", label="μ (causal share of a batch)")
    if "redirected_share" in df:
        axes[1].plot(df["episode"], df["redirected_share"], color="#D55E00", label="share redirected, μ·TV(w, q)")
    axes[1].set(xlabel="episode", ylabel="share of draws", ylim=(0, 1), title="Mixing weight and dose")
    for rec in records:
        ep = (rec.get("episode_ids") or [None, None])[1]
        for ax in axes if ep is not None else []:
            ax.axvline(ep, color="black", lw=0.5, ls=":")
    for ax in axes:
        ax.legend(fontsize=7)
        ax.title.set_fontsize(9)
    fig.tight_layout()
    save_figure(fig, out, "training", dpi=120)
    return ["training.png"]


def graph_figure(rec: dict[str, Any], out: Path, config: dict[str, Any], track: dict[str, int] | None = None,
                 n_tracks: int = 0) -> str | None:
    """``refresh_<k>_graphs.png``: the refresh's PAG beside its resolved DAG (the
    overtaking study's drawing, erci.explain.figures), every TSCF a node coloured as its
    track in strengths.png, its centroid's levels beside it and, for a factor left out of
    the graph, why; returns the file name (None for a fallback)."""
    if rec["fallback"] is not None or not rec.get("tscfs"):
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from erci.analysis.plots import save_figure
    from erci.explain.figures import draw_dag, draw_pag

    outcome = rec.get("outcome", "R")
    tscfs = rec["tscfs"]
    names = [t["name"] for t in tscfs]
    palette = _palette(max(n_tracks, len(names)))
    track = track or {n: i for i, n in enumerate(names)}
    colors = {n: palette[track.get(n, i) % len(palette)] for i, n in enumerate(names)}
    colors[outcome] = "#333333"
    dims = next((c.shape[1] for c in map(_centroid, tscfs) if c is not None), 1)
    readings = {t["name"]: short_reading(t, action_names(config, dims)) for t in tscfs}
    readings = {k: v for k, v in readings.items() if v}
    notes = factor_notes(rec)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.0))
    draw_pag(axes[0], rec.get("pag", []), [*names, outcome], outcome,
             f"refresh {rec['refresh']}: PAG (GFCI) over the TSCFs and the return {outcome}", colors, notes, readings)
    draw_dag(axes[1], rec.get("dag", []), [*names, outcome], outcome,
             "resolved DAG (edge strengths: into R in return units)", colors, notes=notes, readings=readings)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.text(0.5, 0.04, "beside each TSCF: its centroid's level per action dimension (the two farthest from the "
             "refresh's mean action where it has more), in sd of the refresh's actions", ha="center", fontsize=8,
             color="#333333")
    name = f"refresh_{rec['refresh']}_graphs"
    save_figure(fig, out, name, dpi=110)
    return f"{name}.png"


# ----------------------------------------------------------------- the report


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
    buffer = config.get("buffer", {}) if isinstance(config.get("buffer"), dict) else {}
    temperature = float(buffer.get("temperature", 1.0))
    signed = bool(buffer.get("signed_strength", False))
    figs = _figures(records, out, temperature, signed, config, Path(run_dir))
    tracks = track_tscfs(records)
    n_tracks = 1 + max((t for m in tracks for t in m.values()), default=-1)
    md = _intro(records, config, Path(run_dir))
    md += ["## In short", "", "```", summary_text(records, config), "```", ""]
    if "strengths.png" in figs:
        md += ["## Over training", "",
               "Left: each TSCF's weight strength z at each refresh, a line joining the refreshes where the same "
               "factor (by its centroid) appears. Right: the share of the causal replay weight each received.", "",
               "![weight strength and share of weight per TSCF](strengths.png)", ""]
    if "training.png" in figs:
        md += ["## Training", "", "The run's return per episode (its 10-episode moving average), and μ, the share of "
               "each batch drawn from the causal weights (paper Eq. 6)" + (", with the share of draws they move off "
               "the base sampler (μ·TV(w, q))" if _has_dose(Path(run_dir)) else "")
               + "; dotted lines: the refreshes.", "", "![return and mu over training](training.png)", ""]
    md += ["![time per stage of each refresh](timings.png)", "",
           "The first refresh's time includes numba's one-off compilation of the TICC and DTW kernels in this "
           "process (a few seconds); the later refreshes show the steady cost.", ""]
    for rec, track in zip(records, tracks, strict=True):
        figure = graph_figure(rec, out, config, track, n_tracks)
        md += _refresh_section(rec, config, temperature, signed, figure)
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
