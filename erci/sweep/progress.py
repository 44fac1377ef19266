"""Progress of a sweep: cells finished / total, running, failed, and an ETA from the
finished cells' wall times.

A Hydra callback (registered in conf/config.yaml) appends one JSON line per job start and
end to ``<sweep dir>/sweep_progress.jsonl`` (``<results_dir>/.hydra/``) and, at each job's
end, logs the sweep's state read back from that file; it works the same for every
launcher, since the file is the only state the jobs share (joblib workers, submitit or
SLURM jobs on other nodes of a shared filesystem). ``python -m erci.sweep.progress
RESULTS_DIR`` prints the state of a sweep at any time, e.g. while SLURM jobs run.

Several sweeps may share one results_dir (e.g. one per environment, started side by side).
Each sweep's lines carry its id, which the launching process hands to its jobs through the
environment variable ``ERCI_SWEEP_ID`` (inherited by joblib workers, submitit's local
processes and SLURM jobs alike), so one sweep's progress is not mixed with another's. A job
started without it counts in the sweep started last in the file, with a warning.

Each job's end line says how a cell that did not complete ended (``outcome``: ``locked``,
``refused``, ``failed`` or ``stopped``) and why, so that the launching process can end the
sweep with one summary naming every such cell (:func:`sweep_report`).

A sweep's cells compose their config from ``conf/`` and import the project's code when each
one starts, in whichever process runs it, so a tree edited under a running sweep would give
its later cells other configs or code than its earlier ones. The sweep's first line holds
a digest of every file that decides what a cell runs (:func:`tree_files`: the code a job
can import and the YAML files of ``conf/``); each job checks
it before its cell starts and stops the sweep at once (:class:`TreeChanged`) naming the
files that changed.
"""

from __future__ import annotations

import argparse
import ast
import fcntl
import hashlib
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
    # cell -> (outcome, reason) of a cell that did not complete: locked / refused / failed / stopped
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
OUTCOMES = ("locked", "refused", "stopped", "failed")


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


class TreeChanged(SystemExit):
    """A file that decides what a cell runs changed since the sweep started: the job stops
    the sweep at once. A SystemExit because Hydra turns a callback's Exception into a
    warning and a job's Exception into one failed cell; this one must end the sweep (with
    joblib it also ends the cells running beside it). Its argument is the message."""


# The sweep this process launched (set by on_multirun_start in the launching process only):
# where its progress is recorded and its id, for sweep_report at its end.
_LAUNCHED: dict[str, Any] = {}


def tree_roots(config: DictConfig) -> dict[str, Any]:
    """What decides what a cell of this sweep runs, as :func:`tree_files` reads it: the
    project's root (``base``; files are named relative to it), the source files of the
    project's code a job can import (``code``: :func:`import_closure` of ``erci.train``, the
    callback and the project's Hydra plugins) and the sweep's primary config directory
    (``conf``: every YAML file in it, since an added one can change a composition)."""
    import erci

    base = Path(erci.__file__).resolve().parent.parent
    # Hydra imports every module under hydra_plugins/ when it looks for plugins
    entries = ["erci.train", __name__] + [
        ".".join(f.relative_to(base).with_suffix("").parts) for f in sorted((base / "hydra_plugins").rglob("*.py"))]
    code = [f.relative_to(base).as_posix() for f in import_closure(base, entries)]
    conf = [str(Path(str(src.path)).resolve()) for src in config.hydra.runtime.get("config_sources") or []
            if src.get("provider") == "main" and src.get("schema") == "file"]
    return {"base": str(base), "code": code, "conf": conf}


def _module_file(base: Path, name: str) -> Path | None:
    path = base.joinpath(*name.split("."))
    for candidate in (path.with_suffix(".py"), path / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def import_closure(base: Path, entries: list[str], packages: tuple[str, ...] = ("erci", "hydra_plugins")) -> list[Path]:
    """The source files under ``base`` of the modules ``entries`` and of every module of
    ``packages`` they import, directly or through each other, anywhere in their code
    (imports inside functions too: train imports the causal module only for ERCI/PERCI).
    A file outside it matters to a job only through an import that a file in it would
    have to gain, which is a change of that file."""
    found: dict[str, Path] = {}
    todo = list(entries)
    while todo:
        name = todo.pop()
        if name in found or name.split(".")[0] not in packages:
            continue
        path = _module_file(base, name)
        if path is None:  # a name imported from a module, not a module
            continue
        found[name] = path
        parts = name.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]  # its packages' __init__ run first
        try:
            tree = ast.parse(path.read_bytes())
        except (OSError, SyntaxError, ValueError):  # its digest still counts; a job would fail on it anyway
            continue
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                todo += [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
                todo += [node.module, *(f"{node.module}.{alias.name}" for alias in node.names)]
    return sorted(found.values())


def tree_files(roots: dict[str, Any]) -> dict[str, str]:
    """The sha256 of each file of :func:`tree_roots`, by its name relative to the project's
    root (absolute for a config directory outside it): contents, not modification times,
    so a file saved unchanged is no change. A code file that is gone is left out (it
    counts as removed)."""
    base = Path(roots["base"])
    paths = [base / name for name in roots["code"]]
    for conf in roots["conf"]:
        paths += sorted(p for p in Path(conf).rglob("*") if p.suffix in (".yaml", ".yml"))
    out: dict[str, str] = {}
    for path in paths:
        try:
            digest = hashlib.sha256(path.read_bytes()).hexdigest()
        except OSError:  # removed (or removed while the tree was read)
            continue
        out[path.relative_to(base).as_posix() if path.is_relative_to(base) else str(path)] = digest
    return out


def tree_changes(before: dict[str, str], now: dict[str, str]) -> list[str]:
    """Each file of two :func:`tree_files` digests that differs, e.g. ``conf/buffer/erci.yaml
    (modified)``, sorted by name."""
    out = []
    for name in sorted(set(before) | set(now)):
        if name not in now:
            out.append(f"{name} (removed)")
        elif name not in before:
            out.append(f"{name} (added)")
        elif before[name] != now[name]:
            out.append(f"{name} (modified)")
    return out


def _tree_since_start(path: Path, sweep_id: str | None) -> list[str]:
    """The files changed since the sweep ``sweep_id`` started ([] for a sweep whose first line
    holds no digest: one started before sweeps recorded it)."""
    start = None
    for ev in _events(path):
        if ev.get("event") == "sweep" and ev.get("sweep") == sweep_id:
            start = ev.get("tree")
    if not isinstance(start, dict) or "files" not in start or "roots" not in start:
        return []
    return tree_changes(start["files"], tree_files(start["roots"]))


def _names(changes: list[str], most: int = 8) -> str:
    shown = ", ".join(changes[:most])
    return shown + (f" and {len(changes) - most} more" if len(changes) > most else "")


def tree_message(changes: list[str]) -> str:
    """What a sweep whose tree changed under it says: which files, and what to do."""
    return (f"the tree this sweep runs from changed since it started: {_names(changes)}. The sweep stopped, "
            "since its later cells would compose other configs or import other code than its earlier ones. "
            "Finish or undo the change, then run the same command again: finished cells are skipped and "
            "cells cut short resume from their checkpoints (a cell whose config the change altered is "
            "refused, naming the keys that differ).")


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
    """Hydra callback: records each job of a multirun and logs the sweep's progress; a job
    whose tree changed since the sweep started stops the sweep."""

    def _path(self, config: DictConfig) -> Path:
        return Path(str(config.hydra.sweep.dir)) / PROGRESS

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        path = self._path(config)
        total = count_jobs(config)
        sweep_id = f"{socket.gethostname()}-{os.getpid()}-{time.time_ns()}"
        os.environ[SWEEP_ID_VAR] = sweep_id  # before any job exists, so every job inherits it
        roots = tree_roots(config)
        _append(path, {"event": "sweep", "sweep": sweep_id, "total": total, "parallel": _parallel(config),
                       "t": time.time(), "tree": {"roots": roots, "files": tree_files(roots)}})
        _LAUNCHED.update(path=path, sweep=sweep_id)
        log.info("sweep: %s cells; progress in %s", "?" if total is None else total, path)

    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        if config.hydra.mode != RunMode.MULTIRUN:
            return
        path = self._path(config)
        sweep_id, cell = _job_sweep_id(path), _cell(config)
        changes = _tree_since_start(path, sweep_id)
        if changes:
            t = time.time()
            _append(path, {"event": "start", "sweep": sweep_id, "cell": cell, "t": t})
            _append(path, {"event": "end", "sweep": sweep_id, "cell": cell, "t": t, "status": "FAILED",
                           "outcome": "stopped",
                           "reason": f"not started: {_names(changes, 3)} changed since the sweep started"})
            message = tree_message(changes)
            log.error("%s: %s", cell, message)
            raise TreeChanged(f"error: {message}")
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


def record_not_submitted(run_dir: Path) -> None:
    """Record a cell the SLURM launcher leaves out because its run is finished, as a cell
    that started complete and completed: it is not a cell the sweep "never started"."""
    if not _LAUNCHED:
        return
    cell = "/".join(Path(run_dir).parts[-4:])
    t = time.time()
    _append(_LAUNCHED["path"], {"event": "start", "sweep": _LAUNCHED["sweep"], "cell": cell, "t": t,
                                "complete": True, "resumed": False})
    _append(_LAUNCHED["path"], {"event": "end", "sweep": _LAUNCHED["sweep"], "cell": cell, "t": t,
                                "status": "COMPLETED"})


def sweep_report() -> str | None:
    """The summary the launching process prints when its sweep ends early or with cells that
    did not complete: one line per such cell (locked, refused, failed, stopped; started but
    never ended, i.e. killed), the number never started, and the files changed since the
    sweep started. None when this process launched no sweep or every cell completed."""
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
        # every cell completed, each one after checking the tree at its start
        return None
    completed = sum(1 for s in st.finished.values() if s == "COMPLETED")
    total = "?" if st.total is None else st.total
    out = [f"erci: sweep summary: {completed} of {total} cells completed; these did not:", *lines]
    changes = _tree_since_start(path, sweep_id)
    stopped = (st.total is not None and st.total > len(st.started)) or \
        any(o == "stopped" for o, _ in st.not_completed().values())
    if changes and stopped:
        out.append(f"erci: {tree_message(changes)}")
    elif changes:  # every cell had started, each after checking the tree: their runs are whole
        out.append(f"erci: note: {_names(changes)} changed while the sweep ran, after its last cell started")
    out.append(f"erci: the sweep's records: {path}")
    return "\n".join(out)


def _run_state(config: DictConfig) -> tuple[bool, bool]:
    """Whether the job's run directory held a finished run when the job started (it will be
    skipped) and whether it held a checkpoint (it will resume): the seconds of either say
    nothing about the time a whole cell takes."""
    try:
        from erci.config import load_config
        from erci.run.layout import CHECKPOINT, is_finished, run_directory

        run_dir = run_directory(load_config(config))
        return is_finished(run_dir), (run_dir / CHECKPOINT).exists()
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
