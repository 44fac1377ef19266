"""Hydra callbacks for tests only: they widen a race window so that a test can hit it every
time. They live under tests/ so no user config selects them."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig


class WaitForSiblingsClear(Callback):
    """Listed before erci.sweep.hydra_job.HydraFilesBefore: a job whose ``device`` is ``wait_device``
    waits, after Hydra opened its log and wrote its files, until a refused job of the same
    output directory has removed that log (or ``timeout`` seconds pass), so that
    HydraFilesBefore.on_job_start runs after the refused job cleared the directory."""

    def __init__(self, wait_device: str, timeout: float = 60.0) -> None:
        self.wait_device = wait_device
        self.timeout = timeout

    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        if str(config.device) != self.wait_device:
            return
        log = Path(str(config.hydra.runtime.output_dir)) / f"{config.hydra.job.name}.log"
        deadline = time.monotonic() + self.timeout
        while log.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
