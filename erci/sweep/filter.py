"""Which cells of a sweep are finished already, so that a launcher need not submit them."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from erci.config import ConfigError, load_config, semantic_dict
from erci.run.layout import recorded_config_diff


def finished_run(raw: DictConfig, cwd: Path) -> Path | None:
    """The run directory of a composed cell config if that run is finished with this very
    config, else None. A finished run made with another config is not "finished" here: its
    job is submitted and refuses it with the keys that differ, as a local run would; with
    ``overwrite=true`` every cell is retrained. An invalid cell is not finished either: its
    job refuses it, and the sweep's other cells are still submitted."""
    from erci.run.layout import is_finished, run_directory

    try:
        cfg = load_config(raw)
    except ConfigError:
        return None
    if getattr(cfg, "overwrite", False):
        return None
    run_dir = run_directory(cfg)
    if not run_dir.is_absolute():
        run_dir = cwd / run_dir
    if not is_finished(run_dir) or recorded_config_diff(run_dir, semantic_dict(cfg)) != []:
        return None
    return run_dir
