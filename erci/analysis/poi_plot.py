"""The verdict figure: P(A > B) with its 95 % interval per claim and environment, each
row's label (reproduced / contradicted / the paper's gain excluded / undecided with its
power) beside it, so a reader sees at once which rows could have seen the paper's gain."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from erci.analysis.power import LABELS

LABEL_COLORS = {LABELS[0]: "#009E73", LABELS[1]: "#D55E00", LABELS[2]: "#0072B2", LABELS[3]: "#999999"}


def _kind(label: str) -> str:
    return next((k for k in LABELS if label.startswith(k)), LABELS[3])


def plot_poi(verdict: pd.DataFrame, out: Path, title: str = "") -> Path:
    """verdict_poi.png: one panel per claim, one row per scope (environments, then 'all')."""
    claims = list(dict.fromkeys(verdict["claim"]))
    scopes = list(dict.fromkeys(s for s in verdict["scope"] if s != "all"))
    if "all" in set(verdict["scope"]):
        scopes.append("all")
    fig, axes = plt.subplots(len(claims), 1, figsize=(9.0, 0.55 * len(scopes) * len(claims) + 1.2),
                             sharex=True, squeeze=False)
    for ax, claim in zip(axes[:, 0], claims, strict=True):
        rows = verdict[verdict["claim"] == claim].set_index("scope")
        for y, scope in enumerate(reversed(scopes)):
            if scope not in rows.index:
                continue
            r = rows.loc[scope]
            label = str(r.get("label", r["outcome"]))
            color = LABEL_COLORS[_kind(label)]
            ax.errorbar(r["poi"], y, xerr=[[r["poi"] - r["poi_lo"]], [r["poi_hi"] - r["poi"]]], fmt="o",
                        color=color, capsize=3, ms=5 if scope != "all" else 7)
            ax.text(1.03, y, label, va="center", fontsize=7.5, color=color, transform=ax.get_yaxis_transform())
        ax.axvline(0.5, color="black", lw=0.8, ls=":")
        ax.set_yticks(range(len(scopes)), list(reversed(scopes)), fontsize=8)
        ax.set_xlim(-0.02, 1.02)
        ax.set_ylim(-0.6, len(scopes) - 0.4)
        ax.set_title(claim, fontsize=9, loc="left")
    axes[-1, 0].set_xlabel("P(A > B), 95 % stratified-bootstrap CI over seeds (0.5: no difference)")
    n = verdict[["seeds_A", "seeds_B"]].min().min() if not verdict.empty else 0
    fig.suptitle(title or f"Verdict per claim and environment (at least {int(n)} seeds per arm); "
                 "label: what the row could see", fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.78, 0.97))
    out.mkdir(parents=True, exist_ok=True)
    path = out / "verdict_poi.png"
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def has_power(verdict: pd.DataFrame) -> bool:
    """Whether the verdict carries erci.analysis.power's columns."""
    return "label" in verdict.columns and bool(np.all(verdict["label"].notna()))
