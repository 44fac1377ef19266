"""Progress of a sweep: cells finished / total, running, failed, and an ETA from the
finished cells' wall times.

A Hydra callback (registered in conf/config.yaml) appends one JSON line per job start and
end to ``<sweep dir>/sweep_progress.jsonl`` (``<results_dir>/.hydra/``) and, at each job's
end, logs the sweep's state read back from that file; it works the same for every
launcher, since the file is the only state the jobs share (joblib workers, submitit or
SLURM jobs on other nodes of a shared filesystem). ``python -m erci.sweep_progress
RESULTS_DIR`` prints the state of a sweep at any time, e.g. while SLURM jobs run.

Several sweeps may share one results_dir (e.g. one per environment, started side by side).
Each sweep's lines carry its id, which the launching process hands to its jobs through the
environment variable ``ERCI_SWEEP_ID`` (inherited by joblib workers, submitit's local
processes and SLURM jobs alike), so one sweep's progress is not mixed with another's. A job
started without it counts in the sweep started last in the file, with a warning.

Each job's end line says how a cell that did not complete ended (``outcome``: ``locked``,
``refused`` or ``failed``) and why, so that the launching process can end the
sweep with one summary naming every such cell (:func:`sweep_report`).
"""

from __future__ import annotations

import argparse
import fcntl
import json
import logging
import os
import socket
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from hydra.types import RunMode
from omegaconf import DictConfig

log = logging.getLogger("erci.sweep")

PROGRESS = "sweep_progress.jsonl"
SWEEP_ID_VAR = "ERCI_SWEEP_ID"


@dataclass
class State:
    """The sweep as its progress file tells it."""

    total: int | None = None
    parallel: int | None = None
    started: dict[str, float] = field(default_factory=dict)
    finished: dict[str, str] = field(default_factory=dict)  # cell -> COMPLETED / FAILED
    # cell -> (outcome, reason) of a cell that did not complete: locked / refused / failed
    outcomes: dict[str, tuple[str, str]] = field(default_factory=dict)
    skipped: set[str] = field(default_factory=set)  # already complete when their job started
    resumed: set[str] = field(default_factory=set)  # resumed from a checkpoint: their seconds are partial
    walls: list[float] = field(default_factory=list)  # seconds of each cell trained from scratch to its end
    t0: float | None = None
    sweep_id: str | None = None

    @property
    def running(self) -> int:
        return sum(1 for c in self.started if c not in self.finished)

    @property
    def failed(self) -> int:
        return sum(1 for s in self.finished.values() if s != "COMPLETED")

    def not_completed(self) -> dict[str, tuple[str, str]]:
        """Each finished cell that did not complete, as (outcome, reason); a job that failed
        without saying why (a line written before outcomes were recorded) is ``failed``."""
        return {c: self.outcomes.get(c, ("failed", "no reason recorded"))
                for c, s in self.finished.items() if s != "COMPLETED"}

    def eta_s(self) -> float | None:
        """Seconds left: the cells not finished, at the mean wall time of the cells trained
        so far, spread over the sweep's parallel workers."""
        if self.total is None or not self.walls:
            return None
        left = self.total - len(self.finished)
        if left <= 0:
            return 0.0
        workers = max(1, min(self.parallel or max(self.running, 1), left))
        return left * (sum(self.walls) / len(self.walls)) / workers

    def line(self) -> str:
        total = "?" if self.total is None else str(self.total)
        done = len(self.finished)
        parts = [f"sweep: {done}/{total} cells finished"]
        extra = []
        complete = {c for c, s in self.finished.items() if s == "COMPLETED"}
        if self.skipped & complete:
            extra.append(f"{len(self.skipped & complete)} already complete")
        outcomes = [o for o, _ in self.not_completed().values()]
        extra += [f"{outcomes.count(o)} {o}" for o in OUTCOMES if o in outcomes]
        if extra:
            parts[0] += f" ({', '.join(extra)})"
        parts.append(f"{self.running} running")
        eta = self.eta_s()
        if eta is None:
            parts.append("ETA: after the first trained cell")
        else:
            mean = sum(self.walls) / len(self.walls)
            parts.append(f"ETA {_fmt_s(eta)} (mean {_fmt_s(mean)} per trained cell)")
        return ", ".join(parts)


def _fmt_s(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 90 * 60:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


# How a cell that did not complete ended, in the order the progress line counts them.
OUTCOMES = ("locked", "refused", "failed")


LATEST = object()  # read_state's default: the sweep started last (None is the id of old, id-less lines)


def read_state(path: Path, sweep_id: object = LATEST) -> State:
    """Replay a progress file: the lines of the sweep ``sweep_id``, by default of the latest
    sweep started in it (``None``: lines written before sweeps had ids). Lines of other
    sweeps writing to the same file are left out."""
    events = _events(path)
    if sweep_id is LATEST:
        sweep_id = _latest(events)
    assert sweep_id is None or isinstance(sweep_id, str)
    st = State(sweep_id=sweep_id)
    for ev in events:
        if ev.get("sweep") != sweep_id:
            continue
        kind, cell = ev.get("event"), ev.get("cell", "")
        if kind == "sweep":
            st = State(total=ev.get("total"), parallel=ev.get("parallel"), t0=ev.get("t"), sweep_id=sweep_id)
        elif kind == "start":
            st.started[cell] = float(ev["t"])
            if ev.get("complete"):
                st.skipped.add(cell)
            if ev.get("resumed"):
                st.resumed.add(cell)
        elif kind == "end":
            st.finished[cell] = ev.get("status", "FAILED")
            if ev.get("outcome"):
                st.outcomes[cell] = (str(ev["outcome"]), str(ev.get("reason", "")))
            else:
                st.outcomes.pop(cell, None)
            if (ev.get("status") == "COMPLETED" and cell in st.started and cell not in st.skipped
                    and cell not in st.resumed):
                st.walls.append(float(ev["t"]) - st.started[cell])
    return st


def sweep_ids(path: Path) -> list[str | None]:
    """The ids of the sweeps started in a progress file, oldest first (None for lines written
    before sweeps had ids)."""
    ids: list[str | None] = []
    for ev in _events(path):
        if ev.get("event") == "sweep" and ev.get("sweep") not in ids:
            ids.append(ev.get("sweep"))
    return ids


def _latest(events: list[dict[str, Any]]) -> str | None:
    ids = [ev.get("sweep") for ev in events if ev.get("event") == "sweep"]
    return ids[-1] if ids else None


def _job_sweep_id(path: Path) -> str | None:
    """The id of the sweep this job belongs to, from the environment its launcher gave it.
    A job started without it (e.g. a cluster that runs jobs with ``--export=NONE``) counts
    in the sweep started last in the file, which is then said in a warning."""
    sweep_id = os.environ.get(SWEEP_ID_VAR)
    if sweep_id is None:
        sweep_id = _latest(_events(path))
        os.environ[SWEEP_ID_VAR] = sweep_id or ""
        log.warning("%s is not set in this job's environment: its progress counts in the sweep started "
                    "last in %s (%s)", SWEEP_ID_VAR, path, sweep_id)
    return sweep_id or None


def _events(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    events = []
    for raw in path.read_text().splitlines():
        try:
            ev = json.loads(raw)
        except json.JSONDecodeError:
            continue  # a line cut by a kill
        if isinstance(ev, dict):
            events.append(ev)
    return events


def _append(path: Path, event: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as f:
        fcntl.flock(f, fcntl.LOCK_EX)  # one whole line per writer, from any process
        f.write(json.dumps(event) + "\n")
        f.flush()


def count_jobs(config: DictConfig) -> int | None:
    """Number of jobs of the basic sweeper's grid (its params, then the command line's
    overrides, as the sweeper combines them); None for another sweeper."""
    target = str(config.hydra.sweeper.get("_target_", ""))
    if not target.endswith("BasicSweeper"):
        return None
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    params = [f"{k}={v}" for k, v in (config.hydra.sweeper.get("params") or {}).items()]
    overrides = OverridesParser.create().parse_overrides(params + list(config.hydra.overrides.task))
    return sum(len(batch) for batch in BasicSweeper.split_arguments(overrides, None))


def _parallel(config: DictConfig) -> int | None:
    launcher = config.hydra.launcher
    n = launcher.get("n_jobs") or launcher.get("array_parallelism")
    if n is None:
        return None
    n = int(n)
    return (os.cpu_count() or 1) if n < 0 else max(1, n)


def _cell(config: DictConfig) -> str:
    return f"{config.hydra.sweep.subdir}"


# The sweep this process launched (set by on_multirun_start in the launching process only):
# where its progress is recorded and its id, for sweep_report at its end.
_LAUNCHED: dict[str, Any] = {}


def _outcome(exc: object, config: DictConfig) -> tuple[str, str]:
    """How a failed job ended and why, from the exception its task raised: ``locked`` and
    ``refused`` say so themselves (``sweep_outcome``); anything else is a ``failed`` cell, whose
    traceback is in its Hydra log."""
    kind = str(getattr(exc, "sweep_outcome", "failed"))
    first = (str(exc).strip().splitlines() or [""])[0]
    if kind != "failed":
        return kind, first
    job_log = Path(str(config.hydra.runtime.output_dir)) / f"{config.hydra.job.name}.log"
    return kind, f"{type(exc).__name__}: {first} (traceback in {job_log})"


class SweepProgress(Callback):
    """Hydra callback: records each job of a multirun and logs the sweep's progress."""

    def _path(self, config: DictConfig) -> Path:
        return Path(str(config.hydra.sweep.dir)) / PROGRESS

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        path = self._path(config)
        total = count_jobs(config)
        sweep_id = f"{socket.gethostname()}-{os.getpid()}-{time.time_ns()}"
        os.environ[SWEEP_ID_VAR] = sweep_id  # before any job exists, so every job inherits it
        _append(path, {"event": "sweep", "sweep": sweep_id, "total": total, "parallel": _parallel(config),
                       "t": time.time()})
        _LAUNCHED.update(path=path, sweep=sweep_id)
        log.info("sweep: %s cells; progress in %s", "?" if total is None else total, path)

    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        if config.hydra.mode != RunMode.MULTIRUN:
            return
        path = self._path(config)
        sweep_id, cell = _job_sweep_id(path), _cell(config)
        complete, resumed = _run_state(config)
        _append(path, {"event": "start", "sweep": sweep_id, "cell": cell, "t": time.time(),
                       "complete": complete, "resumed": resumed})

    def on_job_end(self, config: DictConfig, job_return: Any, **kwargs: Any) -> None:
        if config.hydra.mode != RunMode.MULTIRUN:
            return
        path = self._path(config)
        sweep_id = _job_sweep_id(path)
        status = getattr(job_return.status, "name", str(job_return.status))
        event = {"event": "end", "sweep": sweep_id, "cell": _cell(config), "t": time.time(), "status": status}
        if status != "COMPLETED":
            # the task's exception (JobReturn.return_value would raise it rather than return it)
            event["outcome"], event["reason"] = _outcome(getattr(job_return, "_return_value", None), config)
        _append(path, event)
        log.info(read_state(path, sweep_id).line())

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        st = read_state(self._path(config), os.environ.get(SWEEP_ID_VAR) or None)
        took = f" in {_fmt_s(time.time() - st.t0)}" if st.t0 is not None else ""
        log.info("%s%s", st.line().split(", ETA")[0], took)


def sweep_report() -> str | None:
    """The summary the launching process prints when its sweep ends early or with cells that
    did not complete: one line per such cell (locked, refused, failed; started but never
    ended, i.e. killed) and the number never started. None when this process launched no
    sweep or every cell completed."""
    if not _LAUNCHED:
        return None
    path, sweep_id = _LAUNCHED["path"], _LAUNCHED["sweep"]
    st = read_state(path, sweep_id)
    lines = [f"  {cell}: {outcome}: {reason}" for cell, (outcome, reason) in sorted(st.not_completed().items())]
    lines += [f"  {cell}: started but never ended (its process was killed: by the sweep stopping, or it "
              "died); the same command resumes it from its last checkpoint"
              for cell in sorted(c for c in st.started if c not in st.finished)]
    if st.total is not None and st.total > len(st.started):
        left = st.total - len(st.started)
        lines.append(f"  {left} cell{'' if left == 1 else 's'} never started (the sweep stopped first)")
    if not lines:
        return None
    completed = sum(1 for s in st.finished.values() if s == "COMPLETED")
    total = "?" if st.total is None else st.total
    out = [f"erci: sweep summary: {completed} of {total} cells completed; these did not:", *lines]
    out.append(f"erci: the sweep's records: {path}")
    return "\n".join(out)


def _run_state(config: DictConfig) -> tuple[bool, bool]:
    """Whether the job's run directory held a finished run when the job started (it will be
    skipped) and whether it held a checkpoint (it will resume): the seconds of either say
    nothing about the time a whole cell takes."""
    try:
        from erci.config import load_config
        from erci.train import CHECKPOINT, SUMMARY, run_directory

        run_dir = run_directory(load_config(config))
        return (run_dir / SUMMARY).exists(), (run_dir / CHECKPOINT).exists()
    except Exception:  # a config the job itself will refuse, with its own message
        return False, False


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("results_dir", type=Path, help="the sweep's results_dir, e.g. results/raw")
    ap.add_argument("--all", action="store_true",
                    help="one line per sweep started in this results_dir (default: the latest sweep)")
    args = ap.parse_args(argv)
    path = args.results_dir / ".hydra" / PROGRESS
    if not path.exists():
        print(f"no sweep progress in {path}", file=sys.stderr)
        return 1
    if not args.all:
        print(read_state(path).line())
        return 0
    for sweep_id in sweep_ids(path):
        st = read_state(path, sweep_id)
        began = "?" if st.t0 is None else time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(st.t0))
        print(f"started {began}: {st.line()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
