"""Run the dose-response study's cells (issue 40, docs/results-dose.md), one stream at a time.

Each stream is an ordered list of paper-protocol cells (1000 episodes, one torch thread);
a cell already finished under ``--results`` or already committed under
``results/reference`` is skipped, an interrupted one resumes, so the same command
continues a stopped stream. Run two streams side by side, from a snapshot of a commit:

    python scripts/dose_study.py --stream reacher --results /path/results
    python scripts/dose_study.py --stream highway --results /path/results

(``--stream racetrack``: issue 41's Racetrack pilot, a stream of its own.) Two processes
may run one stream: a cell the other one trains (its run directory's lock is held) is
skipped, so each takes the next free cell; a conditional dose then sees only the runs
finished by the time it is due.
``--list`` prints a stream's cells and which are done. Each cell's run directory is
``<results>/<group>/<name>/raw/paper/<env>/<algo>-<buffer>/seed_<n>``; ``make study-reference
STUDY_RUNS=<results>`` adds every group's finished cells to ``results/reference/<group>/<name>``
and rebuilds the tables, figures and pages that read them (one group by hand: ``python -m
erci.analysis.reference --add --runs <results>/<group>/<name>/raw/paper --reference
results/reference/<group>/<name> --profile paper``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from erci.run.episodes import read_episodes

REFERENCE = Path("results/reference")
LOCKED_EXIT = 75  # erci.train's exit status when another process holds the run's lock
PILOT_TD3_MAX_H = 1.0  # issue 41: the pilot adds the TD3 pair if a cell costs <= 1 core-hour

# The dose path of ERCI's own mixing (eta 1.0, then sharper softmaxes, then the paper's
# literal raw-tau weights) and the known-harm positive control, all TD3-ERCI. Fixed here
# before the cells ran; docs/results-dose.md says why each.
DOSES = {
    "warmup": ["buffer=erci", "buffer.strengths=warmup", "buffer.eta=1.0"],
    "eta1": ["buffer=erci", "buffer.eta=1.0"],
    "eta1_t0.25": ["buffer=erci", "buffer.eta=1.0", "buffer.temperature=0.25"],
    "eta1_t0.1": ["buffer=erci", "buffer.eta=1.0", "buffer.temperature=0.1"],  # while eta1_t0.25 < 0.5
    "eta1_literal": ["buffer=erci", "buffer.eta=1.0", "buffer.strength_scale=none"],  # while eta1_t0.1 < 0.5
}
# The paper's literal weights at the committed eta (issue 40 item 4): a reading of the study.
LITERAL = ["buffer=erci", "buffer.strength_scale=none"]


# The dose path goes on past a dose only while its finished cells' median redirected share
# stays below this (docs/results-dose.md): the later doses run on that condition.
PATH_TARGET = 0.5
PATH = ["eta1", "eta1_t0.25", "eta1_t0.1", "eta1_literal"]


@dataclass(frozen=True)
class Cell:
    group: str  # dose | readings | cross_cpu | seeds (issue 41)
    name: str  # the dose or reading ("" for a baseline rerun)
    env: str
    algo: str
    seed: int
    overrides: tuple[str, ...]
    after: str = ""  # run only while this earlier dose's median share stays below PATH_TARGET
    cost_gate: bool = False  # the pilot's TD3 pair: run only if a DDPG pilot cell costs <= PILOT_TD3_MAX_H

    def results_dir(self, root: Path) -> Path:
        return root / self.group / "raw" if not self.name else root / self.group / self.name / "raw"

    def reference_root(self) -> Path:
        base = REFERENCE / self.group if not self.name else REFERENCE / self.group / self.name
        return base / "raw" / "paper" / self.env

    def run_glob(self) -> str:
        buffer = next(o.split("=", 1)[1] for o in self.overrides if o.startswith("buffer="))
        suffix = "_warmup" if "buffer.strengths=warmup" in self.overrides else ""
        return f"{self.algo}-{buffer}{suffix}/seed_{self.seed}"

    def done(self, root: Path) -> str | None:
        for base in (self.results_dir(root) / "paper" / self.env, self.reference_root()):
            if (base / self.run_glob() / "summary.json").exists():
                return str(base / self.run_glob())
        return None

    def gate_closed(self, root: Path) -> str | None:
        """Why the pilot's TD3 pair is not run, else None (issue 41, fixed before the cells
        ran): it runs only if the DDPG pilot cells cost a median of at most PILOT_TD3_MAX_H
        core-hours (one process, one torch thread: wall hours are core-hours), decided once
        every one of them has finished, so the pair is never cut by a later DDPG cell."""
        if not self.cost_gate:
            return None
        ddpg = [c for c in streams()["racetrack"] if c.algo == "ddpg"]
        done = [c.done(root) for c in ddpg]
        if None in done:
            return (f"{done.count(None)} of the {len(ddpg)} DDPG pilot cells have not finished, "
                    "so their cost is not known yet")
        hours = [float(json.loads((Path(d) / "summary.json").read_text())["wall_time"]) / 3600 for d in done]
        median = float(np.median(hours))
        if median > PILOT_TD3_MAX_H:
            return (f"a DDPG pilot cell costs a median {median:.2f} core-hours over {len(hours)} cells "
                    f"(> {PILOT_TD3_MAX_H:g}: the TD3 pair is left out)")
        return None

    def path_ended(self, root: Path) -> str | None:
        """Why this conditional dose is not run, else None: the path ended at an earlier dose,
        the first whose finished runs' median redirected share reached PATH_TARGET. Every
        earlier dose of the path counts, not only the one just before (a path that ended at
        T 0.25 runs neither T 0.1 nor the literal weights for later seeds)."""
        if not self.after:
            return None
        for dose in PATH[:PATH.index(self.name)]:
            shares: dict[str, float] = {}
            for base in (root / "dose" / dose / "raw" / "paper" / self.env,
                         REFERENCE / "dose" / dose / "raw" / "paper" / self.env):
                for run in sorted(base.glob(f"{self.algo}-erci/seed_*")):
                    if (run / "summary.json").exists() and run.name not in shares:
                        shares[run.name] = float(read_episodes(run)["redirected_share"].median())
            if shares and float(np.median(list(shares.values()))) >= PATH_TARGET:
                return (f"the path ended at {dose} (median share {float(np.median(list(shares.values()))):.2f} "
                        f">= {PATH_TARGET} over {len(shares)} runs)")
        return None

    def command(self, root: Path) -> list[str]:
        fast = ["env.fast=true"] if self.env == "highway" else []
        return [sys.executable, "-m", "erci.train", "profile=paper", "torch_threads=1",
                "logging.progress_bar=false", f"env={self.env}", f"algo={self.algo}", *self.overrides, *fast,
                f"seed={self.seed}", f"results_dir={self.results_dir(root)}"]


def _doses(env: str, seeds: range, names: list[str]) -> list[Cell]:
    """Seed-major cells of ``names``; a dose of the path after its first two depends on the one before."""
    def after(n: str) -> str:
        return PATH[PATH.index(n) - 1] if n in PATH[2:] else ""

    return [Cell("dose", n, env, "td3", s, tuple(DOSES[n]), after(n)) for s in seeds for n in names]


def _literal(env: str, seeds: range) -> list[Cell]:
    return [Cell("readings", "strength_scale_none", env, a, s, tuple(LITERAL)) for s in seeds for a in ("td3", "ddpg")]


def streams() -> dict[str, list[Cell]]:
    """The two streams, each in the order its cells run. Reacher's doses use seeds 0-4
    beside the same-CPU TD3 baseline (seed 0 is in results/reference/cross_cpu, 1-4 run
    here); Highway's use seeds 5-9, the seeds of its AMD TD3 baseline and flat control
    (results/reference/extra_seeds). The positive control comes first: it says whether
    the protocol can see a replay change at all. The Highway stream also runs issue 41's
    same-CPU seeds of TD3-ERCI vs TD3."""
    baseline = [Cell("cross_cpu", "", "reacher", "td3", s, ("buffer=uniform",)) for s in range(1, 5)]
    reacher_control = _doses("reacher", range(5), ["warmup"])
    reacher = [c for pair in zip([None, *baseline], reacher_control, strict=True) for c in pair if c is not None]
    reacher += _doses("reacher", range(5), PATH) + _literal("reacher", range(5))
    reacher += _literal("humanoid", range(5))
    # Issue 41's other registered count: Humanoid TD3-PERCI vs TD3-PER at 20 seeds per arm on
    # AMD EPYC. The committed seeds 0-4 are Intel, so they are rerun, then 5-19 run; seed-major,
    # so that the two arms never differ by more than one seed.
    for s in range(20):
        reacher += [Cell("seeds", "", "humanoid", "td3", s, (b,)) for b in ("buffer=per", "buffer=perci")]
    # Issue 41's registered count (docs/results-paper.md, "Seeds where they decide"): Highway
    # TD3-ERCI vs TD3 at 10 seeds per arm on one CPU type. TD3 seeds 5-9 are AMD
    # (extra_seeds); TD3-ERCI 5-9 run here first (they are also the committed dose on the
    # Highway panel), then the Intel seeds 0-4 of both arms are rerun on AMD, one pair after
    # each seed's doses. Issue 41's cells go to their own group, "seeds" (results/reference/seeds),
    # so that no committed table that reads extra_seeds or cross_cpu moves under them.
    highway = _doses("highway", range(5, 10), ["warmup"])
    highway += [Cell("seeds", "", "highway", "td3", s, ("buffer=erci",)) for s in range(5, 10)]
    for s in range(5, 10):
        highway += _doses("highway", range(s, s + 1), PATH)
        highway += [Cell("seeds", "", "highway", "td3", s - 5, (b,)) for b in ("buffer=uniform", "buffer=erci")]
    highway += _literal("highway", range(5))
    # Issue 41's Racetrack pilot, apart from the grid: DDPG vs DDPG-ERCI, seeds 0-4, episodes
    # ended after 300 policy steps (highway-env <= 1.5's limit; a stated reading, docs/protocol.md
    # §1), seed-major so that any prefix of it is a balanced pilot.
    # Then the TD3 vs TD3-ERCI pair, only if a DDPG cell cost at most PILOT_TD3_MAX_H (the rule).
    racetrack = [Cell("racetrack_pilot", "", "racetrack", algo, s, (b, "env.max_episode_steps=300"),
                      cost_gate=algo == "td3")
                 for algo in ("ddpg", "td3") for s in range(5) for b in ("buffer=uniform", "buffer=erci")]
    return {"reacher": reacher, "highway": highway, "racetrack": racetrack}


def groups() -> list[str]:
    """Every stream's run groups, ``<group>`` or ``<group>/<name>`` (each a ``raw/paper`` tree
    under the results and under results/reference), in the order they first appear."""
    return list(dict.fromkeys(str(c.results_dir(Path()).parent) for s in streams().values() for c in s))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python scripts/dose_study.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--stream", choices=sorted(streams()))
    ap.add_argument("--results", type=Path, default=Path("results"), help="where the runs go (git-ignored)")
    ap.add_argument("--list", action="store_true", help="print the stream's cells and exit")
    ap.add_argument("--groups", action="store_true",
                    help="print every stream's run groups (<group>[/<name>], relative to --results and to "
                         "results/reference; make study-add commits them) and exit")
    args = ap.parse_args(argv)
    if args.groups:
        print(" ".join(groups()))
        return 0
    if args.stream is None:
        ap.error("--stream is required (or --groups)")
    cells = streams()[args.stream]
    held: list[str] = []
    tally: Counter[str] = Counter()
    for i, cell in enumerate(cells, 1):
        where = cell.done(args.results)
        label = f"[{i}/{len(cells)}] {cell.group}/{cell.name or '-'} {cell.env} {cell.run_glob()}"
        if where is not None:
            print(f"{label}: done ({where})", flush=True)
            tally["done"] += 1
            continue
        ended = cell.path_ended(args.results) or cell.gate_closed(args.results)
        if ended is not None and args.list and cell.cost_gate and ended.endswith("not known yet"):
            print(f"{label}: to run if a DDPG pilot cell costs <= {PILOT_TD3_MAX_H:g} core-hour", flush=True)
            tally["to run"] += 1
            continue
        if ended is not None:
            print(f"{label}: skipped, {ended}", flush=True)
            tally["skipped"] += 1
            continue
        if args.list:
            print(f"{label}: to run" + (f" (while {cell.after}'s median share < {PATH_TARGET})" if cell.after else ""),
                  flush=True)
            tally["to run"] += 1
            continue
        print(f"{label}: running", flush=True)
        rc = subprocess.call(cell.command(args.results))
        if rc == LOCKED_EXIT:  # another worker of this stream trains it: take the next cell
            print(f"{label}: skipped, another process trains it (its lock is held)", flush=True)
            held.append(label)
            continue
        if rc != 0:
            print(f"{label}: failed with exit code {rc}", flush=True)
            return rc
    if args.list:
        print(f"{args.stream}: {tally['done']} done, {tally['to run']} to run, {tally['skipped']} skipped "
              f"of {len(cells)}", flush=True)
    if held:
        print(f"{len(held)} cell(s) left to the processes training them; run the stream again once they "
              "finish to take any they leave", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
