"""Numbers in the README and docs are generated from the committed files (erci.analysis.snippets)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest

from erci.analysis import snippets

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", ROOT / "docs" / "results-paper.md", ROOT / "docs" / "causal.md",
        ROOT / "docs" / "results-dose.md"]


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.name)
def test_generated_blocks_equal_the_committed_files(path):
    assert "<!-- generated:" in path.read_text(), f"{path} lost its generated blocks"
    assert snippets.stale(path, ROOT / "results" / "reference") == []


def test_a_number_that_differs_from_its_file_is_caught(tmp_path):
    ref = tmp_path / "reference"
    for f in (snippets.PAPER_VERDICT, snippets.DOSE_SUMMARY):  # the files the README's blocks read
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
