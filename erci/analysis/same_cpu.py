"""Baseline arms on one CPU type: the committed paper arms with whole reruns swapped in.

The committed paper cells ran on Intel Xeon and AMD EPYC; the study's cells on AMD EPYC.
Where a rerun group (``results/reference/cross_cpu``, then the registered seeds' group
``results/reference/seeds``) reruns *every* seed a paper arm holds, that arm can be compared
on one CPU type by swapping it for those reruns; an arm rerun only in part stays as committed
(mixing the two inside one arm would be worse than either). This module is the one place the
rule lives: ``make readings-same-cpu`` builds its overlay with it and the literal-reading
table (:mod:`erci.analysis.snippets`) names the swapped arms' CPU types with it.

    python -m erci.analysis.same_cpu --reference results/reference --out /tmp/overlay/raw/paper
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

# in the order they are tried: the first group that reruns the whole arm is used
RERUN_GROUPS = ("cross_cpu", "seeds")


def rerun_whole(root: Path, env: str, arm: str, paper: Path | None = None) -> list[Path]:
    """The run directories that replace the paper arm ``env/arm`` (of ``paper``, by default
    the reference ``root``'s raw/paper): from the first of :data:`RERUN_GROUPS` under ``root``
    that reruns every seed the paper arm holds, those seeds' runs; [] where none does (the arm
    stays as committed)."""
    paper = root / "raw" / "paper" if paper is None else paper
    theirs = sorted(p.name for p in (paper / env / arm).glob("seed_*"))
    for group in RERUN_GROUPS:
        rerun = root / group / "raw" / "paper" / env / arm
        if theirs and all((rerun / s).is_dir() for s in theirs):
            return [rerun / s for s in theirs]
    return []


def build_overlay(root: Path, out: Path, paper: Path | None = None) -> dict[str, Path]:
    """Copy the paper runs (``paper``, by default the reference ``root``'s raw/paper) to
    ``out`` (a new ``raw/paper`` tree) with every arm :func:`rerun_whole` finds swapped for
    its reruns; the swapped arms, each with the group directory its runs came from."""
    paper = root / "raw" / "paper" if paper is None else paper
    if not paper.is_dir():
        raise FileNotFoundError(f"{paper}: no committed paper runs to lay the reruns over")
    if out.exists():
        raise FileExistsError(f"{out}: the overlay goes into a new directory")
    shutil.copytree(paper, out)
    swapped: dict[str, Path] = {}
    for arm_dir in sorted(paper.glob("*/*")):
        env, arm = arm_dir.parent.name, arm_dir.name
        runs = rerun_whole(root, env, arm, paper)
        if not runs:
            continue
        shutil.rmtree(out / env / arm)
        for run in runs:
            shutil.copytree(run, out / env / arm / run.name)
        swapped[f"{env}/{arm}"] = runs[0].parent.parent.parent
    return swapped


def main(argv: list[str] | None = None) -> int:
    """CLI: build the overlay and print one line per swapped arm."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reference", type=Path, default=Path("results/reference"))
    ap.add_argument("--paper", type=Path, help="the paper runs to lay the reruns over (default: REFERENCE/raw/paper)")
    ap.add_argument("--out", type=Path, required=True, help="a new directory: the overlay's raw/paper tree")
    args = ap.parse_args(argv)
    try:
        swapped = build_overlay(args.reference, args.out, args.paper)
    except (FileNotFoundError, FileExistsError) as err:
        print(f"same_cpu: {err}", file=sys.stderr)
        return 2
    for arm, src in swapped.items():
        print(f"readings-same-cpu: {arm} from {src}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
