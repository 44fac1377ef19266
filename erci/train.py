"""Training entry point: ``python -m erci.train algo=td3 buffer=erci env=racetrack seed=3``.

This is the one module that wires environment, agent, replay sampler and causal-strength
provider together. A run lives in a deterministic directory
(``results/raw/<profile>/<env>/<algo>-<buffer>/seed_<n>/``); running the same command
again resumes it from its last checkpoint, or does nothing if it is finished.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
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

import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

from erci.agents import TD3Agent
from erci.api.replay import build_replay, never_fills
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
from erci.replay import ReplayBuffer, StrengthProvider
from erci.run import checkpoint as ckpt
from erci.run import numerics, preemption, provenance
from erci.run.episodes import EpisodeLog, read_rows
from erci.run.layout import (
    CAUSAL_RECORDS,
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
from erci.sweep import hydra_job

log = logging.getLogger("erci.train")

RETRAIN_HINT = "Retrain it with overwrite=true (deletes its results), or use another results_dir."
# (config, storage, run_dir=) -> the run's strength provider, in place of the causal module (tests)
ProviderFactory = Callable[..., StrengthProvider]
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
    created = hydra_job.first_missing(run_dir)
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
    b = cfg.buffer
    factory = None if provider_factory is None else functools.partial(provider_factory, cfg, run_dir=run_dir)
    replay = build_replay(b, cfg.causal, spec.obs_dim, spec.act_dim, learning_starts=cfg.env.learning_starts,
                          seed=cfg.seed, records_path=run_dir / CAUSAL_RECORDS, device=device,
                          provider_factory=factory)
    storage, sampler, buffer, provider = replay.storage, replay.sampler, replay.buffer, replay.provider
    total_episodes = n_episodes(cfg)
    starts = cfg.env.learning_starts
    if provider is not None and episode_limit:  # no limit known: the run's length is not bounded
        message = never_fills(b.temp_capacity, total_episodes, int(episode_limit), 0 if b.analyse_warmup else starts)
        if message is not None:
            log.warning("buffer.%s", message)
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
            hydra_job.JOB.undo()
            raise hydra_job.refusal(exc) from None
        from hydra.core.hydra_config import HydraConfig

        for warning in unused_keys(cfg, list(HydraConfig.get().overrides.task)):
            log.warning("%s: ignored", warning)
        run_dir = run_directory(cfg)
        if not run_dir.is_absolute():
            run_dir = Path(get_original_cwd()) / run_dir
        before = hydra_job.run_dir_before(run_dir)
        try:
            out = train(cfg, run_dir)
        except (ConfigError, ckpt.CheckpointError) as exc:
            hydra_job.undo_run_dir(run_dir, *before)
            hydra_job.JOB.undo()
            raise hydra_job.refusal(exc) from None
        except RunLocked as exc:
            hydra_job.JOB.undo()
            print(f"error: {exc}", file=sys.stderr)
            if hydra_job.in_multirun():
                # As for a refused cell: this one is left to the process that holds it, the
                # others still train, and the sweep names it at its end.
                raise RunLocked(f"cell left to the process that trains it: {exc}") from None
            raise SystemExit(LOCKED_EXIT) from None
        except Preempted as exc:
            saved = "checkpoint saved in" if (run_dir / CHECKPOINT).exists() else "nothing to save yet in"
            preemption.stop(exc.signum, f"{exc}: {saved} {run_dir}")
        except Exception:
            if hydra_job.in_multirun():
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
        hydra_job.end_of_sweep()
        raise SystemExit(1) from None
    except BaseException:
        hydra_job.end_of_sweep()
        raise
    if hydra_job.end_of_sweep():  # a launcher that returned without raising for its failed cells
        raise SystemExit(1)


def cli() -> None:
    """The ``erci-train`` console script (pyproject.toml): the same as ``python -m erci.train``."""
    _hydra_main()


if __name__ == "__main__":
    # One module object for `python -m erci.train` and `erci-train` (the task function Hydra's
    # launchers pickle is erci.train's, never __main__'s).
    from erci.train import cli as _cli

    _cli()
