"""Hydra's run-directory housekeeping: a refused command leaves nothing behind (issue 28).

Hydra creates its output directory (``<results_dir>/.hydra/<cell>/``), opens the job's log
there and writes its files before any of ``erci.train``'s code runs, and ``train()``
creates the run directory and its lock before some of its refusals. After a refusal the
job removes what the command created, and only that.

The pieces and their lifecycle:

- :class:`HydraFilesBefore`, the Hydra callback (conf/config.yaml, listed first), calls
  :meth:`JobFiles.begin_run` before a single run writes, :meth:`SweepDirs.publish` when a
  sweep starts (in the launching process), :meth:`JobFiles.begin_job` and
  :meth:`JobFiles.end` around each job.
- ``erci.train`` calls :meth:`JobFiles.undo` (on :data:`JOB`, this process's job: Hydra runs
  one job at a time in a process) and :func:`undo_run_dir` after a refusal.

A sweep's jobs may run in other processes (joblib's workers, submitit's local or SLURM
jobs): what existed under the sweep's directory before it started reaches them in the
environment variable :data:`SWEEP_DIRS_VAR`, set by the launching process before any job
exists, because the environment is the one thing every launcher hands on to its jobs.
"""

from __future__ import annotations

import fcntl
import json
import logging
import os
import shutil
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from erci.run.lock import LOCK, RunLocked, run_lock

HYDRA_FILES = ("config.yaml", "hydra.yaml", "overrides.yaml")  # what Hydra writes in output_subdir
SWEEP_DIRS_VAR = "ERCI_SWEEP_DIRS"  # the directories under the sweep's dir when it started
_SWEEP_DIRS_MAX = 64 * 1024  # characters; an environment variable must stay well under 128 KiB


def in_multirun() -> bool:
    """Whether this process runs one job of a Hydra sweep (``-m``)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


class CellRefused(Exception):
    """A sweep cell that ``erci.train`` refused before training it: an invalid config, or a run
    directory holding results of another config. Raised instead of the single run's exit
    status 2, so that the sweep goes on with its other cells and names this one at its end."""

    sweep_outcome = "refused"  # how the sweep's summary names it (erci.sweep.progress)


def refusal(exc: Exception) -> BaseException:
    """Say why a job's command is refused and return what ends it: exit status 2, or in a
    sweep a :class:`CellRefused` that ends only its cell."""
    print(f"error: {exc}", file=sys.stderr)
    if in_multirun():
        # A SystemExit would abort the whole sweep (Hydra records only Exceptions as a failed
        # job; joblib kills the cells running beside it): this cell fails, the others train.
        return CellRefused(str(exc))
    return SystemExit(2)


def end_of_sweep() -> bool:
    """Print the summary of the sweep this process launched if some of its cells did not
    complete (and the files changed under it, if any); whether it did."""
    from erci.sweep.progress import sweep_report

    report = sweep_report()
    if report is not None:
        print(report, file=sys.stderr, flush=True)
    return report is not None


def first_missing(path: Path) -> Path | None:
    """The outermost directory of ``path`` (itself included) that does not exist yet."""
    missing = None
    for p in (path, *path.parents):
        if p.exists():
            break
        missing = p
    return missing


class SweepDirs:
    """The directories under a sweep's directory when it started, handed from the launching
    process to its jobs (:data:`SWEEP_DIRS_VAR`), so that a refused cell removes only the
    directories the sweep created."""

    @staticmethod
    def publish(root: Path) -> None:
        """In the launching process, before any job exists: note what is under ``root``."""
        os.environ.pop(SWEEP_DIRS_VAR, None)
        dirs = _dirs_under(root) if root.is_dir() else []
        if dirs is not None:  # else unknown (too many): a refused cell leaves Hydra's files
            os.environ[SWEEP_DIRS_VAR] = json.dumps({"root": str(root), "existed": root.is_dir(), "dirs": dirs})

    @staticmethod
    def created(out: Path) -> Path | None:
        """In a job: the outermost directory of its output directory ``out`` that did not exist
        when its sweep started; None if it existed or nothing is known."""
        try:
            record = json.loads(os.environ[SWEEP_DIRS_VAR])
            root = Path(record["root"])
            rel = out.relative_to(root)
        except (KeyError, ValueError, TypeError):
            return None
        if not record["existed"]:
            return root
        dirs = set(record["dirs"])
        for i in range(1, len(rel.parts) + 1):
            if Path(*rel.parts[:i]).as_posix() not in dirs:
                return root.joinpath(*rel.parts[:i])
        return None


@dataclass
class JobFiles:
    """What this process's Hydra job wrote and may have to undo after a refusal.

    A single run notes, before Hydra writes, the bytes of Hydra's files (``yamls``), the
    files in its output directory (``files``) and the outermost directory Hydra will create
    (``created``); every job then holds a shared flock (``fd``) on its output directory
    (``out``) and notes its log files and their sizes (``logs``). A refused job clears the
    directory only while no other job holds it (two cells of a sweep that differ only in
    keys outside the directory's name)."""

    out: Path | None = None
    fd: int | None = None
    logs: dict[Path, int] = field(default_factory=dict)
    run_out: Path | None = None
    created: Path | None = None
    files: set[Path] = field(default_factory=set)
    yamls: dict[Path, bytes | None] = field(default_factory=dict)

    def begin_run(self, config: DictConfig) -> None:
        """A single run, before Hydra writes into ``hydra.run.dir``."""
        from hydra.core.hydra_config import HydraConfig

        self.end()
        self.out, self.logs = None, {}  # a new command: forget the last one's job
        HydraConfig.instance().set_config(config)  # as run_job does: run.dir reads hydra:runtime.choices
        out = Path(str(OmegaConf.select(config, "hydra.run.dir"))).absolute()
        sub = config.hydra.output_subdir
        yamls = [] if sub is None else [out / str(sub) / name for name in HYDRA_FILES]
        self.run_out, self.created = out, first_missing(out)
        self.files = set(out.iterdir()) if out.is_dir() else set()
        self.yamls = {p: p.read_bytes() if p.is_file() else None for p in yamls}

    def begin_job(self, config: DictConfig) -> None:
        """Every job (a single run's too), after Hydra wrote its files and opened its log."""
        self.end()
        out = Path(str(config.hydra.runtime.output_dir)).absolute()
        self.fd = _share_job_dir(out)
        if self.fd is not None:
            # a refused job of the same directory that cleared it meanwhile removed them, or a
            # sibling that started at the same moment tore one with its own write
            _reopen_removed_logs(out)
            _rewrite_removed_hydra_files(config, out)
        self.out, self.logs = out, _job_logs(out)

    def end(self) -> None:
        """Close the flock on the job's output directory (the job ended)."""
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None

    def _sole_user(self) -> bool:
        """Whether no other job uses this job's output directory (an exclusive flock on it)."""
        if self.fd is None:
            return False
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:  # held by another job (BlockingIOError), or no flock here
            return False
        return True

    def undo(self) -> None:
        """After a refusal, undo what Hydra wrote for this command: a single run puts back the
        bytes of Hydra's files it overwrote and removes the files and directories it created; a
        sweep's cell removes its Hydra directory if the sweep created it. Either only while no
        other job uses the directory; a directory that existed before the sweep is left as it
        is (with this sweep's Hydra files in it)."""
        from hydra.core.hydra_config import HydraConfig

        if self.out is None or not HydraConfig.initialized():
            return  # HydraFilesBefore is not configured: nothing is known of what was there
        hc = HydraConfig.get()
        out = self.out
        first = out / str(hc.output_subdir) if hc.output_subdir is not None else out
        if not in_multirun():
            if self.run_out != out:
                return
            for path, data in self.yamls.items():  # the previous command's files, byte for byte
                if data is not None and (not path.is_file() or path.read_bytes() != data):
                    path.write_bytes(data)
            if not self._sole_user():
                return
            _close_job_logs(self.logs)
            for path in [*self.logs, *self.yamls]:
                if path not in self.files and self.yamls.get(path) is None:
                    path.unlink(missing_ok=True)
            if self.created is not None:
                _remove_empty_dirs(first, self.created)
            return
        created = SweepDirs.created(out)
        if created is None or not self._sole_user():
            return
        # Hydra's files only if they are this cell's (the overrides Hydra wrote for it), its log
        # only if the job found it empty (an earlier cell of this sweep in this directory logged).
        overrides = first / "overrides.yaml"
        if overrides.is_file() and overrides.read_text() == OmegaConf.to_yaml(hc.overrides.task):
            for name in HYDRA_FILES:
                (first / name).unlink(missing_ok=True)
        _close_job_logs(self.logs)
        for path, size in self.logs.items():
            if size == 0:
                path.unlink(missing_ok=True)
        _remove_empty_dirs(first, created)


JOB = JobFiles()  # this process's job


class HydraFilesBefore(Callback):
    """Hydra callback (conf/config.yaml, listed first): notes what exists where Hydra is about
    to write a command's files, so that a refused command removes what it created and puts
    back what it overwrote (:class:`JobFiles`, :class:`SweepDirs`)."""

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        JOB.begin_run(config)

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        SweepDirs.publish(Path(str(OmegaConf.select(config, "hydra.sweep.dir"))).absolute())

    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        JOB.begin_job(config)

    def on_job_end(self, config: DictConfig, job_return: Any, **kwargs: Any) -> None:
        JOB.end()


def _dirs_under(root: Path) -> list[str] | None:
    """Every directory under ``root`` (relative, POSIX), not descending into submitit's job
    folders; None when they would not fit in :data:`SWEEP_DIRS_VAR`."""
    out: list[str] = []
    size = 0
    for top, dirs, _ in os.walk(root):
        dirs[:] = sorted(d for d in dirs if d != ".submitit")
        for d in dirs:
            out.append((Path(top) / d).relative_to(root).as_posix())
            size += len(out[-1]) + 4
            if size > _SWEEP_DIRS_MAX:
                return None
    return out


def _share_job_dir(out: Path) -> int | None:
    """A shared flock on the job's output directory, held until the job ends; it waits while a
    refused job of the same directory clears it, and retakes the directory if that job removed
    it. None on a filesystem without flock on directories (a refused job then keeps its files)."""
    while True:
        out.mkdir(parents=True, exist_ok=True)
        try:
            fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
        except FileNotFoundError:  # removed between mkdir and open
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_SH)
        except OSError:
            os.close(fd)
            return None
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(out))
        except FileNotFoundError:
            same = False
        if same:
            return fd
        os.close(fd)  # the refused job removed the directory while this one waited


def _reopen_removed_logs(out: Path) -> None:
    """Close this job's log handlers under ``out`` whose file was removed or replaced since
    Hydra opened it; a closed FileHandler opens its file again at its next record."""
    for h in _job_log_handlers(out):
        if h.stream is None:
            continue
        try:
            kept = os.path.samestat(os.fstat(h.stream.fileno()), os.stat(h.baseFilename))
        except FileNotFoundError:
            kept = False
        if not kept:
            h.close()


def _unreadable(path: Path) -> bool:
    """Whether ``path`` is missing or not YAML: two cells of one output directory that start
    at the same moment both write Hydra's files, and the two writes can tear one of them."""
    import yaml

    if not path.is_file():
        return True
    try:
        yaml.safe_load(path.read_text())
    except yaml.YAMLError:
        return True
    return False


def _rewrite_removed_hydra_files(config: DictConfig, out: Path) -> None:
    """Write again those of Hydra's files for this job (``output_subdir``) that are gone or
    torn (:func:`_unreadable`), as Hydra's run_job writes them: the task config, the Hydra
    config, the task's overrides."""
    import copy

    from hydra.core.hydra_config import HydraConfig
    from hydra.core.utils import _save_config
    from omegaconf import open_dict, read_write

    sub = config.hydra.output_subdir
    if sub is None:
        return
    first = out / str(sub)
    missing = [name for name in HYDRA_FILES if _unreadable(first / name)]
    if not missing:
        return
    task_cfg = copy.deepcopy(config)
    with read_write(task_cfg), open_dict(task_cfg):
        del task_cfg["hydra"]
    contents = {"config.yaml": task_cfg, "hydra.yaml": copy.deepcopy(HydraConfig.instance().cfg),
                "overrides.yaml": config.hydra.overrides.task}
    for name in missing:
        _save_config(contents[name], name, first)


def _job_logs(out: Path) -> dict[Path, int]:
    """The log files Hydra opened for this job under its output directory, and their sizes."""
    logs = {}
    for h in _job_log_handlers(out):
        path = Path(h.baseFilename)
        logs[path] = path.stat().st_size if path.exists() else 0
    return logs


def _job_log_handlers(out: Path) -> list[logging.FileHandler]:
    """The root logger's file handlers that write under ``out`` (Hydra's job log)."""
    return [h for h in logging.getLogger().handlers
            if isinstance(h, logging.FileHandler) and Path(h.baseFilename).is_relative_to(out)]


def _close_job_logs(logs: dict[Path, int]) -> None:
    """Detach and close this job's log handlers (a closed FileHandler reopens its file at the
    next record), so that their files can be removed."""
    root = logging.getLogger()
    for h in list(root.handlers):
        if isinstance(h, logging.FileHandler) and Path(h.baseFilename) in logs:
            root.removeHandler(h)
            h.close()


def _remove_empty_dirs(path: Path, created: Path) -> None:
    """Remove ``path`` and its parents up to ``created`` (included) while they are empty."""
    for d in (path, *path.parents):
        if not d.is_relative_to(created):
            break
        try:
            d.rmdir()
        except OSError:  # not empty (another cell's files), or gone already
            break


def run_dir_before(run_dir: Path) -> tuple[Path | None, set[str] | None]:
    """What a refusal inside :func:`train` may have to undo: the outermost directory of the run
    directory that does not exist yet, and the names in the run directory if it exists."""
    created = first_missing(run_dir)
    return created, set(os.listdir(run_dir)) if created is None and run_dir.is_dir() else None


def undo_run_dir(run_dir: Path, created: Path | None, names: set[str] | None) -> None:
    """Remove what a refused :func:`train` created: the lock (and log) it left in a run
    directory that existed (a committed one has no .lock), or the run directory it created.
    Under the run's lock; left alone if another process holds it by then."""
    if not run_dir.is_dir() or (created is None and names is None):
        return
    new = [n for n in os.listdir(run_dir) if names is None or n not in names]
    if not new:
        return
    try:
        with run_lock(run_dir):
            for name in new:
                path = run_dir / name
                if name == LOCK:
                    continue
                if path.is_dir() and not path.is_symlink():
                    shutil.rmtree(path, ignore_errors=True)
                else:
                    path.unlink(missing_ok=True)
            if LOCK in new:  # held by this process: nobody else trains the run meanwhile
                (run_dir / LOCK).unlink(missing_ok=True)
    except RunLocked:
        return
    if created is not None:
        _remove_empty_dirs(run_dir, created)
