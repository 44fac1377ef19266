"""Numbers in hand-written prose, checked against the committed files they quote.

Generated blocks (``erci.analysis.snippets``) hold the tables; the prose around them still
quotes numbers by hand. This module finds those quotes and says which of them no
committed file gives, so a test fails when a paragraph drifts from its file:

- every P(A > B) with its interval, ``0.28 [0.00, 0.64]``, in a section of
  docs/results-paper.md that names an environment ("**Verdict on Highway ...**") must be a
  row of that environment in the paper verdict (``verdict/verdict.csv``, its own scope);
  one in "**All four environments together**" a row of the pooled scope;
- a claim's bullet (``- **TD3-ERCI vs TD3: ...** P = ... AS −12.4 % [−22.4, +0.4]
  (paper +4.2 %)``) must give that claim's AS change and the paper's gain as the verdict
  file has them, and the AS interval as that environment's Table 2 or 3 does;
- every P(A > B) interval anywhere else in the docs must be a row of some committed
  file (``poi``, ``poi_lo``, ``poi_hi`` columns), to two decimals.

    python -m erci.analysis.prose docs/*.md README.md     # prints what no file gives
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import pandas as pd

from erci.analysis.snippets import MARK, PAPER_VERDICT, REFERENCE

ENV_WORDS = {"Reacher": "reacher", "Highway": "highway", "Humanoid": "humanoid", "Intersection": "intersection",
             "Racetrack": "racetrack"}
TRIPLE = re.compile(r"(\d\.\d\d)\s+\[(\d\.\d\d),\s+(\d\.\d\d)\]")
SIGNED = r"([+−-]?\d+\.\d)"
AS_CHANGE = re.compile(rf"AS\s+{SIGNED}\s*%(?:\s+\[{SIGNED},\s+{SIGNED}\])?")
PAPER = re.compile(rf"\(paper\s+{SIGNED}\s*%\)")
CLAIM = re.compile(r"^- \*\*((?:DDPG|TD3)-(?:ERCI|PERCI) vs (?:DDPG|TD3)(?:-PER)?)\b")
PLACEBO = re.compile(r"^- \*\*ERCI vs its placebo")


def _num(text: str) -> float:
    return float(text.replace("−", "-"))


def _fmt(v: float, digits: int) -> str:
    return f"{v:.{digits}f}"


def _triple(p: float, lo: float, hi: float) -> tuple[str, str, str]:
    return _fmt(p, 2), _fmt(lo, 2), _fmt(hi, 2)


def without_generated(text: str) -> str:
    """The text with its generated blocks blanked out (they are checked by snippets)."""
    return MARK.sub(lambda m: "\n" * m.group(0).count("\n"), text)


def committed_triples(reference: Path) -> set[tuple[str, str, str]]:
    """Every (P, lo, hi) of every committed CSV that has poi columns, to two decimals."""
    out: set[tuple[str, str, str]] = set()
    for path in sorted(reference.rglob("*.csv")):
        head = path.open().readline()
        if "poi" not in head:
            continue
        df = pd.read_csv(path)
        for col in [c for c in df.columns if c == "poi" or c.endswith("_poi")]:
            lo, hi = f"{col}_lo", f"{col}_hi"
            if lo in df and hi in df:
                ok = df[[col, lo, hi]].dropna()
                out |= {_triple(*row) for row in ok.itertuples(index=False)}
    return out


def _sections(text: str) -> list[tuple[str | None, list[str]]]:
    """(scope, lines) per paragraph group: a scope opens at a bold lead paragraph naming an
    environment ("**Verdict on X") or all four, and lasts until the next bold lead or heading."""
    out: list[tuple[str | None, list[str]]] = [(None, [])]
    for line in text.splitlines():
        if line.startswith("#") or (line.startswith("**") and not line.startswith("- ")):
            scope = None
            if line.startswith("**Verdict on "):
                word = line[len("**Verdict on "):].split()[0].strip(":*(")
                scope = ENV_WORDS.get(word)
            elif line.startswith("**All four environments together"):
                scope = "all"
            out.append((scope, []))
        out[-1][1].append(line)
    return out


def _bullets(lines: list[str]) -> list[str]:
    """The section's bullets, each with its continuation lines joined."""
    out: list[str] = []
    for line in lines:
        if line.startswith("- "):
            out.append(line)
        elif out and line.startswith("  ") and line.strip():
            out[-1] += " " + line.strip()
        elif not line.strip():
            out.append("")
    return [b for b in out if b]


def _table_interval(reference: Path, env: str, model: str) -> tuple[str, str] | None:
    for name in ("table2.csv", "table3.csv"):
        path = reference / "tables" / "paper" / env / name
        if path.exists():
            t = pd.read_csv(path)
            row = t[t["model"] == model]
            if len(row):
                return _fmt(float(row["AS_lo"].iloc[0]), 1), _fmt(float(row["AS_hi"].iloc[0]), 1)
    return None


def paper_mismatches(path: Path, reference: Path = REFERENCE) -> list[str]:
    """What docs/results-paper.md's verdict sections quote that the verdict and tables do not give."""
    verdict = pd.read_csv(reference / PAPER_VERDICT.relative_to(REFERENCE))
    verdict = verdict[verdict["metric"] == "AS"]
    out: list[str] = []
    for scope, lines in _sections(without_generated(path.read_text())):
        if scope is None:
            continue
        rows = verdict[verdict["scope"] == scope]
        allowed = {_triple(*r) for r in rows[["poi", "poi_lo", "poi_hi"]].itertuples(index=False)}
        for m in TRIPLE.finditer("\n".join(lines)):
            if m.groups() not in allowed:
                out.append(f"{path.name} [{scope}]: P {m.group(0)!r} is no {scope} row of the verdict")
        for bullet in _bullets(lines):
            claim = CLAIM.match(bullet)
            if claim is not None and scope != "all":
                row = rows[rows["claim"] == claim.group(1)]
                if not len(row):
                    out.append(f"{path.name} [{scope}]: no verdict row for {claim.group(1)!r}")
                    continue
                r = row.iloc[0]
                change = AS_CHANGE.search(bullet)
                if change is not None:
                    if _num(change.group(1)) != round(float(r["change_pct"]), 1):
                        out.append(f"{path.name} [{scope}] {claim.group(1)}: AS {change.group(1)} % but the "
                                   f"verdict gives {r['change_pct']:+.1f} %")
                    want = _table_interval(reference, scope, str(r["A"]).upper().replace("-UNIFORM", ""))
                    got = change.group(2), change.group(3)
                    if got[0] is not None and want is not None and (
                            _num(got[0]), _num(got[1])) != (float(want[0]), float(want[1])):
                        out.append(f"{path.name} [{scope}] {claim.group(1)}: AS interval [{got[0]}, {got[1]}] "
                                   f"but its Table 2/3 gives [{want[0]}, {want[1]}]")
                paper = PAPER.search(bullet)
                if paper is not None and _num(paper.group(1)) != round(float(r["paper_gain_pct"]), 1):
                    out.append(f"{path.name} [{scope}] {claim.group(1)}: paper {paper.group(1)} % but the "
                               f"verdict gives {r['paper_gain_pct']:+.1f} %")
    return out


def doc_mismatches(path: Path, triples: set[tuple[str, str, str]]) -> list[str]:
    """The P(A > B) intervals of ``path`` (outside generated blocks) that no committed file gives."""
    text = without_generated(path.read_text())
    return [f"{path.name}: P {m.group(0)!r} is in no committed file" for m in TRIPLE.finditer(text)
            if m.groups() not in triples]


def mismatches(paths: list[Path], reference: Path = REFERENCE) -> list[str]:
    """Every quote of ``paths`` that no committed file gives (both checks above)."""
    triples = committed_triples(reference)
    out: list[str] = []
    for path in paths:
        out += doc_mismatches(path, triples)
        if path.name == "results-paper.md":
            out += paper_mismatches(path, reference)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m erci.analysis.prose", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("paths", nargs="+", type=Path)
    ap.add_argument("--reference", type=Path, default=REFERENCE)
    args = ap.parse_args(argv)
    found = mismatches(args.paths, args.reference)
    for line in found:
        print(line)
    print(f"{len(found)} quoted number(s) no committed file gives" if found else "every quoted number has its file")
    return int(bool(found))


if __name__ == "__main__":
    sys.exit(main())
