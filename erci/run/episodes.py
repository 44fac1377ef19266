"""The per-episode results file of a run: appended and flushed after every episode."""

from __future__ import annotations

import csv
import os
from collections import deque
from itertools import chain
from pathlib import Path

from erci.run.layout import EPISODES
from erci.run.memo import read_once

BASE_COLUMNS = ["episode", "env_steps", "return", "length", "wall_time", "critic_loss", "actor_loss"]


# Columns every row must fill; the losses stay empty before learning starts.
REQUIRED = ("episode", "env_steps", "return", "length")


def read_rows(path: Path) -> tuple[list[str], list[list[str]]]:
    """The header and rows of an episodes.csv as written, unchecked (see :func:`damaged_row`)."""
    if not path.exists() or path.stat().st_size == 0:
        return [], []
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return (rows[0], rows[1:]) if rows else ([], [])


def damaged_row(header: list[str], rows: list[list[str]]) -> tuple[int, str] | None:
    """(index, what is wrong) of the first row that is not a whole row of this file: a
    field count other than the header's (a row cut short, or two run together), an
    episode number out of sequence, a required column empty, or a field that is not a
    number. None when every row is whole."""
    index = {c: i for i, c in enumerate(header)}
    if "episode" not in index:
        return -1, "the header has no 'episode' column"
    required = [c for c in REQUIRED if c in index]
    # Reading hundreds of runs spent most of its time in the row-by-row check below: a whole
    # file (the usual case) is recognised in a few passes over all rows at once, and only a
    # damaged one is walked row by row, to name its first damaged row.
    if _whole(header, rows, index["episode"], [index[c] for c in required]):
        return None
    for n, row in enumerate(rows):
        if len(row) != len(header):
            return n, f"{len(row)} fields where the header has {len(header)} (a row cut short or run together)"
        if row[index["episode"]] != str(n):
            return n, f"episode {row[index['episode']]!r} where episode {n} belongs"
        for c in required:
            if not row[index[c]]:
                return n, f"column {c!r} is empty"
        for c, v in zip(header, row, strict=True):
            if v:
                try:
                    float(v)
                except ValueError:
                    return n, f"column {c!r} holds {v!r}, not a number"
    return None


def _whole(header: list[str], rows: list[list[str]], episode: int, required: list[int]) -> bool:
    """Whether every row has the header's field count, its episode number in sequence, its
    required columns filled and only numbers (to float()) in its other fields: exactly when
    :func:`damaged_row` finds nothing."""
    if any(len(row) != len(header) for row in rows):
        return False
    if [row[episode] for row in rows] != [str(n) for n in range(len(rows))]:
        return False
    if not all(row[i] for i in required for row in rows):
        return False
    try:
        deque(map(float, filter(None, chain.from_iterable(rows))), maxlen=0)
    except ValueError:
        return False
    return True


def check_rows(path: Path, header: list[str], rows: list[list[str]]) -> None:
    """Raise ValueError naming ``path`` and the line of the first damaged row."""
    bad = damaged_row(header, rows)
    if bad is not None:
        n, why = bad
        where = "its header" if n < 0 else f"line {n + 2} (episode {n})"
        raise ValueError(f"{path}: {where} is damaged: {why}")


def read_episodes(run_dir: Path):  # -> pandas.DataFrame (pandas is imported only here)
    """A run's episodes.csv as a DataFrame, every row checked whole (:func:`check_rows`): the
    one reader of the file for analysis, explain and the study tools. A damaged row is a
    ValueError naming the file and line, never a row of NaNs. Read once per
    :func:`erci.run.memo.memoised_reads` block."""
    path = Path(run_dir) / EPISODES
    return read_once("episodes", path, _read_episodes, lambda df: df.copy())


def _read_episodes(path: Path):
    import pandas as pd

    try:
        header, rows = read_rows(path)
        df = pd.read_csv(path)
    except Exception as exc:
        raise ValueError(f"{path}: unreadable ({exc})") from exc
    missing = {"episode", "env_steps", "return"} - set(df.columns)
    if missing:
        raise ValueError(f"{path}: missing column(s) {sorted(missing)}")
    check_rows(path, header, rows)
    return df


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
        # The rows the checkpoint covers are kept, so each must be whole; a damaged row after
        # them (a kill mid-write) is dropped with the rest and written again.
        bad = damaged_row(header, rows[:keep_rows]) if header else None
        if bad is not None:
            n, why = bad
            where = "its header" if n < 0 else f"line {n + 2} (episode {n})"
            raise RuntimeError(f"{path}: {where}, covered by the checkpoint, is damaged ({why}): the results file "
                               "was edited or the disk failed; delete the run directory to restart")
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
