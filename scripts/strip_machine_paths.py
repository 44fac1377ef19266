"""Take the machine paths out of committed runs' config.yaml (issue 27).

Runs trained before 794b23e recorded the directory they trained in (``run_dir``, absolute)
and the code tree's root (``provenance.code.root``). Neither is part of a run's semantic
config or of its results, and both name a machine. This rewrites ``run_dir`` as the run's
path relative to its results root (``<profile>/<env>/<algo>-<buffer>/seed_<n>``, what runs
record since 794b23e) and drops ``code.root``; every other byte of the file stays. A
``run_dir`` whose tail is not the file's own cell is refused, naming the file.

    python scripts/strip_machine_paths.py results/reference          # rewrite
    python scripts/strip_machine_paths.py results/reference --check  # list, change nothing
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from erci.run.layout import CONFIG


def stripped(path: Path) -> str | None:
    """The file's text without machine paths; None when it holds none."""
    text = path.read_text()
    cell = path.parent.parts[-4:]
    out, changed, in_code = [], False, False
    for line in text.splitlines(keepends=True):
        if line.startswith("run_dir: /"):
            recorded = Path(line.split(":", 1)[1].strip())
            if recorded.parts[-4:] != cell:
                raise SystemExit(f"error: {path}: run_dir {recorded} is not this file's cell {'/'.join(cell)}")
            out.append(f"run_dir: {'/'.join(cell)}\n")
            changed = True
            continue
        if line.rstrip() == "  code:":
            in_code = True
        elif in_code and not line.startswith("    "):
            in_code = False
        if in_code and line.startswith("    root: "):
            changed = True
            continue
        out.append(line)
    return "".join(out) if changed else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root", type=Path, help="a results root, e.g. results/reference")
    ap.add_argument("--check", action="store_true", help="only list the files that hold machine paths")
    args = ap.parse_args(argv)
    if not args.root.is_dir():
        raise SystemExit(f"error: {args.root}: no such directory")
    files = [p for p in sorted(args.root.rglob(CONFIG)) if ".hydra" not in p.parts and len(p.parent.parts) >= 4]
    todo = [(p, t) for p in files if (t := stripped(p)) is not None]
    for p, t in todo:
        if args.check:
            print(p)
        else:
            p.write_text(t)
    print(f"{len(todo)} of {len(files)} config files {'hold' if args.check else 'had'} machine paths",
          file=sys.stderr)
    return 1 if args.check and todo else 0


if __name__ == "__main__":
    raise SystemExit(main())
