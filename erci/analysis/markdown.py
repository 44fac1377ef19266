"""Markdown tables of the analysis' result files, numbers as the tables print them."""

from __future__ import annotations

import numpy as np
import pandas as pd


def fmt(v: object) -> str:
    """A cell: floats to 3 significant digits (thousands separated), NaN as a dash."""
    if isinstance(v, float):
        return "—" if not np.isfinite(v) else f"{v:.3g}" if abs(v) < 1000 else f"{v:,.0f}"
    return str(v)


def md_table(df: pd.DataFrame) -> str:
    """A GitHub Markdown table of ``df``'s columns and rows."""
    lines = ["| " + " | ".join(map(str, df.columns)) + " |", "|" + "---|" * len(df.columns)]
    for _, r in df.iterrows():
        lines.append("| " + " | ".join(fmt(v) for v in r.tolist()) + " |")
    return "\n".join(lines)
