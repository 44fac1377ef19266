"""Invalid configurations fail before training with a message naming the key."""

from __future__ import annotations

import dataclasses
import re

import pytest
import yaml
from hydra.errors import ConfigCompositionException

from erci.config import CausalConfig, ConfigError, RunConfig
from tests.conftest import ROOT, compose_cfg, run_cli


def test_defaults_compose_and_validate():
    cfg = compose_cfg([])
    assert cfg.algo.name == "td3" and cfg.buffer.name == "uniform" and cfg.env.name == "reacher"
    assert cfg.profile.name == "quick"


def _default(f: dataclasses.Field) -> object:
    return f.default_factory() if f.default is dataclasses.MISSING else f.default


def test_yaml_defaults_are_the_schema_defaults():
    """A library user (CausalConfig(), RunConfig fields) and a CLI user (conf/) get the same
    defaults: every value the YAML states equals the dataclass default it restates."""
    causal = yaml.safe_load((ROOT / "conf" / "causal" / "default.yaml").read_text())
    fields = {f.name: _default(f) for f in dataclasses.fields(CausalConfig)}
    assert {k: v for k, v in causal.items() if fields.get(k, "<not a field>") != v} == {}
    top = yaml.safe_load((ROOT / "conf" / "config.yaml").read_text())
    scalars = {f.name: _default(f) for f in dataclasses.fields(RunConfig)
               if f.name in top and not isinstance(top[f.name], (dict, list))}
    assert scalars and {k: top[k] for k, v in scalars.items() if top[k] != v} == {}
    assert scalars["torch_threads"] == 1


@pytest.mark.parametrize("override,key", [
    ("algo.gamma=1.0", "algo.gamma"),
    ("algo.gamma=-0.1", "algo.gamma"),
    ("algo.tau=0", "algo.tau"),
    ("algo.batch_size=-4", "algo.batch_size"),
    ("buffer.capacity=-1", "buffer.capacity"),
    ("buffer.capacity=100", "algo.batch_size"),  # batch 256 larger than the buffer
    ("algo.actor_lr=0", "algo.actor_lr"),
    ("algo.hidden_sizes=[]", "algo.hidden_sizes"),
    ("algo.n_critics=3", "algo.n_critics"),
    ("algo.td_priority=median", "algo.td_priority"),
    ("profile.episodes=0", "profile.episodes"),
    ("profile.checkpoint_every=0", "profile.checkpoint_every"),
    ("env.learning_starts=-5", "env.learning_starts"),
    ("seed=-1", "seed"),
    ("device=tpu", "device"),
    ("algo.batch_size=abc", "algo.batch_size"),  # wrong type
    ("+algo.learning_rate=0.1", "algo.learning_rate"),  # unknown key
])
def test_invalid_values_name_their_key(override: str, key: str):
    # Type errors and unknown keys are caught by Hydra while composing (against the
    # registered schemas), range errors by erci.config.validate: both before training.
    with pytest.raises((ConfigError, ConfigCompositionException)) as err:
        compose_cfg([override])
    message = str(err.value) + str(err.value.__cause__ or "")
    assert key in message


@pytest.mark.parametrize("override,key", [
    ("buffer=erci buffer.temp_capacity=0", "buffer.temp_capacity"),
    ("buffer=erci buffer.capacity=1000 buffer.temp_capacity=5000", "buffer.temp_capacity"),
    ("buffer=per buffer.beta_start=1.5", "buffer.beta_start"),
    ("buffer=per buffer.alpha=-1", "buffer.alpha"),
    ("buffer=erci buffer.eta=2", "buffer.eta"),
    ("buffer=erci buffer.temperature=0", "buffer.temperature"),
    ("buffer=erci causal.ticc_admm=cvxpy", "causal.ticc_admm"),
    ("buffer=erci causal.dtw_impl=scipy", "causal.dtw_impl"),
])
def test_invalid_buffer_values(override: str, key: str):
    with pytest.raises(ConfigError) as err:
        compose_cfg(override.split())
    assert f"'{key}'" in str(err.value)


def test_cli_rejects_bad_value_before_training(tmp_path):
    proc = run_cli(["algo.gamma=1.5", f"results_dir={tmp_path}"], timeout=120)
    assert proc.returncode == 2
    assert "algo.gamma" in proc.stderr
    assert not any(tmp_path.rglob("episodes.csv"))


def test_cli_rejects_unknown_group_option(tmp_path):
    proc = run_cli(["env=moonlander", f"results_dir={tmp_path}"], timeout=120)
    assert proc.returncode != 0
    assert "env" in proc.stderr and "moonlander" in proc.stderr


def test_cli_rejects_unknown_env_id(tmp_path):
    proc = run_cli(["env=pendulum", "env.id=Nope-v9", "profile=smoke", f"results_dir={tmp_path}"], timeout=120)
    assert proc.returncode == 2
    assert "env.id" in proc.stderr and "Nope-v9" in proc.stderr


def _snapshot(root) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_rejected_command_writes_nothing_into_run_directories(tmp_path):
    # A finished cell (as the committed reference holds them) and a cell that does not exist yet.
    cell = tmp_path / "smoke" / "pendulum" / "td3-uniform" / "seed_0"
    cell.mkdir(parents=True)
    (cell / "episodes.csv").write_text("episode,return\n0,-1.0\n")
    (cell / "summary.json").write_text("{}")
    before = _snapshot(cell)
    for seed in (0, 1):
        proc = run_cli(["env=pendulum", "profile=smoke", "algo.gamma=1.5", f"seed={seed}", f"results_dir={tmp_path}"],
                       timeout=120)
        assert proc.returncode == 2 and "algo.gamma" in proc.stderr
    assert _snapshot(cell) == before
    assert sorted(p.name for p in cell.iterdir()) == ["episodes.csv", "summary.json"]
    assert not (cell.parent / "seed_1").exists()


def test_help_lists_the_real_choices_only():
    proc = run_cli(["--help"], timeout=120)
    assert proc.returncode == 0, proc.stderr
    # conf/hydra/help/erci.yaml: "group  option  description", the group left out on the lines
    # after its first (tests/test_cli.py checks every group against conf/)
    groups: dict[str, list[str]] = {}
    group = None
    for line in proc.stdout.split("== Config groups", 1)[1].split("\n== ", 1)[0].splitlines()[2:]:
        if m := re.match(r"^(\w+)?\s+(\w+)\s{2,}\S", line):
            group = m.group(1) or group
            groups.setdefault(group, []).append(m.group(2))
    assert sorted(groups["algo"]) == ["ddpg", "td3"]
    assert sorted(groups["env"]) == ["highway", "humanoid", "intersection", "pendulum", "racetrack", "reacher"]
    assert "uniform" in groups["buffer"] and not any(o.startswith("base_") for g in groups.values() for o in g)
    assert groups["causal"] == ["default"]


@pytest.mark.parametrize("override", ["env=base_env", "algo=base_algo", "buffer=base_buffer", "causal=base_causal"])
def test_schema_entries_cannot_be_selected(override: str):
    with pytest.raises(ConfigCompositionException) as err:
        compose_cfg([override])
    group, option = override.split("=")
    assert f"Could not find '{group}/{option}'" in str(err.value)


def test_cli_refuses_the_env_schema(tmp_path):
    # env=base_env used to start a 100-episode Pendulum run
    proc = run_cli(["env=base_env", "profile=smoke", f"results_dir={tmp_path}"], timeout=120)
    assert proc.returncode != 0 and "env/base_env" in proc.stderr
    assert not tmp_path.exists() or not any(tmp_path.rglob("episodes.csv"))


def test_a_misspelled_key_names_the_closest_valid_one_and_leaves_nothing(tmp_path):
    proc = run_cli(["algo.lr_actorr=1e-3", "profile=smoke", f"results_dir={tmp_path}"], cwd=tmp_path, timeout=120)
    assert proc.returncode == 2
    assert "invalid config key 'algo.lr_actorr': no such key; did you mean 'algo.actor_lr'?" in proc.stderr
    assert "To append to your config use +" not in proc.stderr  # Hydra never got to it
    assert list(tmp_path.iterdir()) == []  # no run directory, no Hydra outputs


@pytest.mark.parametrize("typo,hint", [("sed=3", "seed"), ("buffer.tmp_capacity=5", "buffer.temp_capacity"),
                                       ("profile.episode=3", "profile.episodes"), ("causal.ticc_cluster=3",
                                                                                   "causal.ticc_clusters")])
def test_closest_key(typo, hint):
    from erci.config import unknown_override

    assert f"did you mean '{hint}'?" in unknown_override([typo])


def test_every_key_the_configs_set_is_known():
    """No config file of conf/ sets a key the check would call misspelled."""
    import yaml

    from erci.config import unknown_override

    for path in (ROOT / "conf").rglob("*.yaml"):
        data = yaml.safe_load(path.read_text()) or {}
        group = path.parent.name if path.parent.name in ("algo", "buffer", "env", "profile", "causal") else None
        data = {group: data} if group and "# @package _global_" not in path.read_text() else data
        for top, value in data.items():
            if top in ("defaults", "hydra") or not isinstance(value, dict):
                continue
            for key in value:
                if key != "defaults":
                    assert unknown_override([f"{top}.{key}=1"]) is None, (path, f"{top}.{key}")
    assert unknown_override(["algo=td3", "env.kwargs.frame_skip=2", "+experiment=table1", "hydra/launcher=joblib",
                             "seed=0,1", "env.highway_config.lanes_count=3"]) is None


def test_keys_the_selected_option_ignores_are_warned_about():
    from erci.config import unused_keys

    cfg = compose_cfg(["buffer=uniform"])
    warned = unused_keys(cfg, ["buffer.alpha=0.7", "buffer.eta=0.9", "causal.ticc_clusters=4", "algo.tau=0.01"])
    assert [w.split()[0] for w in warned] == ["buffer.alpha", "buffer.eta", "causal.ticc_clusters"]
    assert unused_keys(compose_cfg(["buffer=perci"]), ["buffer.alpha=0.7", "buffer.eta=0.9"]) == []
