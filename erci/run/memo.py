"""Run files read once per analysis: an analysis that meets the same run in two of its
passes (the readings read each run for its scores and again for its causal diagnostics,
and every run's config.yaml for its config and again for its CPU) parses it once.

Memoising is off unless an analysis asks for it (``with memoised_reads():``), so a
long-lived process, a training run or a library user never holds every file it has read;
within the block a file is parsed again when its size or modification time changed, and
each caller gets its own copy, so no caller's edit reaches another.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import ParamSpec, TypeVar

T = TypeVar("T")
P = ParamSpec("P")

_memo: dict[tuple, object] | None = None


@contextmanager
def memoised_reads() -> Iterator[None]:
    """Memoise :func:`read_once`'s reads until the block ends (nested blocks share the
    outermost one's memo)."""
    global _memo
    outer = _memo
    _memo = {} if outer is None else outer
    try:
        yield
    finally:
        _memo = outer


def memoising(fn: Callable[P, T]) -> Callable[P, T]:
    """``fn`` run inside :func:`memoised_reads` (an analysis's entry point)."""
    @functools.wraps(fn)
    def wrapped(*args: P.args, **kwargs: P.kwargs) -> T:
        with memoised_reads():
            return fn(*args, **kwargs)
    return wrapped


def read_once(kind: str, path: Path, read: Callable[[Path], T], copy: Callable[[T], T]) -> T:
    """``read(path)``; inside :func:`memoised_reads`, a copy of the first read of the file
    as it now is (a read that raised is not kept, so it raises again)."""
    if _memo is None:
        return read(path)
    try:
        st = Path(path).stat()
    except OSError:
        return read(path)
    key = (kind, str(Path(path).resolve()), st.st_mtime_ns, st.st_size, st.st_ino)
    if key not in _memo:
        _memo[key] = read(path)
    return copy(_memo[key])  # type: ignore[arg-type]
