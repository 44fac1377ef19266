"""Training entry point: ``python -m erci.train algo=td3 buffer=erci env=racetrack seed=3``.

This is the one module that wires environment, agent, replay sampler and causal-strength
provider together. A run lives in a deterministic directory
(``results/raw/<profile>/<env>/<algo>-<buffer>/seed_<n>/``); running the same command
again resumes it from its last checkpoint, or does nothing if it is finished.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import platform
import random
import shutil
import signal
import sys
import time
from collections import deque
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from erci.agents import TD3Agent
from erci.config import (
    ConfigError,
    RunConfig,
    load_config,
    n_episodes,
    semantic_dict,
    unknown_override,
    unused_keys,
)
from erci.envs import SubprocessEnv, env_spec, episode_seed, make_env
from erci.replay import ReplayBuffer, StrengthProvider, TransitionStorage, make_sampler
from erci.run import checkpoint as ckpt
from erci.run import numerics, preemption, provenance
from erci.run.episodes import EpisodeLog, read_rows
from erci.run.layout import (
    CHECKPOINT,
    CONFIG,
    EPISODES,
    FINAL_MODEL,
    RUN_DIRS,
    RUN_FILES,
    SUMMARY,
    TRAIN_LOG,
    config_diff,
    is_finished,
    recorded_config_diff,
    run_directory,
)
from erci.run.lock import LOCK, RunLocked, run_lock

log = logging.getLogger("erci.train")

RETRAIN_HINT = "Retrain it with overwrite=true (deletes its results), or use another results_dir."
ProviderFactory = Callable[[RunConfig, TransitionStorage, Path], StrengthProvider]
LOCKED_EXIT = 75  # EX_TEMPFAIL: another process trains the run; the same command works later


class Preempted(Exception):
    """Raised after a checkpoint was written in response to SIGTERM/SIGUSR1/SIGINT."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"stopped by signal {signal.Signals(signum).name}")
        self.signum = signum


@dataclass
class Counters:
    episode: int = 0
    total_steps: int = 0
    elapsed: float = 0.0


def recorded_run_dir(cfg: RunConfig, run_dir: Path) -> str | None:
    """The run directory as config.yaml records it: relative to ``results_dir`` (e.g.
    ``paper/reacher/td3-erci/seed_0``), so a committed run names no machine's directory;
    None for a ``run_dir=`` outside ``results_dir``."""
    try:
        return Path(run_dir).resolve().relative_to(Path(cfg.results_dir).resolve()).as_posix()
    except ValueError:
        return None


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError("invalid config key 'device': CUDA was requested but torch sees no GPU")
    return torch.device(name)


def default_provider_factory(cfg: RunConfig, storage: TransitionStorage, run_dir: Path) -> StrengthProvider:
    """The causal module as ERCI/PERCI's strength provider."""
    try:
        from erci.causal.provider import make_provider
    except ImportError as exc:
        raise ConfigError(f"invalid config key 'buffer': buffer={cfg.buffer.name} needs the causal module "
                          f"(erci.causal), which could not be imported: {exc}") from exc
    return make_provider(cfg, storage, run_dir)


def _versions(env_id: str) -> dict[str, str]:
    import gymnasium

    out = {"python": platform.python_version(), "torch": str(torch.__version__), "numpy": np.__version__,
           "gymnasium": gymnasium.__version__, "env_id": env_id}
    for mod in ("highway_env", "mujoco"):
        with contextlib.suppress(ImportError, AttributeError):
            out[mod] = str(__import__(mod).__version__)
    return out


def train(cfg: RunConfig, run_dir: Path | None = None,
          provider_factory: ProviderFactory | None = None) -> Path:
    """Train one run to its episode budget (resuming if a checkpoint exists); return its directory.

    The run directory is locked for the whole call (:class:`RunLocked` if another process
    trains it). Results made with a different config, finished or not, are refused naming
    the keys that differ, unless ``cfg.overwrite`` asks to delete them and retrain."""
    run_dir = Path(run_dir) if run_dir is not None else run_directory(cfg)
    created = _first_missing(run_dir)
    with run_lock(run_dir):
        semantic = semantic_dict(cfg)
        if cfg.overwrite:
            _clear_run(run_dir)
        else:
            _check_same_config(run_dir, semantic)
        if is_finished(run_dir):
            log.info("run %s is already complete; nothing to do", run_dir)
            return run_dir
        with _run_log(run_dir):
            return _train(cfg, run_dir, provider_factory, created)


def _first_missing(path: Path) -> Path | None:
    """The outermost directory of ``path`` (itself included) that does not exist yet."""
    missing = None
    for p in (path, *path.parents):
        if p.exists():
            break
        missing = p
    return missing


def _clear_run(run_dir: Path) -> None:
    """Delete a run's results (``overwrite=true``), keeping its lock."""
    removed = [n for n in RUN_FILES if (run_dir / n).exists()]
    for name in removed:
        (run_dir / name).unlink()
    for name in RUN_DIRS:
        if (run_dir / name).is_dir():
            shutil.rmtree(run_dir / name)
            removed.append(name + "/")
    if removed:
        log.warning("overwrite=true: deleted %s from %s", ", ".join(removed), run_dir)


@contextlib.contextmanager
def _run_log(run_dir: Path) -> Iterator[None]:
    """Append this process's log records to ``<run_dir>/train.log`` while it trains the run
    (Hydra's own log sits under <results_dir>/.hydra/, apart from the run)."""
    handler = logging.FileHandler(run_dir / TRAIN_LOG, delay=True)
    handler.setFormatter(logging.Formatter("[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"))
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        yield
    finally:
        root.removeHandler(handler)
        handler.close()


def _train(cfg: RunConfig, run_dir: Path, provider_factory: ProviderFactory | None,
           created: Path | None) -> Path:
    """The training loop of a locked run directory whose config was checked."""
    device = resolve_device(cfg.device)
    # From the config alone, never inherited from the calling process or the machine's load:
    # the thread count decides the run's float results (erci/run/numerics.py).
    threads = numerics.pin_threads(cfg)
    if cfg.env.async_step:
        log.info("env.async_step: torch uses %d threads, one core is left to the environment worker", threads)
    random.seed(cfg.seed)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)

    env = make_env(cfg.env)
    env_id = env.spec.id if env.spec is not None else cfg.env.id
    episode_limit = cfg.env.max_episode_steps or (env.spec.max_episode_steps if env.spec is not None else None)
    spec = env_spec(env, env_id)
    stepper: SubprocessEnv | None = None
    if cfg.env.async_step:
        env.close()
        env = stepper = SubprocessEnv(cfg.env)
    agent = TD3Agent(spec.obs_dim, spec.act_dim, cfg.algo, device)
    storage = TransitionStorage(cfg.buffer.capacity, spec.obs_dim, spec.act_dim)
    provider = None
    b = cfg.buffer
    # the warm-up control has fixed weights: no causal analysis runs
    warmup = cfg.env.learning_starts if b.strengths == "warmup" else None
    if b.name in ("erci", "perci") and warmup is None:
        provider = (provider_factory or default_provider_factory)(cfg, storage, run_dir)
    sampler = make_sampler(b.name, b.capacity, alpha=b.alpha, beta_start=b.beta_start, beta_end=b.beta_end,
                           priority_eps=b.priority_eps, eta=b.eta, temperature=b.temperature,
                           temp_capacity=b.temp_capacity, importance_sampling=b.importance_sampling,
                           signed_strength=b.signed_strength, provider=provider, weight_scope=b.weight_scope,
                           temp_start=0 if b.analyse_warmup else cfg.env.learning_starts,
                           stratified=b.stratified, perci_mix=b.perci_mix, warmup_weights=warmup)
    buffer = ReplayBuffer(storage, sampler, device)
    total_episodes = n_episodes(cfg)
    starts = cfg.env.learning_starts
    if provider is not None:
        _warn_if_temp_never_fills(cfg, episode_limit, total_episodes)
    semantic = semantic_dict(cfg)
    counters = _restore(run_dir, semantic, agent, buffer, rng)
    if provider is not None and hasattr(provider, "resume"):
        provider.resume(getattr(sampler, "n_analyses", 0))
    wandb_run = _wandb(cfg, run_dir, semantic, created)
    (run_dir / CONFIG).write_text(OmegaConf.to_yaml(OmegaConf.create(
        {"config": semantic, "run_dir": recorded_run_dir(cfg, run_dir), "episodes": total_episodes,
         "learning_starts": starts, "versions": _versions(env_id),
         "provenance": provenance.collect(cfg, device)})))

    episodes = EpisodeLog(run_dir / EPISODES, keep_rows=counters.episode)
    recent: deque[float] = deque(maxlen=10)
    for _, row in zip(range(counters.episode), read_rows(run_dir / EPISODES)[1], strict=False):
        recent.append(float(row[2]))
    bar = _progress(cfg, total_episodes, counters.episode)
    start = time.perf_counter() - counters.elapsed
    noise = cfg.algo.exploration_noise
    try:
        with preemption.stop_requests() as stop:
            while counters.episode < total_episodes:
                if stop.signum is not None:  # a signal during setup: nothing new to save
                    raise Preempted(stop.signum)
                ep = counters.episode
                sampler.set_progress(ep, total_episodes)
                obs, _ = env.reset(seed=episode_seed(cfg.seed, ep))
                ep_return, ep_len, done = 0.0, 0, False
                critic_losses: list[float] = []
                actor_losses: list[float] = []
                while not done:
                    if counters.total_steps < starts:
                        action = rng.uniform(-1.0, 1.0, spec.act_dim).astype(np.float32)
                    else:
                        action = agent.act(obs)
                        action = np.clip(action + noise * rng.standard_normal(spec.act_dim), -1.0, 1.0)
                        action = action.astype(np.float32)
                    # With env.async_step the worker computes the step while this process
                    # runs the gradient steps; a batch that draws the step's own slot waits
                    # for it first, so the result equals the sequential order (tested).
                    learn = counters.total_steps + 1 >= starts
                    slot = buffer.begin_add() if stepper is not None and learn else None
                    result = None
                    if slot is None:
                        result = env.step(action)
                        buffer.add(obs, action, float(result[1]), result[0], bool(result[2]), ep, ep_len)
                    else:
                        stepper.step_async(action)
                    counters.total_steps += 1
                    if learn:
                        for _ in range(cfg.algo.gradient_steps):
                            indices, weights = buffer.draw(cfg.algo.batch_size, rng)
                            if result is None and slot in indices:
                                result = _finish_step(stepper, buffer, obs, action, ep, ep_len)
                            batch = buffer.batch(indices, weights)
                            info = agent.update(batch)
                            buffer.update_priorities(batch.indices, info.td_abs)
                            critic_losses.append(info.critic_loss)
                            if info.actor_loss is not None:
                                actor_losses.append(info.actor_loss)
                    if result is None:
                        result = _finish_step(stepper, buffer, obs, action, ep, ep_len)
                    next_obs, reward, terminated, truncated = result[:4]
                    obs = next_obs
                    ep_return += float(reward)
                    ep_len += 1
                    done = bool(terminated or truncated)
                counters.episode += 1
                counters.elapsed = time.perf_counter() - start
                recent.append(ep_return)
                row = {"episode": ep, "env_steps": counters.total_steps, "return": ep_return,
                       "length": ep_len, "wall_time": round(counters.elapsed, 3),
                       "critic_loss": float(np.mean(critic_losses)) if critic_losses else None,
                       "actor_loss": float(np.mean(actor_losses)) if actor_losses else None,
                       **sampler.stats(storage.size)}
                episodes.append(row)
                if wandb_run is not None:
                    wandb_run.log({k: v for k, v in row.items() if v is not None}, step=counters.total_steps)
                bar.update(1)
                bar.set_postfix(ma10=f"{np.mean(recent):.2f}",
                                sps=f"{counters.total_steps / max(counters.elapsed, 1e-9):.0f}")
                if stop.signum is not None or counters.episode % cfg.profile.checkpoint_every == 0:
                    _save(run_dir, semantic, agent, buffer, rng, counters)
                if stop.signum is not None:
                    raise Preempted(stop.signum)
    finally:
        bar.close()
        episodes.close()
        env.close()
        if wandb_run is not None:
            wandb_run.finish()

    torch.save({"actor": agent.actor.state_dict(), "critics": agent.critics.state_dict()},
               run_dir / FINAL_MODEL)
    summary = {"episodes": counters.episode, "env_steps": counters.total_steps,
               "wall_time": round(counters.elapsed, 3), "last10_return": float(np.mean(recent)),
               # what the updates ran with at the end, to check that nothing changed torch_threads
               "torch_threads": torch.get_num_threads()}
    (run_dir / SUMMARY).write_text(json.dumps(summary, indent=2))
    (run_dir / CHECKPOINT).unlink(missing_ok=True)
    log.info("finished %s: %s", run_dir, summary)
    return run_dir


def _warn_if_temp_never_fills(cfg: RunConfig, limit: int | None, episodes: int) -> None:
    """Warn when the temporary buffer cannot fill within the run: no causal analysis would
    run and ERCI/PERCI would train as uniform replay / PER with a curriculum."""
    if not limit:
        return  # no episode-length limit known: the number of transitions is not bounded
    skipped = 0 if cfg.buffer.analyse_warmup else cfg.env.learning_starts
    most = episodes * int(limit) - skipped
    if cfg.buffer.temp_capacity > most:
        log.warning("buffer.temp_capacity=%d can never fill: the run collects at most %d transitions "
                    "(%d episodes of at most %d steps%s), so no causal analysis will run and the replay stays "
                    "uniform", cfg.buffer.temp_capacity, most, episodes, int(limit),
                    f", less the {skipped} warm-up transitions" if skipped else "")


def _finish_step(stepper: SubprocessEnv, buffer: ReplayBuffer, obs: np.ndarray, action: np.ndarray,
                 ep: int, ep_len: int) -> tuple:
    """Wait for the worker's step and store it in the slot announced for it."""
    result = stepper.step_wait()
    buffer.finish_add(obs, action, float(result[1]), result[0], bool(result[2]), ep, ep_len)
    return result


def _save(run_dir: Path, semantic: dict, agent: TD3Agent, buffer: ReplayBuffer,
          rng: np.random.Generator, counters: Counters) -> None:
    ckpt.save(run_dir / CHECKPOINT, {
        "config": json.dumps(semantic, sort_keys=True),
        "agent": agent.state_dict(),
        "replay": buffer.state_dict(),
        "rng": ckpt.rng_state(rng),
        "counters": {"episode": counters.episode, "total_steps": counters.total_steps,
                     "elapsed": counters.elapsed},
    })


def _restore(run_dir: Path, semantic: dict, agent: TD3Agent, buffer: ReplayBuffer,
             rng: np.random.Generator) -> Counters:
    """Load the run's checkpoint if there is one; refuse one made with another config."""
    path = run_dir / CHECKPOINT
    if not path.exists():
        _, rows = read_rows(run_dir / EPISODES)
        if rows:
            _check_same_config(run_dir, semantic)
            log.warning("%s has %d episodes but no checkpoint (killed before the first one): "
                        "restarting from episode 0; the seeded run regenerates the same episodes",
                        run_dir, len(rows))
        return Counters()
    state = ckpt.load(path)
    diffs = config_diff(json.loads(state["config"]), semantic)
    if diffs:
        raise ckpt.CheckpointError(f"checkpoint {path} was made with a different config: "
                                   + "; ".join(diffs) + ". " + RETRAIN_HINT)
    try:
        agent.load_state_dict(state["agent"])
        buffer.load_state_dict(state["replay"])
        ckpt.restore_rng(rng, state["rng"])
    except (KeyError, RuntimeError, ValueError) as exc:
        raise ckpt.CheckpointError(f"checkpoint {path} does not match this run: {exc}") from exc
    c = state["counters"]
    log.info("resuming %s from episode %d", run_dir, c["episode"])
    return Counters(int(c["episode"]), int(c["total_steps"]), float(c["elapsed"]))


def _check_same_config(run_dir: Path, semantic: dict) -> None:
    """Refuse a run directory whose recorded config (finished, checkpointed or partial
    results alike) differs from this one's, naming the keys."""
    diffs = recorded_config_diff(run_dir, semantic)
    if diffs is None:
        if is_finished(run_dir):
            raise ckpt.CheckpointError(f"{run_dir} holds finished results but no config.yaml to check them "
                                       "against. " + RETRAIN_HINT)
        return
    if diffs:
        raise ckpt.CheckpointError(f"{run_dir} holds results of a different config: " + "; ".join(diffs)
                                   + ". " + RETRAIN_HINT)


def _progress(cfg: RunConfig, total: int, initial: int):
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="ep", dynamic_ncols=True,
                desc=f"{cfg.env.name} {cfg.algo.name}-{cfg.buffer.name} s{cfg.seed}",
                disable=not cfg.logging.progress_bar, file=sys.stderr)


def _wandb(cfg: RunConfig, run_dir: Path, semantic: dict, created: Path | None):
    """Start the run's wandb run before the run writes any file, and undo what a failed
    start created (its wandb/ folder; the directories this call made, ``created`` and below)."""
    if not cfg.logging.wandb:
        return None
    try:
        import wandb
    except ImportError as exc:
        raise ConfigError("invalid config key 'logging.wandb': wandb is not installed "
                          "(pip install -e '.[wandb]')") from exc
    run_id = "-".join(run_dir.parts[-4:]).replace("_", "")
    had_wandb_dir = (run_dir / "wandb").exists()
    try:
        return wandb.init(project=cfg.logging.wandb_project, mode=cfg.logging.wandb_mode, dir=str(run_dir),
                          id=run_id, name=run_id, config=semantic, resume="allow")
    except Exception as exc:  # wandb raises its own error types for login, network and init failures
        if not had_wandb_dir:
            shutil.rmtree(run_dir / "wandb", ignore_errors=True)
        if created is not None:
            (run_dir / TRAIN_LOG).unlink(missing_ok=True)
            (run_dir / LOCK).unlink(missing_ok=True)
            for d in (run_dir, *run_dir.parents):
                with contextlib.suppress(OSError):  # not empty: something else lives there
                    d.rmdir()
                if d == created:
                    break
        raise ConfigError(f"invalid config key 'logging.wandb': wandb could not start "
                          f"({type(exc).__name__}: {exc})") from exc


def _in_multirun() -> bool:
    """Whether this process runs one job of a Hydra sweep (``-m``)."""
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    return HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN


class CellRefused(Exception):
    """A sweep cell that ``erci.train`` refused before training it: an invalid config, or a run
    directory holding results of another config. Raised instead of the single run's exit
    status 2, so that the sweep goes on with its other cells and names this one at its end."""

    sweep_outcome = "refused"  # how the sweep's summary names it (erci.sweep.progress)


def _refusal(exc: Exception) -> BaseException:
    """Say why a job's command is refused and return what ends it: exit status 2, or in a
    sweep a :class:`CellRefused` that ends only its cell."""
    print(f"error: {exc}", file=sys.stderr)
    if _in_multirun():
        # A SystemExit would abort the whole sweep (Hydra records only Exceptions as a failed
        # job; joblib kills the cells running beside it): this cell fails, the others train.
        return CellRefused(str(exc))
    return SystemExit(2)


def _end_of_sweep() -> bool:
    """Print the summary of the sweep this process launched if some of its cells did not
    complete (and the files changed under it, if any); whether it did."""
    from erci.sweep.progress import sweep_report

    report = sweep_report()
    if report is not None:
        print(report, file=sys.stderr, flush=True)
    return report is not None


# A refused command leaves nothing behind (issue 28). Hydra creates its output directory
# (<results_dir>/.hydra/<cell>/), opens the job's log there and writes its files before any of
# erci.train's code runs, and train() creates the run directory and its lock before some of
# its refusals. After a refusal the job removes what the command created, and only that.

HYDRA_FILES = ("config.yaml", "hydra.yaml", "overrides.yaml")  # what Hydra writes in output_subdir
SWEEP_DIRS_VAR = "ERCI_SWEEP_DIRS"  # the directories under the sweep's dir when it started
_SWEEP_DIRS_MAX = 64 * 1024  # characters; an environment variable must stay well under 128 KiB
# This process's job, as HydraFilesBefore saw it: its Hydra output directory ("out"), a shared
# flock on it ("fd"), its log files and their sizes at the job's start ("logs"); a single run's
# output directory before Hydra wrote into it ("created", "files", "yamls").
_JOB: dict[str, Any] = {}


def config_dir() -> Path:
    """The project's Hydra config directory, for ``hydra.main``: ``conf/`` beside the package in
    a source tree (a checkout, an editable install, a copy run with ``python -m``), else
    ``erci/conf/`` inside an installed wheel (pyproject.toml ships conf/ there)."""
    package = Path(__file__).resolve().parent
    for path in (package / "conf", package.parent / "conf"):
        if (path / "config.yaml").is_file():
            return path
    raise FileNotFoundError(f"erci's Hydra configs are neither in {package / 'conf'} nor in "
                            f"{package.parent / 'conf'}: reinstall erci (pip install .)")


def _check_device(name: str) -> None:
    """Refuse a device this machine does not have before anything is written (train() would
    create the run directory and its lock before it looks at the device)."""
    try:
        device = resolve_device(name)
    except RuntimeError as exc:  # torch's own parse error, e.g. cuda:x
        raise ConfigError(f"invalid config key 'device': {exc}") from None
    if device.type == "cuda" and device.index is not None and device.index >= torch.cuda.device_count():
        raise ConfigError(f"invalid config key 'device': {name} was requested but torch sees "
                          f"{torch.cuda.device_count()} GPU(s)")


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


class HydraFilesBefore(Callback):
    """Hydra callback (conf/config.yaml, listed first): notes what exists where Hydra is about
    to write a command's files, so that a refused command removes what it created and puts
    back what it overwrote (:func:`_leave_nothing`). A single run: the bytes of Hydra's files
    and which directories exist; a sweep (in the launching process): the directories under
    the sweep's directory, handed to its jobs in ``ERCI_SWEEP_DIRS``. Every job holds a shared
    flock on its output directory while it runs: a refused job clears it only when no other
    job uses it (two cells of a sweep that differ only in keys outside the directory's name)."""

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        from hydra.core.hydra_config import HydraConfig

        _release_job_dir()
        _JOB.clear()
        HydraConfig.instance().set_config(config)  # as run_job does: run.dir reads hydra:runtime.choices
        out = Path(str(OmegaConf.select(config, "hydra.run.dir"))).absolute()
        sub = config.hydra.output_subdir
        yamls = [] if sub is None else [out / str(sub) / name for name in HYDRA_FILES]
        _JOB.update(run_out=out, created=_first_missing(out),
                    files=set(out.iterdir()) if out.is_dir() else set(),
                    yamls={p: p.read_bytes() if p.is_file() else None for p in yamls})

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        os.environ.pop(SWEEP_DIRS_VAR, None)
        root = Path(str(OmegaConf.select(config, "hydra.sweep.dir"))).absolute()
        dirs = _dirs_under(root) if root.is_dir() else []
        if dirs is not None:  # else unknown (too many): a refused cell leaves Hydra's files
            # set before any job exists, so that every job inherits it
            os.environ[SWEEP_DIRS_VAR] = json.dumps({"root": str(root), "existed": root.is_dir(), "dirs": dirs})

    def on_job_start(self, config: DictConfig, **kwargs: Any) -> None:
        _release_job_dir()
        out = Path(str(config.hydra.runtime.output_dir)).absolute()
        fd = _share_job_dir(out)
        if fd is not None:
            _JOB["fd"] = fd
            # Hydra opened this job's log and wrote its files before this callback: a refused
            # job of the same directory that cleared it meanwhile removed them.
            _reopen_removed_logs(out)
            _rewrite_removed_hydra_files(config, out)
        _JOB.update(out=out, logs=_job_logs(out))

    def on_job_end(self, config: DictConfig, job_return: Any, **kwargs: Any) -> None:
        _release_job_dir()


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


def _rewrite_removed_hydra_files(config: DictConfig, out: Path) -> None:
    """Write again those of Hydra's files for this job (``output_subdir``) that are gone, as
    Hydra's run_job writes them: the task config, the Hydra config, the task's overrides."""
    import copy

    from hydra.core.hydra_config import HydraConfig
    from hydra.core.utils import _save_config
    from omegaconf import open_dict, read_write

    sub = config.hydra.output_subdir
    if sub is None:
        return
    first = out / str(sub)
    missing = [name for name in HYDRA_FILES if not (first / name).is_file()]
    if not missing:
        return
    task_cfg = copy.deepcopy(config)
    with read_write(task_cfg), open_dict(task_cfg):
        del task_cfg["hydra"]
    contents = {"config.yaml": task_cfg, "hydra.yaml": copy.deepcopy(HydraConfig.instance().cfg),
                "overrides.yaml": config.hydra.overrides.task}
    for name in missing:
        _save_config(contents[name], name, first)


def _release_job_dir() -> None:
    """Close this process's flock on its last job's output directory."""
    fd = _JOB.pop("fd", None)
    if fd is not None:
        os.close(fd)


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


def _sole_user() -> bool:
    """Whether no other job uses this job's output directory (an exclusive flock on it)."""
    try:
        fcntl.flock(_JOB["fd"], fcntl.LOCK_EX | fcntl.LOCK_NB)
    except (KeyError, OSError):  # held by another job (BlockingIOError), or no flock here
        return False
    return True


def _leave_nothing() -> None:
    """After a refusal, undo what Hydra wrote for this command: a single run puts back the
    bytes of Hydra's files it overwrote and removes the files and directories it created; a
    sweep's cell removes its Hydra directory if the sweep created it. Either only while no
    other job uses the directory; a directory that existed before the sweep is left as it is
    (with this sweep's Hydra files in it)."""
    from hydra.core.hydra_config import HydraConfig

    if "out" not in _JOB or not HydraConfig.initialized():
        return  # HydraFilesBefore is not configured: nothing is known of what was there
    hc = HydraConfig.get()
    out: Path = _JOB["out"]
    logs: dict[Path, int] = _JOB["logs"]
    first = out / str(hc.output_subdir) if hc.output_subdir is not None else out
    if not _in_multirun():
        if _JOB.get("run_out") != out:
            return
        for path, data in _JOB["yamls"].items():  # the previous command's files, byte for byte
            if data is not None and (not path.is_file() or path.read_bytes() != data):
                path.write_bytes(data)
        if not _sole_user():
            return
        _close_job_logs(logs)
        for path in [*logs, *_JOB["yamls"]]:
            if path not in _JOB["files"] and _JOB["yamls"].get(path) is None:
                path.unlink(missing_ok=True)
        if _JOB["created"] is not None:
            _remove_empty_dirs(first, _JOB["created"])
        return
    created = _created_in_sweep(out)
    if created is None or not _sole_user():
        return
    # Hydra's files only if they are this cell's (the overrides Hydra wrote for it), its log
    # only if the job found it empty (an earlier cell of this sweep in this directory logged).
    overrides = first / "overrides.yaml"
    if overrides.is_file() and overrides.read_text() == OmegaConf.to_yaml(hc.overrides.task):
        for name in HYDRA_FILES:
            (first / name).unlink(missing_ok=True)
    _close_job_logs(logs)
    for path, size in logs.items():
        if size == 0:
            path.unlink(missing_ok=True)
    _remove_empty_dirs(first, created)


def _created_in_sweep(out: Path) -> Path | None:
    """The outermost directory of this job's output directory that did not exist when its
    sweep started (from ``ERCI_SWEEP_DIRS``); None if it existed or nothing is known."""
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


def _run_dir_before(run_dir: Path) -> tuple[Path | None, set[str] | None]:
    """What a refusal inside :func:`train` may have to undo: the outermost directory of the run
    directory that does not exist yet, and the names in the run directory if it exists."""
    created = _first_missing(run_dir)
    return created, set(os.listdir(run_dir)) if created is None and run_dir.is_dir() else None


def _undo_run_dir(run_dir: Path, created: Path | None, names: set[str] | None) -> None:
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


def _hydra_main() -> None:
    """``python -m erci.train`` and ``erci-train``: Hydra's command line around :func:`train`;
    a refusal exits with status 2 (a sweep's cell: that cell fails) and leaves nothing behind."""
    import hydra
    from hydra.utils import get_original_cwd

    from erci.sweep.progress import TreeChanged

    @hydra.main(version_base="1.3", config_path=str(config_dir()), config_name="config")
    def main(raw: DictConfig) -> None:
        preemption.install()  # from the first line: a signal during setup is not lost
        try:
            cfg = load_config(raw)
            _check_device(cfg.device)
        except ConfigError as exc:
            _leave_nothing()
            raise _refusal(exc) from None
        from hydra.core.hydra_config import HydraConfig

        for warning in unused_keys(cfg, list(HydraConfig.get().overrides.task)):
            log.warning("%s: ignored", warning)
        run_dir = run_directory(cfg)
        if not run_dir.is_absolute():
            run_dir = Path(get_original_cwd()) / run_dir
        before = _run_dir_before(run_dir)
        try:
            out = train(cfg, run_dir)
        except (ConfigError, ckpt.CheckpointError) as exc:
            _undo_run_dir(run_dir, *before)
            _leave_nothing()
            raise _refusal(exc) from None
        except RunLocked as exc:
            _leave_nothing()
            print(f"error: {exc}", file=sys.stderr)
            if _in_multirun():
                # As for a refused cell: this one is left to the process that holds it, the
                # others still train, and the sweep names it at its end.
                raise RunLocked(f"cell left to the process that trains it: {exc}") from None
            raise SystemExit(LOCKED_EXIT) from None
        except Preempted as exc:
            saved = "checkpoint saved in" if (run_dir / CHECKPOINT).exists() else "nothing to save yet in"
            preemption.stop(exc.signum, f"{exc}: {saved} {run_dir}")
        except Exception:
            if _in_multirun():
                # Hydra re-raises only the sweep's first failed cell at its end: every failed
                # cell's traceback goes to its own log (<results_dir>/.hydra/<cell>/train.log).
                log.exception("cell %s failed", run_dir)
            raise
        print(f"results: {out / 'episodes.csv'}")

    bad = unknown_override(sys.argv[1:])
    if bad is not None:  # before Hydra: its advice to append with + would hide the typo
        print(f"error: {bad}", file=sys.stderr)
        raise SystemExit(2)
    try:
        main()
    except TreeChanged:
        # the job that saw the change said so; the summary names the files once more
        _end_of_sweep()
        raise SystemExit(1) from None
    except BaseException:
        _end_of_sweep()
        raise
    if _end_of_sweep():  # a launcher that returned without raising for its failed cells
        raise SystemExit(1)


def cli() -> None:
    """The ``erci-train`` console script (pyproject.toml): the same as ``python -m erci.train``."""
    _hydra_main()


if __name__ == "__main__":
    # One module object for `python -m erci.train` and `erci-train`: Hydra imports the callback
    # above as erci.train.HydraFilesBefore, and the job must read the state it wrote there.
    from erci.train import cli as _cli

    _cli()
