"""Stop requests: how a run reacts to SIGTERM, SIGUSR1 and SIGINT, locally and under SLURM.

A signal never interrupts the run where it happens to be: it is recorded, and the training
loop checkpoints at the end of the current episode (or stops before the first one if the
signal came during setup), then raises ``Preempted``. What follows depends on where the
process runs (:func:`stop`):

* locally, the process exits with ``128 + signum`` and the same command resumes the run;
* in a SLURM job of ``hydra/launcher=slurm`` that received SIGUSR1 (SLURM's time-limit
  warning, or ``scancel --signal=USR1``), submitit's own handler takes over: it calls the
  launcher's ``checkpoint()`` (which resubmits the same cell), writes the job pickle and
  runs ``scontrol requeue``; the requeued job resumes the run from its checkpoint. A
  time-out counts against ``max_num_timeout`` (past it submitit ends the job with
  ``UncompletedJobError``); a pre-emption does not, as in submitit.

:func:`install` puts the handlers in place for the rest of the process; the SLURM launcher
calls it first thing in the job (before Hydra composes the cell's config) and the CLI
first thing in its task function, so a signal is honoured from the first line of a job.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import sys
from collections.abc import Callable, Iterator
from types import FrameType
from typing import Any, NoReturn

log = logging.getLogger("erci.run.preemption")

SIGNALS = (signal.SIGTERM, signal.SIGUSR1, signal.SIGINT)
# The signal SLURM is asked to send before the time limit (hydra/launcher=slurm), and the one
# submitit's job-side handler listens to (exported to the job as SUBMITIT_PREEMPT_SIGNAL).
REQUEUE_SIGNAL = signal.SIGUSR1
SUBMITIT_SIGNAL_ENV = "SUBMITIT_PREEMPT_SIGNAL"


class StopRequest:
    """The stop signals received so far; the first SIGINT is a request like the others, a
    second one interrupts at once (the last periodic checkpoint still holds)."""

    def __init__(self) -> None:
        self.received: list[int] = []
        self._previous: dict[int, Any] = {}
        # submitit's SignalHandler.checkpoint_and_try_requeue, when this is a submitit SLURM job
        self.requeue: Callable[[int, FrameType | None], Any] | None = None

    @property
    def signum(self) -> int | None:
        """The first signal received, or None."""
        return self.received[0] if self.received else None

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.received and signum == signal.SIGINT:
            raise KeyboardInterrupt
        self.received.append(signum)
        log.warning("received %s: will checkpoint at the end of this episode", signal.Signals(signum).name)

    def _install(self) -> bool:
        """Take over the stop signals; False where that is impossible (not the main thread)."""
        try:
            previous = {s: signal.getsignal(s) for s in SIGNALS}
            for s in SIGNALS:
                signal.signal(s, self._handle)
        except ValueError:  # outside the main thread (some launchers): run without handlers
            return False
        self._previous = previous
        self.requeue = _submitit_requeue_handler(previous[REQUEUE_SIGNAL])
        return True

    def _uninstall(self) -> None:
        for s, h in self._previous.items():
            signal.signal(s, h)
        self._previous = {}


_process_request: StopRequest | None = None


def _submitit_requeue_handler(handler: Any) -> Callable[[int, FrameType | None], Any] | None:
    """submitit's requeueing handler if ``handler`` is it and this is a SLURM job, else None."""
    owner = getattr(handler, "__self__", None)
    if owner is None or os.environ.get("SUBMITIT_EXECUTOR") != "slurm":
        return None
    module = sys.modules.get("submitit.core.job_environment")
    if module is None or not isinstance(owner, module.SignalHandler):
        return None
    if getattr(handler, "__func__", None) is not module.SignalHandler.checkpoint_and_try_requeue:
        return None
    return handler


def install() -> StopRequest | None:
    """Record stop signals for the rest of this process (idempotent). Returns the request,
    or None outside the main thread, where Python cannot set signal handlers.

    Signals that :data:`BLOCKING_EXEC` held back since the job's first instruction are
    delivered here, to the new handlers."""
    global _process_request
    if _process_request is None:
        request = StopRequest()
        if not request._install():
            return None
        _process_request = request
        signal.pthread_sigmask(signal.SIG_UNBLOCK, SIGNALS)
    return _process_request


# Run by srun in front of the job's Python (hydra/launcher=slurm): block the stop signals,
# then exec the real command. A blocked signal stays pending across exec, so one that SLURM
# sends while the interpreter starts, imports and unpickles the job is not fatal: it is
# delivered when install() unblocks it. Only builtin modules: it must start in milliseconds.
BLOCKING_EXEC = ("import os, signal, sys; "
                 "signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGUSR1, signal.SIGINT}); "
                 "os.execvp(sys.argv[1], sys.argv[1:])")


@contextlib.contextmanager
def stop_requests() -> Iterator[StopRequest]:
    """The process's stop request if :func:`install` ran, else one that records signals
    for the duration of the block only (library use: ``train()`` called from Python)."""
    if _process_request is not None:
        yield _process_request
        return
    request = StopRequest()
    installed = request._install()
    try:
        yield request
    finally:
        if installed:
            request._uninstall()


def stop(signum: int, message: str) -> NoReturn:
    """End a process whose run stopped on a signal after saving its progress.

    In a submitit SLURM job that received SIGUSR1 this hands over to submitit's handler
    (requeue, then ``sys.exit``; ``UncompletedJobError`` past ``max_num_timeout``).
    Otherwise -- locally, or on SIGTERM/SIGINT alone, which under SLURM mean a cancel or a
    kill -- it exits with ``128 + signum``."""
    request = _process_request
    if request is not None and request.requeue is not None and REQUEUE_SIGNAL in request.received:
        print(f"{message}; asking submitit to requeue this job", file=sys.stderr, flush=True)
        request.requeue(REQUEUE_SIGNAL, None)
        raise SystemExit(-1)  # submitit's handler exits itself; never reached
    print(f"{message}; run the same command again to resume", file=sys.stderr, flush=True)
    raise SystemExit(128 + signum)
