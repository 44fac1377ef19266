"""Numbers in the README and docs are generated from the committed files (erci.analysis.snippets)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pandas as pd
import pytest

from erci.analysis import snippets

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", ROOT / "docs" / "results-paper.md", ROOT / "docs" / "causal.md",
        ROOT / "docs" / "results-dose.md", ROOT / "docs" / "results-readings.md"]


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.name)
def test_generated_blocks_equal_the_committed_files(path):
    assert "<!-- generated:" in path.read_text(), f"{path} lost its generated blocks"
    assert snippets.stale(path, ROOT / "results" / "reference") == []


def test_a_number_that_differs_from_its_file_is_caught(tmp_path):
    ref = tmp_path / "reference"
    for f in (snippets.PAPER_VERDICT, snippets.DOSE_SUMMARY, snippets.SEED_PROGRESS):  # what the README reads
        (ref / f.relative_to(snippets.REFERENCE)).parent.mkdir(parents=True)
        shutil.copy(ROOT / f, ref / f.relative_to(snippets.REFERENCE))
    verdict = ref / snippets.PAPER_VERDICT.relative_to(snippets.REFERENCE)
    readme = ROOT / "README.md"
    assert snippets.stale(readme, ref) == []
    v = pd.read_csv(verdict)
    v.loc[(v["claim"] == "TD3-ERCI vs TD3") & (v["scope"] == "highway"), "poi_hi"] = 0.68
    v.to_csv(verdict, index=False)
    assert snippets.stale(readme, ref) == ["verdict_table"]
    copy = tmp_path / "README.md"
    copy.write_text(readme.read_text())
    assert snippets.main([str(copy), "--check", "--reference", str(ref)]) == 1
    assert snippets.main([str(copy), "--write", "--reference", str(ref)]) == 0
    assert "0.28 [0.00, 0.68]" in copy.read_text() and snippets.stale(copy, ref) == []


def test_an_unknown_block_is_refused(tmp_path):
    p = tmp_path / "x.md"
    p.write_text("<!-- generated:nope -->\nold\n<!-- /generated:nope -->\n")
    with pytest.raises(ValueError, match="unknown generated block 'nope'"):
        snippets.stale(p)


def test_every_number_quoted_by_hand_has_its_committed_file():
    """The prose around the generated blocks (erci.analysis.prose): every P(A > B) interval
    of the README and docs is a row of a committed file, and the verdict sections of
    docs/results-paper.md quote their environment's rows, AS changes and paper gains."""
    from erci.analysis import prose

    paths = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    assert prose.mismatches(paths, ROOT / "results" / "reference") == []


def test_a_retyped_number_that_differs_from_its_file_is_caught(tmp_path):
    from erci.analysis import prose

    ref = ROOT / "results" / "reference"
    text = (ROOT / "docs" / "results-paper.md").read_text()
    for old, new, why in [
        ("P = 0.28 [0.00, 0.64]", "P = 0.28 [0.00, 0.68]", "no highway row"),  # the README cell
        ("−12.4 % [−22.6, −0.2] (paper +4.2 %)", "−12.4 % [−22.6, +0.5] (paper +4.2 %)", "its Table 2/3 gives"),
        ("−12.4 % [−22.6, −0.2] (paper +4.2 %)", "−12.4 % [−22.6, −0.2] (paper +4.3 %)", "paper +4.3 %"),
        ("+1.6 % [−2.5, +5.8] (paper +10.0 %)", "+1.7 % [−2.5, +5.8] (paper +10.0 %)",
         "AS +1.7 % but the verdict gives +1.6 %"),
    ]:
        assert old in text
        doc = tmp_path / "results-paper.md"
        doc.write_text(text.replace(old, new, 1))
        found = prose.mismatches([doc], ref)
        assert len(found) == 1 and why in found[0], (new, found)
    other = tmp_path / "notes.md"
    other.write_text("P(ERCI > uniform) = 0.41 [0.17, 0.64] on three environments.\n")
    assert prose.mismatches([other], ref) == ["notes.md: P '0.41 [0.17, 0.64]' is in no committed file"]


TIME = re.compile(r"\b\d+(?:\.\d+)?(?:[–-]\d+(?:\.\d+)?)?\s?(?:s|min|minutes|h|hours)\b")


def test_each_make_targets_time_is_quoted_in_one_place():
    """The time of a make target has one source: the README's command table (and
    docs/benchmarks.md for `make bench`). The Makefiles quote none, and a doc line that
    names a target of that table with a time quotes the table's."""
    for mk in (ROOT / "Makefile", *(ROOT / "mk").glob("*.mk")):
        quoted = [line for line in mk.read_text().splitlines() if line.lstrip().startswith("#") and TIME.search(line)]
        assert quoted == [], mk.name
    table = {}
    for line in (ROOT / "README.md").read_text().splitlines():
        m = re.match(r"\| `make ([a-z0-9-]+)[^`]*` \|.*\| ([^|]+) \|$", line)
        if m:
            table[m.group(1)] = m.group(2).strip()
    assert {"install", "demo", "test", "test-slurm", "reproduce-table1"} <= set(table)
    for doc in (ROOT / "docs").glob("*.md"):
        for line in doc.read_text().splitlines():
            for target, when in table.items():
                if re.search(rf"`make {re.escape(target)}`", line) and TIME.search(line):
                    assert all(t in when for t in TIME.findall(line)), (doc.name, line)


def test_the_readme_stays_within_its_16_kib():
    """The front door stays short: details go to docs/ (DESIGN §1)."""
    assert len((ROOT / "README.md").read_bytes()) <= 16 * 1024
