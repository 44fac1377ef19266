"""The command line (issues 28 and 30): ``erci-train --help`` says what a user chooses and
where to read on; a refused command leaves nothing behind; the wheel ships the configs and
the console scripts, and an installed (not editable) erci trains. Real subprocesses of
``python -m erci.train``, real Hydra, real wheels."""

from __future__ import annotations

import importlib
import importlib.metadata
import json
import os
import re
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest
import torch
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from erci.run.lock import run_lock
from erci.sweep.progress import PROGRESS, read_state
from erci.train import config_dir, train
from tests.conftest import CONF, ROOT, run_cli, smoke_cfg

CELL = ["env=pendulum", "profile=smoke", "env.max_episode_steps=40", "env.learning_starts=20",
        "logging.progress_bar=false"]
RUNS = Path("smoke/pendulum/td3-uniform")
GROUPS = ("algo", "buffer", "env", "causal", "profile")
# a device this machine does not have: the case where there is no GPU
NO_DEVICE = "cuda" if not torch.cuda.is_available() else f"cuda:{torch.cuda.device_count()}"
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def tree(root: Path) -> dict[str, bytes | None]:
    """Every path under ``root`` (directories: None, files: their bytes)."""
    if not root.exists():
        return {}
    return {p.relative_to(root).as_posix(): None if p.is_dir() else p.read_bytes() for p in sorted(root.rglob("*"))}


# --- --help -----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def help_text() -> str:
    """``--help`` of a command with overrides (so that its "now" values can be checked)."""
    proc = run_cli(["buffer=erci", "env=pendulum", "profile=demo", "seed=3", "--help"], timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout


def section(text: str, title: str) -> list[str]:
    """The lines of the help's section whose title starts with ``title``."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"== {title}"))
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("== ")), len(lines))
    return lines[start + 1:end]


def test_help_is_short_and_not_the_config_dump(help_text: str):
    lines = help_text.rstrip("\n").splitlines()
    assert len(lines) <= 80, len(lines)
    assert max(len(line) for line in lines) <= 100
    assert "hidden_sizes" not in help_text and "== Config ==" not in help_text  # Hydra's default help
    assert "erci-train" in lines[0] and "python -m erci.train" in lines[0]


def test_help_describes_every_option_of_every_group(help_text: str):
    described: dict[str, dict[str, str]] = {}
    group = None
    for line in section(help_text, "Config groups")[1:]:
        m = re.match(r"^(\w+)?\s+(\w+)\s{2,}(\S.*)$", line)
        if not line.strip() or line.startswith(("+experiment=", "profile_env/")):
            continue
        assert m, f"not 'group option  description': {line!r}"
        group = m.group(1) or group
        described.setdefault(group, {})[m.group(2)] = m.group(3)
    for g in GROUPS:
        options = {p.stem for p in (CONF / g).glob("*.yaml")}
        assert set(described.get(g, {})) == options, (g, sorted(described.get(g, {})), sorted(options))
    assert set(described) == set(GROUPS)
    assert all(len(d) > 10 for opts in described.values() for d in opts.values())
    # the controls and the text's readings, as the issue asks
    assert described["buffer"]["erci_placebo"].startswith("control:")
    assert described["buffer"]["erci_flat"].startswith("control:")
    assert "Readings" in described["buffer"]["perci_text"]
    experiments = re.findall(r"^\+experiment=(\w+)\s", help_text, re.M)
    assert sorted(experiments) == sorted(p.stem for p in (CONF / "experiment").glob("*.yaml"))


def test_help_keys_exist_and_show_this_commands_values(help_text: str):
    GlobalHydra.instance().clear()
    overrides = ["buffer=erci", "env=pendulum", "profile=demo", "seed=3"]
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        raw = compose(config_name="config", overrides=overrides)
    keys = {}
    for line in section(help_text, "Keys"):
        m = re.match(r"^([a-z_.]+)=\S+\s{2,}(\S.*)$", line)
        if m:
            keys[m.group(1)] = m.group(2)
    assert len(keys) >= 15
    missing = object()
    for key in keys:
        assert OmegaConf.select(raw, key, default=missing) is not missing, f"--help names {key}, which is no key"
    assert {"seed", "device", "results_dir", "overwrite", "profile.episodes", "buffer.eta"} <= set(keys)
    # "now" is the composed value of this command: the overrides and the profile's defaults
    assert keys["seed"].endswith("now 3")
    assert keys["profile.episodes"].endswith("now 60")  # profile=demo
    assert keys["buffer.temp_capacity"].endswith("now 3000")  # demo's buffer.temp_capacity
    assert "now: algo=td3 buffer=erci env=pendulum causal=default profile=demo" in help_text


def test_help_says_how_to_sweep_and_which_docs_to_read(help_text: str):
    sweeps = "\n".join(section(help_text, "Sweeps"))
    assert "erci-train -m " in sweeps and "hydra/launcher=joblib" in sweeps and "hydra/launcher=slurm" in sweeps
    assert "python -m erci.sweep.progress" in sweeps
    docs = "\n".join(section(help_text, "Read more"))
    for page in ("docs/design.md", "docs/causal.md", "docs/runs.md", "docs/cluster.md", "docs/protocol.md"):
        assert page in docs and (ROOT / page).is_file(), page
    assert '"Readings"' in docs and re.search(r"^## Readings", (ROOT / "docs/causal.md").read_text(), re.M)


# --- a refused command leaves nothing behind --------------------------------------------------


def test_refused_commands_create_nothing(tmp_path: Path):
    """A new results_dir: not even it exists after an invalid value, a device this machine
    lacks (the run directory and its .lock were left), or a locked run (its Hydra files were)."""
    out = tmp_path / "res"
    for bad, key in (("algo.gamma=1.5", "'algo.gamma'"), (f"device={NO_DEVICE}", "'device'")):
        proc = run_cli([*CELL, bad, f"results_dir={out}"], timeout=120)
        assert proc.returncode == 2 and f"invalid config key {key}" in proc.stderr, proc.stderr[-2000:]
        assert not out.exists(), sorted(tree(tmp_path))
    with run_lock(out / RUNS / "seed_0"):
        proc = run_cli([*CELL, f"results_dir={out}"], timeout=120)
    assert proc.returncode == 75 and "is being trained by another process" in proc.stderr
    assert sorted(tree(out)) == ["smoke", "smoke/pendulum", "smoke/pendulum/td3-uniform",
                                 "smoke/pendulum/td3-uniform/seed_0", "smoke/pendulum/td3-uniform/seed_0/.lock"]


def test_refused_commands_leave_a_finished_run_byte_for_byte(tmp_path: Path):
    """Over a finished run whose directory is as committed (no .lock): a refused command
    rewrote Hydra's files of the run's command and created the run's .lock."""
    out = tmp_path / "res"
    proc = run_cli([*CELL, f"results_dir={out}"], timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    (out / RUNS / "seed_0" / ".lock").unlink()
    before = tree(out)
    assert "smoke/pendulum/td3-uniform/seed_0/summary.json" in before
    assert ".hydra/smoke/pendulum/td3-uniform/seed_0/overrides.yaml" in before
    for bad, message in (("algo.gamma=1.5", "invalid config key 'algo.gamma'"),
                         (f"device={NO_DEVICE}", "invalid config key 'device'"),
                         ("algo.batch_size=32", "holds results of a different config: algo.batch_size")):
        proc = run_cli([*CELL, bad, f"results_dir={out}"], timeout=120)
        assert proc.returncode == 2 and message in proc.stderr, proc.stderr[-2000:]
        now = tree(out)
        assert sorted(now) == sorted(before), (bad, set(now) ^ set(before))
        assert [k for k in before if now[k] != before[k]] == [], bad


def test_a_refused_sweep_cell_removes_only_what_it_created(tmp_path: Path):
    """seed -1 (invalid) and seed 2 (finished with another batch size, as committed: no
    .lock) are refused, seed -2 too, whose Hydra directory existed before the sweep; seed 0
    trains. The sweep's records stay; the refused cells' new directories go."""
    out = tmp_path / "res"
    other = train(smoke_cfg(*CELL[2:], "seed=2", "algo.batch_size=32", tmp=out))
    (other / ".lock").unlink()
    kept = out / ".hydra" / RUNS / "seed_-2"
    kept.mkdir(parents=True)
    (kept / "note.txt").write_text("was here before the sweep\n")
    before = tree(out)
    proc = run_cli(["-m", *CELL, "seed=-1,0,2,-2", f"results_dir={out}"], timeout=400)
    assert proc.returncode == 1, proc.stderr[-3000:]
    state = read_state(out / ".hydra" / PROGRESS)
    assert state.line().startswith("sweep: 4/4 cells finished (3 refused), 0 running"), state.line()
    assert (out / RUNS / "seed_0" / "summary.json").exists()
    assert (out / ".hydra" / RUNS / "seed_0" / "overrides.yaml").exists()  # a trained cell keeps Hydra's files
    assert (out / ".hydra" / "multirun.yaml").exists()
    assert not (out / ".hydra" / RUNS / "seed_-1").exists() and not (out / RUNS / "seed_-1").exists()
    assert not (out / ".hydra" / RUNS / "seed_2").exists()
    assert (kept / "note.txt").read_text() == "was here before the sweep\n"  # existed: left as it is
    now = tree(out)
    for path, data in before.items():  # the finished run refused: byte for byte, no .lock
        assert now.get(path, b"gone") == data, path
    new = {p for p in now if p not in before}
    assert {p for p in new if not p.startswith((".hydra/smoke/pendulum/td3-uniform/seed_-2/",
                                                 ".hydra/smoke/pendulum/td3-uniform/seed_0",
                                                 "smoke/pendulum/td3-uniform/seed_0"))} == \
        {".hydra/multirun.yaml", ".hydra/sweep_progress.jsonl"}


def test_a_refused_cell_leaves_the_hydra_files_of_a_cell_running_in_them(tmp_path: Path):
    """Two cells of one sweep that differ only in a key outside the directory names share
    one Hydra directory: the refused one (a device this machine lacks, refused at once) must
    not remove the files of the one training beside it (joblib)."""
    out = tmp_path / "res"
    proc = run_cli(["-m", *CELL, "profile.episodes=4", f"device=cpu,{NO_DEVICE}", f"results_dir={out}",
                    "hydra/launcher=joblib", "hydra.launcher.n_jobs=2"], timeout=400)
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert (out / RUNS / "seed_0" / "summary.json").exists()
    log = out / ".hydra" / RUNS / "seed_0" / "train.log"
    assert log.exists() and f"finished {out / RUNS / 'seed_0'}" in log.read_text()



def test_a_cell_whose_files_a_refused_cell_cleared_before_it_started_writes_them_again(tmp_path: Path):
    """The same two cells, with the race decided against the trained one: it waits (a test
    callback ahead of HydraFilesBefore) until the refused cell has removed the log and Hydra
    files of their shared directory. It must log to a train.log there and hold its own Hydra
    files when it ends."""
    out = tmp_path / "res"
    callbacks = ["~hydra.callbacks.hydra_files_before", "~hydra.callbacks.sweep_progress",
                 "+hydra.callbacks.wait._target_=tests.callbacks.WaitForSiblingsClear",
                 "+hydra.callbacks.wait.wait_device=cpu",
                 "+hydra.callbacks.hydra_files_before._target_=erci.sweep.hydra_job.HydraFilesBefore",
                 "+hydra.callbacks.sweep_progress._target_=erci.sweep.progress.SweepProgress"]
    proc = run_cli(["-m", *CELL, "profile.episodes=4", f"device=cpu,{NO_DEVICE}", f"results_dir={out}",
                    "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", *callbacks], timeout=400)
    assert proc.returncode == 1, proc.stderr[-3000:]
    assert (out / RUNS / "seed_0" / "summary.json").exists()
    job = out / ".hydra" / RUNS / "seed_0"
    assert f"finished {out / RUNS / 'seed_0'}" in (job / "train.log").read_text()
    # whoever wrote last, the overrides end as the trained cell's: the refused cell removes them
    # only when they are its own, and then the trained one writes its own again
    overrides = OmegaConf.load(job / "overrides.yaml")
    assert "device=cpu" in overrides and f"device={NO_DEVICE}" not in overrides
    # config.yaml may be either cell's (Hydra lets the later writer win, docs/runs.md)
    assert OmegaConf.load(job / "config.yaml").device in ("cpu", NO_DEVICE)
    assert OmegaConf.load(job / "hydra.yaml").hydra.job.name == "train"


# --- packaging ----------------------------------------------------------------------------------


def test_the_source_tree_finds_its_configs_beside_the_package():
    assert config_dir() == ROOT / "conf"


def test_pyproject_lists_every_package_and_ships_the_configs():
    st = PYPROJECT["tool"]["setuptools"]
    found = {".".join(p.parent.relative_to(ROOT).parts) for top in ("erci", "hydra_plugins")
             for p in (ROOT / top).rglob("*.py") if "__pycache__" not in p.parts}
    # hydra_plugins, a namespace package, too: without it an editable install's hydra_plugins
    # has no path of ours, and Hydra does not find the SLURM launcher
    assert set(st["packages"]) == found | {"erci.conf", "hydra_plugins"}
    assert st["package-dir"] == {"erci.conf": "conf"}
    assert st["package-data"]["erci.conf"] == ["*.yaml", "**/*.yaml"]


def test_hydra_finds_the_slurm_launcher_plugin_in_this_install():
    from hydra.core.plugins import Plugins
    from hydra.plugins.launcher import Launcher

    assert "hydra_plugins.erci_launcher.slurm_launcher" in {p.__module__ for p in Plugins.instance().discover(Launcher)}


def test_console_scripts_are_the_modules_commands():
    scripts = PYPROJECT["project"]["scripts"]
    assert scripts["erci-train"] == "erci.train:cli"
    assert {"erci-explain", "erci-tables", "erci-verdict", "erci-plots", "erci-compare"} <= set(scripts)
    for name, target in scripts.items():
        module, _, attr = target.partition(":")
        assert callable(getattr(importlib.import_module(module), attr)), name


def test_stable_baselines3_is_in_dev_while_a_test_imports_it():
    """bench: what scripts/bench_*.py need beyond dev-less installs; dev keeps it as long as a
    test imports it (tests/test_library.py trains SB3's TD3 through the ERCI buffer)."""
    extras = PYPROJECT["project"]["optional-dependencies"]
    assert any(d.startswith("stable-baselines3") for d in extras["bench"])
    imported = any(re.search(r"^\s*(from|import) stable_baselines3", p.read_text(), re.M)
                   for p in (ROOT / "tests").glob("*.py"))
    assert any(d.startswith("stable-baselines3") for d in extras["dev"]) == imported


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from scripts.build_wheel import build_wheel

    setuptools = tuple(int(x) for x in importlib.metadata.version("setuptools").split(".")[:2])
    if setuptools < (77, 0):
        pytest.skip(f"pyproject.toml's build needs setuptools>=77, this environment has {setuptools}")
    return build_wheel(tmp_path_factory.mktemp("wheel"))  # scripts/build_wheel.py: make wheel


def test_the_wheel_holds_the_configs_the_plugin_and_the_scripts(wheel: Path):
    names = set(zipfile.ZipFile(wheel).namelist())
    yamls = {f"erci/conf/{p.relative_to(CONF).as_posix()}" for p in CONF.rglob("*.yaml")}
    assert yamls and yamls <= names, sorted(yamls - names)
    assert "erci/conf/hydra/help/erci.yaml" in names and "erci/conf/hydra/launcher/slurm.yaml" in names
    code = {p.relative_to(ROOT).as_posix() for top in ("erci", "hydra_plugins") for p in (ROOT / top).rglob("*.py")
            if "__pycache__" not in p.parts}
    assert code <= names, sorted(code - names)
    assert "erci/data/paper_table1.csv" in names
    assert not any(n.startswith(("conf/", "tests/", "scripts/")) for n in names)
    info = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
    entry_points = zipfile.ZipFile(wheel).read(info).decode()
    assert "erci-train = erci.train:cli" in entry_points


def test_the_wheel_resolves_to_the_locked_set_from_outside_the_tree(wheel: Path, tmp_path: Path):
    """``pip install erci-*.whl -c requirements.lock`` (docs/runs.md, "Installing"), resolved
    from scratch (--ignore-installed, a dry run) from another directory: every package it
    would install is pinned in the lock at that version, and building the wheel left no
    build/ in the tree."""
    report = tmp_path / "report.json"
    proc = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--dry-run", "--ignore-installed",
                           "--report", str(report), "-c", str(ROOT / "requirements.lock"), f"{wheel}[sb3]"],
                          capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    lock = {}
    for line in (ROOT / "requirements.lock").read_text().splitlines():
        if "==" in line and not line.startswith("#"):
            name, version = line.split("==")
            lock[re.sub(r"[-_.]+", "-", name).lower()] = version.strip()
    resolved = {re.sub(r"[-_.]+", "-", i["metadata"]["name"]).lower(): i["metadata"]["version"]
                for i in json.loads(report.read_text())["install"]}
    assert "torch" in resolved and "stable-baselines3" in resolved
    unpinned = {n: v for n, v in resolved.items() if n != "erci" and lock.get(n) != v}
    assert unpinned == {}
    assert not (ROOT / "build").exists()


@pytest.mark.slow
def test_an_installed_wheel_trains_and_finds_its_configs_and_plugin(wheel: Path, tmp_path: Path):
    """A throwaway venv with the wheel installed (not editable), its dependencies those of
    this environment (a .pth line; the editable install's finder is not loaded from there):
    erci-train --help, a Pendulum run, and Hydra finds the SLURM launcher plugin."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=120)
    site = next((venv / "lib").glob("python3.*/site-packages"))
    deps = next(p for p in map(Path, sys.path) if p.name == "site-packages" and (p / "torch").is_dir())
    (site / "_erci_deps.pth").write_text(f"{deps}\n")
    py = venv / "bin" / "python"
    proc = subprocess.run([py, "-m", "pip", "install", "-q", "--no-deps", str(wheel)], capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    where = subprocess.run([py, "-c", "import erci.train as t; print(t.__file__); print(t.config_dir())"],
                           capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120)
    assert where.stdout.splitlines() == [str(site / "erci" / "train.py"), str(site / "erci" / "conf")], where.stderr
    script = venv / "bin" / "erci-train"
    helped = subprocess.run([script, "--help"], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120)
    assert helped.returncode == 0 and "== Config groups" in helped.stdout, helped.stderr[-2000:]
    out = tmp_path / "x"
    ran = subprocess.run([script, "profile=smoke", "env=pendulum", "profile.episodes=1", f"results_dir={out}",
                          "logging.progress_bar=false"], capture_output=True, text=True, cwd=tmp_path, env=env,
                         timeout=600)
    assert ran.returncode == 0, ran.stderr[-3000:]
    assert (out / RUNS / "seed_0" / "summary.json").exists()
    plugins = subprocess.run(
        [py, "-c", "from hydra.core.plugins import Plugins; from hydra.plugins.launcher import Launcher; "
                   "print([p.__module__ for p in Plugins.instance().discover(Launcher)])"],
        capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120)
    assert "hydra_plugins.erci_launcher.slurm_launcher" in plugins.stdout, plugins.stderr[-2000:]


def test_a_torn_hydra_file_counts_as_missing(tmp_path: Path):
    """Two cells of one output directory that start at once both write Hydra's files; a job
    writes again any of them that is gone or no longer YAML (erci.sweep.hydra_job)."""
    from erci.sweep.hydra_job import _unreadable

    good, torn = tmp_path / "hydra.yaml", tmp_path / "torn.yaml"
    good.write_text("hydra:\n  job:\n    name: train\n")
    torn.write_text("hydra:\n  job:\n    name: train\nverbose: false\nfalse\n  chdir: null\n")
    assert not _unreadable(good) and _unreadable(torn) and _unreadable(tmp_path / "gone.yaml")
