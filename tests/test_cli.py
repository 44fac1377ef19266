"""The command line (issue 30): ``erci-train --help`` says what a user chooses and where
to read on. Real subprocesses of ``python -m erci.train``, real Hydra."""

from __future__ import annotations

import re

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import OmegaConf

from tests.conftest import CONF, ROOT, run_cli

GROUPS = ("algo", "buffer", "env", "causal", "profile")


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
    assert "python -m erci.sweep_progress" in sweeps
    docs = "\n".join(section(help_text, "Read more"))
    for page in ("docs/design.md", "docs/causal.md", "docs/runs.md", "docs/cluster.md", "docs/protocol.md"):
        assert page in docs and (ROOT / page).is_file(), page
    assert '"Readings"' in docs and re.search(r"^## Readings", (ROOT / "docs/causal.md").read_text(), re.M)
