"""One training process per run directory: an exclusive ``flock`` on ``<run_dir>/.lock``.

The kernel drops an flock when its process dies, however it dies, so a SIGKILLed or
pre-empted run never leaves a stale lock behind and its resume can start at once. The lock
file stays in the run directory (deleting it would let a process that already opened it
lock a file nobody else sees); it holds the pid and host of the last process that locked it.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

from erci.run.layout import LOCK


class RunLocked(RuntimeError):
    """Another process is training this run directory; the message names it."""

    sweep_outcome = "locked"  # how a sweep's summary names a cell that raised it (erci.sweep.progress)


@contextlib.contextmanager
def run_lock(run_dir: Path) -> Iterator[Path]:
    """Hold the run directory's lock for the duration of the block, or raise :class:`RunLocked`
    at once (no waiting) naming the process that holds it."""
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / LOCK
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)  # non-inheritable (PEP 446)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RunLocked(f"{run_dir} is being trained by another process ({_holder(fd)}); "
                            "wait for it to finish or stop it, then run this command again") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()} {socket.gethostname()}\n".encode())
        yield path
    finally:
        os.close(fd)  # releases the lock


def _holder(fd: int) -> str:
    """Who holds the lock, from what it wrote (retried briefly: it writes just after locking)."""
    for _ in range(20):
        text = os.pread(fd, 256, 0).decode(errors="replace").split()
        if text:
            pid, host = text[0], text[1] if len(text) > 1 else "?"
            return f"pid {pid} on {host}"
        time.sleep(0.05)
    return "pid unknown"
