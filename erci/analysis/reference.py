"""Write a user's own runs into the committed reference results, explicitly: nothing
else writes under results/reference/.

Two modes:

- replace (``make update-reference``): the profile's committed runs, tables and figures
  are replaced by the given ones. Every run must be finished: a reference with
  half-trained cells would compare as if they differed.
- add (``--add``, ``make add-reference``): the *finished* runs are added to the profile's
  committed runs, the unfinished ones are listed and left out, and nothing else changes
  unless ``--tables`` / ``--figures`` are given (then those replace the profile's).
  This is how a long sweep's cells are committed as they complete. A cell that is already
  committed with different files is refused (replace mode, or delete it first); one
  committed with the same files is left as it is.

Copied per run: the files the reference keeps (episodes.csv, config.yaml, summary.json,
causal_records.jsonl); never checkpoints, models, logs, locks or Hydra's files.

    python -m erci.analysis.reference --runs results/raw/quick --tables results/tables/quick \\
        --figures results/figures/quick --reference results/reference --profile quick
    python -m erci.analysis.reference --add --runs results/raw/paper --profile paper
"""

from __future__ import annotations

import argparse
import contextlib
import filecmp
import os
import shutil
import sys
from pathlib import Path

from erci.run.layout import REFERENCE_FILES, SUMMARY, find_runs, is_finished
from erci.run.lock import LOCK, RunLocked, run_lock


class ReferenceError(RuntimeError):
    """The runs cannot become the reference; the message says which and why."""


def update(runs: Path, reference: Path, profile: str, tables: Path | None = None,
           figures: Path | None = None) -> dict[str, int]:
    """Replace ``reference/{raw,tables,figures}/<profile>`` with the given runs, tables and
    figures; return how many runs and files were copied."""
    cells = find_runs(runs)
    if not cells:
        raise ReferenceError(f"no runs under {runs} (no episodes.csv found)")
    unfinished = [str(c.relative_to(runs)) for c in cells if not is_finished(c)]
    if unfinished:
        raise ReferenceError(f"{len(unfinished)} run(s) under {runs} are not finished (no {SUMMARY}): "
                             + ", ".join(unfinished[:5]) + (" ..." if len(unfinished) > 5 else ""))
    _check_outputs(tables, figures)
    raw = reference / "raw" / profile
    shutil.rmtree(raw, ignore_errors=True)
    n_files = 0
    for cell in cells:
        dst = raw / cell.relative_to(runs)
        dst.mkdir(parents=True, exist_ok=True)
        n_files += _copy_run_files(cell, dst)
    n_files += _replace_outputs(reference, profile, tables, figures)
    return {"runs": len(cells), "files": n_files}


def _copy_run_files(cell: Path, dst: Path) -> int:
    """Copy the reference files a run has (REFERENCE_FILES) into the existing folder ``dst``;
    return how many."""
    names = [n for n in REFERENCE_FILES if (cell / n).exists()]
    for name in names:
        shutil.copyfile(cell / name, dst / name)
    return len(names)


def _check_outputs(tables: Path | None, figures: Path | None) -> None:
    for src, what in ((tables, "tables"), (figures, "figures")):
        if src is not None and not src.is_dir():
            raise ReferenceError(f"{what} directory {src} does not exist (build it with make {what})")


def _replace_outputs(reference: Path, profile: str, tables: Path | None, figures: Path | None) -> int:
    """Replace ``reference/{tables,figures}/<profile>`` by the given folders' files; return
    how many files were copied."""
    n_files = 0
    for src, what in ((tables, "tables"), (figures, "figures")):
        if src is None:
            continue
        dst = reference / what / profile
        shutil.rmtree(dst, ignore_errors=True)
        dst.mkdir(parents=True)
        for f in sorted(src.rglob("*")):  # subfolders too (make verdict writes tables/<profile>/verdict/)
            if f.is_file():
                target = dst / f.relative_to(src)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(f, target)
                n_files += 1
    return n_files


def add(runs: Path, reference: Path, profile: str, tables: Path | None = None,
        figures: Path | None = None) -> dict[str, list[str]]:
    """Copy the finished runs under ``runs`` into ``reference/raw/<profile>`` beside the
    cells already there; return the cells ``added``, those ``same`` as committed and
    those ``unfinished`` (left out; a run whose directory is locked by a training process
    counts as unfinished). Refuses, before copying anything, a finished cell that is
    committed with different files. Each cell is copied whole or not at all (into a
    ``.partial`` folder renamed into place), under the run's lock, so a sweep that
    retrains it meanwhile cannot mix two runs' files. ``tables`` / ``figures``, when given
    (built from the reference's runs after adding), replace the profile's committed ones."""
    _check_outputs(tables, figures)
    cells = find_runs(runs)
    if not cells:
        raise ReferenceError(f"no runs under {runs} (no episodes.csv found)")
    if runs.resolve() in {c.resolve() for c in cells}:
        raise ReferenceError(f"{runs} is a run directory; --runs takes a profile's run root, e.g. results/raw/paper")
    raw = reference / "raw" / profile
    out: dict[str, list[str]] = {"added": [], "same": [], "unfinished": []}
    todo: list[tuple[Path, Path]] = []
    conflicts: list[str] = []
    for cell in cells:
        rel = cell.relative_to(runs)
        if not is_finished(cell):
            out["unfinished"].append(str(rel))
            continue
        dst = raw / rel
        names = [n for n in REFERENCE_FILES if (cell / n).exists()]
        if not dst.exists():
            todo.append((cell, dst))
        elif dst.is_dir() and [n for n in REFERENCE_FILES if (dst / n).exists()] == names and all(
                filecmp.cmp(cell / n, dst / n, shallow=False) for n in names):
            out["same"].append(str(rel))
        else:
            conflicts.append(str(rel))
    if conflicts:
        raise ReferenceError(f"{len(conflicts)} finished run(s) are committed under {raw} with other files: "
                             + ", ".join(conflicts[:5]) + (" ..." if len(conflicts) > 5 else "")
                             + "; delete those cells from the reference first, or use replace mode")
    for cell, dst in todo:
        rel = str(cell.relative_to(runs))
        partial = dst.with_name(dst.name + ".partial")
        try:
            # a directory a process has trained holds its .lock; one without (copied by hand,
            # or a reference itself) is left as it is rather than given a lock file
            guard = run_lock(cell) if (cell / LOCK).exists() else contextlib.nullcontext()
            with guard:
                if not is_finished(cell):  # retrained (overwrite=true) since the check
                    out["unfinished"].append(rel)
                    continue
                shutil.rmtree(partial, ignore_errors=True)
                partial.mkdir(parents=True)
                _copy_run_files(cell, partial)
                os.replace(partial, dst)
        except RunLocked:
            out["unfinished"].append(rel)
            continue
        except OSError as exc:
            shutil.rmtree(partial, ignore_errors=True)
            with contextlib.suppress(OSError):
                os.removedirs(partial.parent)  # the folders made for it, up to the first non-empty one
            done = ", ".join(out["added"]) or "none"
            raise ReferenceError(f"copying {rel} into {dst} failed ({exc}); nothing of it was added; "
                                 f"cells added before it: {done}") from exc
        out["added"].append(rel)
    _replace_outputs(reference, profile, tables, figures)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.reference", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, required=True, help="a profile's run root, e.g. results/raw/quick")
    ap.add_argument("--reference", type=Path, default=Path("results/reference"))
    ap.add_argument("--profile", required=True)
    ap.add_argument("--tables", type=Path, help="the runs' tables (make tables), e.g. results/tables/quick")
    ap.add_argument("--figures", type=Path, help="the runs' figures (make plots), e.g. results/figures/quick")
    ap.add_argument("--add", action="store_true",
                    help="add the finished runs to the committed ones instead of replacing them "
                         "(with --tables/--figures those replace the profile's committed tables/figures)")
    args = ap.parse_args(argv)
    try:
        if args.add:
            res = add(args.runs, args.reference, args.profile, args.tables, args.figures)
        else:
            n = update(args.runs, args.reference, args.profile, args.tables, args.figures)
    except ReferenceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.add:
        print(f"reference {args.reference} ({args.profile}): added {len(res['added'])} finished run(s) from "
              f"{args.runs}, {len(res['same'])} already committed, {len(res['unfinished'])} unfinished left out")
        for rel in res["added"]:
            print(f"  + {rel}")
        for rel in res["unfinished"]:
            print(f"  - {rel} (not finished: left out)")
    else:
        print(f"reference {args.reference} ({args.profile}): {n['runs']} runs, {n['files']} files from {args.runs}; "
              f"review with `git status {args.reference}` / `git diff --stat {args.reference}`, then commit")
    return 0

if __name__ == "__main__":
    raise SystemExit(main())
