"""The run-directory contract: where a run lives and what it writes there.

Every writer (the training loop, ``CausalReplay``) and every reader (analysis, the
reference, sweep tools, explain) takes the file names, the directory scheme and the causal
record format from here, so a change of the contract is one change. Torch-free and
pandas-free: a sweep tool or an analysis can import it without either.

A run directory is ``<results_dir>/<profile>/<env>/<algo>-<buffer>/seed_<n>/``.
"""

from __future__ import annotations

import json
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from erci.config import RunConfig

EPISODES = "episodes.csv"  # one row per finished episode, flushed per episode
CONFIG = "config.yaml"  # the resolved config, its semantic hash and the provenance
SUMMARY = "summary.json"  # written last: its presence means the run is finished
CAUSAL_RECORDS = "causal_records.jsonl"  # one JSON line per causal refresh (ERCI / PERCI)
CHECKPOINT = "checkpoint.pt"
FINAL_MODEL = "final_model.pt"
TRAIN_LOG = "train.log"
LOCK = ".lock"  # held by the one process that trains the run
TMP = ".tmp"  # suffix of a file being replaced atomically

# What the committed reference keeps of a run (no checkpoint, no model, no log).
REFERENCE_FILES = (EPISODES, CONFIG, SUMMARY, CAUSAL_RECORDS)
# Everything a run writes into its directory; overwrite=true deletes exactly these, since
# the directory may be one a user named with run_dir= and nothing else in it is touched.
RUN_FILES = (EPISODES, EPISODES + TMP, CONFIG, SUMMARY, CHECKPOINT, CHECKPOINT + TMP, FINAL_MODEL,
             CAUSAL_RECORDS, TRAIN_LOG)
RUN_DIRS = ("wandb",)
# Fields of a causal record that measure the machine, not the analysis: two runs that
# analysed the same data the same way differ only in these.
RECORD_TIMING_FIELDS = ("timings", "wall_s")


def cell_dir(results_dir: Path | str, profile: str, env: str, algo: str, buffer: str, seed: int) -> Path:
    """The run directory of one cell of a sweep."""
    return Path(results_dir) / profile / env / f"{algo}-{buffer}" / f"seed_{seed}"


def run_directory(cfg: RunConfig) -> Path:
    """The directory a run config trains in: ``run_dir`` when given, else its cell's."""
    from erci.config import buffer_label  # torch-free, but keeps this module free of the schema

    if cfg.run_dir:
        return Path(cfg.run_dir)
    return cell_dir(cfg.results_dir, cfg.profile.name, cfg.env.name, cfg.algo.name, buffer_label(cfg), cfg.seed)


def parse_run_dir(run_dir: Path) -> dict[str, object]:
    """<profile>/<env>/<algo>-<buffer>/seed_<n> -> its parts."""
    run_dir = Path(run_dir)
    if len(run_dir.parts) < 4:
        raise ValueError(f"{run_dir}: not a run directory (<profile>/<env>/<algo>-<buffer>/seed_<n>)")
    seed_part, model_part, env, profile = run_dir.parts[-1], run_dir.parts[-2], run_dir.parts[-3], run_dir.parts[-4]
    algo, _, buffer = model_part.partition("-")
    if not seed_part.startswith("seed_") or not seed_part[5:].isdigit() or not buffer:
        raise ValueError(f"{run_dir}: not a run directory (<profile>/<env>/<algo>-<buffer>/seed_<n>)")
    return {"profile": profile, "env": env, "algo": algo, "buffer": buffer, "seed": int(seed_part[5:])}


def find_runs(root: Path, envs: Collection[str] | None = None) -> list[Path]:
    """Run directories (those holding an episodes.csv) under ``root``, sorted, never inside a
    ``.hydra`` folder; with ``envs`` only those of these environments (the <env> part of
    <profile>/<env>/<algo>-<buffer>/seed_<n>), so an analysis can leave out an environment
    whose sweep is still running."""
    root = Path(root)
    runs = sorted(p.parent for p in root.rglob(EPISODES) if ".hydra" not in p.relative_to(root).parts)
    if envs is None:
        return runs
    return [r for r in runs if len(r.parts) >= 3 and r.parts[-3] in envs]


def is_finished(run_dir: Path) -> bool:
    """Whether the run finished (its summary is written last, after the final episode)."""
    return (Path(run_dir) / SUMMARY).exists()


def numbered_causal_records(path: Path) -> Iterator[tuple[int, dict]]:
    """(line number, record) for each refresh in a run's ``causal_records.jsonl``, in order;
    a line that is not a JSON object is a ValueError naming ``file:line``."""
    path = Path(path)
    with open(path) as f:
        for n, line in enumerate(f, 1):
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError as exc:
                raise ValueError(f"{path}:{n}: not a JSON record ({exc.msg})") from exc
            if not isinstance(rec, dict):
                raise ValueError(f"{path}:{n}: not a JSON record (a {type(rec).__name__}, not an object)")
            yield n, rec


def read_causal_records(path: Path, timings: bool = True) -> list[dict]:
    """All causal records of a file ([] when it does not exist); ``timings=False`` drops
    the fields that measure the machine (RECORD_TIMING_FIELDS), for comparing two runs."""
    path = Path(path)
    if not path.exists():
        return []
    records = [rec for _, rec in numbered_causal_records(path)]
    if not timings:
        for rec in records:
            for key in RECORD_TIMING_FIELDS:
                rec.pop(key, None)
    return records


def config_diff(saved: dict, current: dict, prefix: str = "") -> list[str]:
    """Dotted keys of the current semantic config whose values differ from the saved one.

    Keys only the saved config has are ignored: they were recorded by an older version
    that counted them as semantic (e.g. the causal settings of a uniform run), and the
    current config says they do not decide this run's results. A key the saved config
    lacks counts as a difference, so a run made before an option existed is never
    silently continued under it."""
    diffs: list[str] = []
    for key in sorted(current):
        a, b = saved.get(key, "<missing>"), current.get(key, "<missing>")
        name = f"{prefix}{key}"
        if isinstance(a, dict) and isinstance(b, dict):
            diffs += config_diff(a, b, name + ".")
        elif a != b:
            diffs.append(f"{name}: saved {a!r}, now {b!r}")
    return diffs


def recorded_config_diff(run_dir: Path, current: dict) -> list[str] | None:
    """:func:`config_diff` of the config recorded in ``run_dir/config.yaml`` against
    ``current``; None where the run directory records no config."""
    from omegaconf import OmegaConf

    path = Path(run_dir) / CONFIG
    if not path.exists():
        return None
    recorded = OmegaConf.to_container(OmegaConf.load(path))
    saved = recorded.get("config", {}) if isinstance(recorded, dict) else {}
    return config_diff(saved if isinstance(saved, dict) else {}, current)
