"""Find the runs of a sweep on disk and compute each run's metrics."""

from __future__ import annotations

import argparse
import copy
import sys
from collections.abc import Collection, Iterator
from pathlib import Path

import pandas as pd
import yaml

from erci.analysis.metrics import RunMetrics, compute
from erci.run.episodes import read_episodes
from erci.run.layout import CONFIG, find_runs, is_finished, parse_run_dir
from erci.run.memo import read_once

MODEL_NAMES = {("ddpg", "uniform"): "DDPG", ("ddpg", "erci"): "DDPG-ERCI", ("td3", "uniform"): "TD3",
               ("td3", "erci"): "TD3-ERCI", ("ddpg", "per"): "DDPG-PER", ("ddpg", "perci"): "DDPG-PERCI",
               ("td3", "per"): "TD3-PER", ("td3", "perci"): "TD3-PERCI"}
MODELS = list(MODEL_NAMES.values())
# The controls (buffer=erci_placebo / erci_flat, or perci with buffer.strengths=shuffled /
# zero): not models of the paper's tables, compared with ERCI by erci.analysis.verdict.
CONTROL_NAMES = {(a, f"{b}_{control}"): f"{MODEL_NAMES[(a, b)]}-{control}"
                 for a in ("ddpg", "td3") for b in ("erci", "perci") for control in ("placebo", "flat")}
ENVS = ["highway", "intersection", "racetrack", "reacher", "humanoid"]


def ordered_envs(envs) -> list[str]:
    """``envs`` in the tables' order (ENVS, then any other by name): the one order every
    statistic over several environments takes them in, so that the same comparison draws the
    same bootstrap wherever it is computed."""
    return sorted(set(envs), key=lambda e: (ENVS.index(e) if e in ENVS else len(ENVS), e))
# The committed reference as the Makefile names it (relative to the checkout's root), and
# that root, where a suggested `make` command is run and the reference is looked for.
REFERENCE = Path("results/reference")
ROOT = Path(__file__).resolve().parents[2]


def model_name(algo: str, buffer: str) -> str:
    """Display name of a run directory's <algo>-<buffer> (e.g. TD3-ERCI, TD3-ERCI-placebo)."""
    try:
        return {**MODEL_NAMES, **CONTROL_NAMES}[(algo, buffer)]
    except KeyError:
        raise ValueError(f"unknown model {algo}-{buffer}: not one of the paper's eight models "
                         "or their placebo / flat controls") from None


def parse_envs(text: str | None) -> list[str] | None:
    """An ``--envs`` option (comma-separated environment names) as a list, None when not
    given; an unknown name is an argparse error naming it, before any run is read."""
    if text is None:
        return None
    envs = [e.strip() for e in text.split(",") if e.strip()]
    unknown = [e for e in envs if e not in ENVS]
    if not envs or unknown:
        raise argparse.ArgumentTypeError(
            f"{text!r}: {'unknown environment(s) ' + ', '.join(unknown) if unknown else 'empty'}; "
            f"choose from {', '.join(ENVS)}")
    return envs


def add_envs_option(ap: argparse.ArgumentParser) -> None:
    """The analysis CLIs' shared ``--envs`` option."""
    ap.add_argument("--envs", type=parse_envs, default=None,
                    help="only these environments' runs, comma-separated (e.g. reacher,highway; "
                         "default: every environment under --runs)")


def warn_absent_envs(root: Path, envs: Collection[str] | None) -> None:
    """Warn about each environment asked for by ``--envs`` that has no run under ``root``."""
    if not envs:
        return
    have = {r.parts[-3] for r in find_runs(root, envs)}
    for env in envs:
        if env not in have:
            print(f"warning: --envs {env}: no runs of it under {root}", file=sys.stderr)


def expected_envs(root: Path, envs: Collection[str] | None) -> list[str] | None:
    """The environments whose cells an analysis of ``root`` should find: ``envs`` (--envs)
    when given; the environment ``root`` is when it is one environment's directory
    (<profile>/<env>, its runs <algo>-<buffer>/seed_<n> right below it); else None (all).

    Only these count as missing when a cell has no run: results/raw/paper/reacher cannot
    hold a Highway cell, so its table must not report Highway's cells as missing."""
    if envs:
        return list(envs)
    root = Path(root)
    runs = find_runs(root)
    if runs and all(len(r.relative_to(root).parts) == 2 for r in runs):
        return sorted({r.parts[-3] for r in runs})
    return None


def of_envs(envs: Collection[str] | None) -> str:
    """`` of --envs a,b`` for an error message about an --envs selection ('' without one)."""
    return f" of --envs {','.join(envs)}" if envs else ""


def no_runs_error(runs: Path, problem: str, option: str = "--runs", target: str | None = "tables plots") -> str:
    """A one-line error for a ``--runs`` directory that is missing or holds no runs, naming
    what to run instead: the sweep that trains its profile's runs (`make reproduce-table1
    PROFILE=<profile>`) and, where ``target`` is given and the committed reference holds the
    same runs, `make <target> RUNS=results/reference/raw/<profile>...`, which reads those.

    The profile is the part after ``raw`` in ``runs`` (results/raw/<profile>[/<env>]);
    without one the message gives the layout a run root has."""
    head = f"error: {option} {runs}: {problem}"
    parts = Path(runs).parts
    raw = max((i for i, part in enumerate(parts[:-1]) if part == "raw"), default=None)
    if raw is None:
        return (f"{head}; give the root of a profile's runs, e.g. results/raw/quick "
                f"(`make reproduce-table1 PROFILE=quick` trains it) or the committed {REFERENCE}/raw/quick")
    profile, rest = parts[raw + 1], parts[raw + 2:]
    # the sweep writes to <RESULTS>/raw/<profile>: name RESULTS where it is not the default
    results = Path(*parts[:raw]) if raw else Path(".")
    other = "" if results == Path("results") else f" RESULTS={results}"
    hint = f"{head}; train its runs with `make reproduce-table1 PROFILE={profile}{other}`"
    committed = REFERENCE.joinpath("raw", profile, *rest)
    # the suggestion is a make command, run in the checkout's root; never the missing path itself
    if target is not None and (ROOT / committed).is_dir() and Path(runs).resolve() != (ROOT / committed).resolve():
        hint += f", or read the committed ones with `make {target} PROFILE={profile} RUNS={committed}`"
    return hint


# the one validating reader of episodes.csv (erci.run.episodes), under the name analysis uses
load_episodes = read_episodes


# libyaml's parser under PyYAML's own safe constructor and resolver: the same objects as
# yaml.safe_load, about ten times faster, which the analyses reading hundreds of runs'
# config.yaml need (parsing took most of make readings-tables); pure Python where absent
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def recorded(run_dir: Path) -> dict:
    """Everything a run recorded in its config.yaml (``{}`` when it has none or it is
    unreadable, with a warning): its config, versions and provenance. Read once per
    :func:`erci.run.memo.memoised_reads` block."""
    path = Path(run_dir) / CONFIG
    if not path.exists():
        return {}
    return read_once("config", path, _read_config, copy.deepcopy)


def _read_config(path: Path) -> dict:
    try:
        saved = yaml.load(path.read_text(), Loader=_SAFE_LOADER)
    except (OSError, yaml.YAMLError) as exc:
        print(f"warning: {path}: unreadable ({exc}); its recorded config is ignored", file=sys.stderr)
        return {}
    return saved if isinstance(saved, dict) else {}


def recorded_config(run_dir: Path, saved: dict | None = None) -> dict:
    """The resolved config a run recorded in its config.yaml (``{}`` when it has none), so
    the analysis can tell what a run actually ran (e.g. highway-v0 or highway-fast-v0)."""
    saved = recorded(run_dir) if saved is None else saved
    cfg = saved.get("config", saved)
    return cfg if isinstance(cfg, dict) else {}


def recorded_cpu(saved: dict) -> str | None:
    """The CPU type a run's provenance records, as "<vendor> family <f> model <m>" (e.g.
    "Intel family 6 model 167"): bit-identity holds only within one CPU type, so tables say
    which type each environment's runs ran on. None where the run recorded no provenance."""
    provenance = saved.get("provenance")
    cpu = provenance.get("cpu") if isinstance(provenance, dict) else None
    if not isinstance(cpu, dict) or not cpu.get("model"):
        return None
    vendor = {"GenuineIntel": "Intel", "AuthenticAMD": "AMD"}.get(str(cpu.get("vendor")), str(cpu.get("vendor")))
    return f"{vendor} family {cpu.get('family')} model {cpu.get('model')}"


def recorded_env_id(cfg: dict) -> str | None:
    """The Gymnasium id a run's recorded config trained on: ``fast_id`` when ``env.fast``
    chose it (as erci.envs does), else ``id``; None when the config does not say."""
    env = cfg.get("env")
    if not isinstance(env, dict):
        return None
    return env.get("fast_id") if env.get("fast") and env.get("fast_id") else env.get("id")


def scored_runs(root: Path, window: int = 10, envs: Collection[str] | None = None
                ) -> Iterator[tuple[Path, dict[str, object], pd.DataFrame, RunMetrics]]:
    """Every readable, non-empty run under ``root`` (of ``envs``, default all) with its
    identifiers, episodes and metrics; a directory that is not a run (or has no readable
    episodes.csv) is skipped with a warning."""
    for run_dir in find_runs(root, envs):
        try:
            ids = parse_run_dir(run_dir)
            df = load_episodes(run_dir)
        except ValueError as exc:
            print(f"warning: skipping {exc}", file=sys.stderr)
            continue
        if df.empty:
            continue
        yield run_dir, ids, df, compute(df["return"].to_numpy(), df["env_steps"].to_numpy(), window)


def run_metrics(root: Path, window: int = 10, envs: Collection[str] | None = None) -> pd.DataFrame:
    """One row per run (of ``envs``, default all): identifiers, completeness and
    AS/BS/SAS/SAS_steps/ACS."""
    rows = []
    for run_dir, ids, df, m in scored_runs(root, window, envs):
        saved = recorded(run_dir)
        rows.append({**ids, "model": model_name(str(ids["algo"]), str(ids["buffer"])),
                     "env_id": recorded_env_id(recorded_config(run_dir, saved)), "cpu": recorded_cpu(saved),
                     "complete": is_finished(run_dir), **m.to_dict(),
                     "env_steps": int(df["env_steps"].iloc[-1]), "wall_time": float(df["wall_time"].iloc[-1]),
                     "run_dir": str(run_dir)})
    return pd.DataFrame(rows)
