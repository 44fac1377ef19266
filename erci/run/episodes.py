"""The per-episode results file of a run: appended and flushed after every episode."""

from __future__ import annotations

import csv
import os
from pathlib import Path

BASE_COLUMNS = ["episode", "env_steps", "return", "length", "wall_time", "critic_loss", "actor_loss"]


def read_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    if not path.exists() or path.stat().st_size == 0:
        return [], []
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return (rows[0], rows[1:]) if rows else ([], [])


class EpisodeLog:
    """``episodes.csv``: one row per finished episode.

    Opening it with ``keep_rows=n`` keeps the first ``n`` episodes and drops any rows
    written after the checkpoint being resumed from (they are regenerated, identically,
    by the resumed run), so a killed run never ends up with lost or duplicated episodes.
    """

    def __init__(self, path: Path, keep_rows: int) -> None:
        self.path = path
        header, rows = read_rows(path)
        if len(rows) < keep_rows:
            raise RuntimeError(f"{path} has {len(rows)} episodes but the checkpoint has {keep_rows}: "
                               "the results file was edited or truncated; delete the run directory to restart")
        self.columns: list[str] | None = header or None
        # Rewritten beside and renamed over it: a kill during the rewrite leaves the old file
        # whole (a truncated one would make the run refuse to resume).
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "w", newline="") as f:
            if header:
                w = csv.writer(f)
                w.writerow(header)
                w.writerows(rows[:keep_rows])
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        self._file = open(path, "a", newline="")  # noqa: SIM115 (kept open for the run)
        self._writer = csv.writer(self._file)

    def append(self, row: dict[str, float | int]) -> None:
        if self.columns is None:
            self.columns = BASE_COLUMNS + sorted(k for k in row if k not in BASE_COLUMNS)
            self._writer.writerow(self.columns)
        self._writer.writerow([_fmt(row.get(c)) for c in self.columns])
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def _fmt(v: float | int | None) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return repr(v)
    return str(v)
