"""``hydra/launcher=slurm``: hydra-submitit-launcher's SLURM launcher, plus three things.

* Cells whose run is finished (``summary.json`` with the same config) are not submitted:
  the sweep is filtered before ``map_array``, so they cost no queue slot.
* SLURM is asked for SIGUSR1 ``signal_delay_s`` seconds before the time limit, and the job
  is told (``SUBMITIT_PREEMPT_SIGNAL``) that this is submitit's requeue signal.
* In the job, the stop signals are blocked from the first instruction (srun starts the job
  behind ``preemption.BLOCKING_EXEC``) and handled once this launcher's code runs; the run
  checkpoints at the end of its episode and hands over to submitit, which requeues the
  job through this launcher's ``checkpoint()`` (see ``erci/run/preemption.py``).
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hydra.core.utils import JobReturn, JobStatus, filter_overrides

# the module, not the class: a plugin class imported by name would be discovered here twice
from hydra_plugins.hydra_submitit_launcher import submitit_launcher

log = logging.getLogger(__name__)


class ErciSlurmLauncher(submitit_launcher.SlurmLauncher):
    """SLURM launcher that skips finished cells and requeues pre-empted or timed-out ones."""

    def __call__(self, *args: Any, **kwargs: Any) -> JobReturn:
        # First code of ours in the job: from here on a stop signal is recorded, not fatal.
        from erci.run import preemption

        preemption.install()
        print(f"erci: stop-signal handlers installed in pid {os.getpid()}", file=sys.stderr, flush=True)
        return super().__call__(*args, **kwargs)

    def launch(self, job_overrides: Sequence[Sequence[str]], initial_job_idx: int) -> Sequence[JobReturn]:
        from erci.run import preemption
        from erci.sweep import progress as sweep_progress

        assert self.config is not None and self.hydra_context is not None
        done: dict[int, JobReturn] = {}
        pending: list[Sequence[str]] = []
        cwd = Path(str(self.config.hydra.runtime.cwd))
        for i, overrides in enumerate(job_overrides):
            run_dir = self._finished(overrides, cwd)
            if run_dir is None:
                pending.append(overrides)
                continue
            log.info("\t%s : finished in %s, not submitted", " ".join(filter_overrides(overrides)), run_dir)
            sweep_progress.record_not_submitted(run_dir)
            done[i] = JobReturn(overrides=list(overrides), status=JobStatus.COMPLETED,
                                _return_value=None, working_dir=str(run_dir))
        log.info("%d of %d cells to submit (%d finished)", len(pending), len(job_overrides), len(done))
        submitted: list[JobReturn] = []
        if pending:
            signame = preemption.REQUEUE_SIGNAL.name.removeprefix("SIG")
            extra = dict(self.params.get("additional_parameters") or {})
            extra["signal"] = f"{signame}@{int(self.params['signal_delay_s'])}"
            self.params["additional_parameters"] = extra
            # srun starts the job's command behind this: stop signals held from its first instruction
            self.params["srun_args"] = [sys.executable, "-I", "-S", "-c", preemption.BLOCKING_EXEC]
            # sbatch exports the submitting environment to the job, where submitit reads this
            # when it is imported (before any code of ours runs)
            os.environ[preemption.SUBMITIT_SIGNAL_ENV] = signame
            submitted = list(super().launch(pending, initial_job_idx))
        returns = iter(submitted)
        return [done[i] if i in done else next(returns) for i in range(len(job_overrides))]

    def _finished(self, overrides: Sequence[str], cwd: Path) -> Path | None:
        """The cell's run directory if its run is finished, composing the cell as its job would."""
        from erci.sweep.filter import finished_run

        assert self.config is not None and self.hydra_context is not None
        sweep_config = self.hydra_context.config_loader.load_sweep_config(self.config, list(overrides))
        return finished_run(sweep_config, cwd)
