"""Each run records what decides its float results beyond library versions."""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import torch
import yaml

from erci.run import provenance, signature
from erci.run.numerics import resolve_threads
from erci.train import train
from tests.conftest import ROOT, load_script, smoke_cfg


def _cpuinfo_model() -> str | None:
    path = Path("/proc/cpuinfo")
    if not path.exists():
        return None
    return next((line.split(":", 1)[1].strip() for line in path.read_text().splitlines()
                 if line.startswith("model name")), None)


def test_run_config_records_cpu_libraries_threads_and_fast_paths(tmp_path):
    cfg = smoke_cfg("torch_threads=1", "algo.fused_adam=false", "profile.episodes=1", tmp=tmp_path)
    before = torch.get_num_threads()
    try:
        run_dir = train(cfg)
    finally:
        torch.set_num_threads(before)
    saved = yaml.safe_load((run_dir / "config.yaml").read_text())
    prov = saved["provenance"]
    assert prov["cpu"]["model_name"] == (_cpuinfo_model() or platform.processor() or platform.machine())
    assert prov["cpu"]["torch_capability"] == torch.backends.cpu.get_cpu_capability()
    assert prov["cpu"]["usable_cpus"] == provenance.usable_cpus()
    assert prov["libraries"]["torch"] == torch.__version__
    assert prov["threads"]["torch"] == 1  # the run's torch_threads, not this process's count
    assert prov["fast_paths"]["algo.fused_adam"] is False and prov["fast_paths"]["algo.batched_critics"] is True
    assert prov["device"]["type"] == "cpu"
    if torch.backends.mkl.is_available():
        assert prov["libraries"]["mkl"].startswith("Intel(R)") and prov["cpu"]["mkl_auto_branch"]
    if os.uname().sysname == "Linux":
        flags = set(Path("/proc/cpuinfo").read_text().split("flags", 1)[1].split("\n", 1)[0].split())
        assert set(prov["cpu"]["isa_flags"]) == {f for f in provenance.ISA_FLAGS if f in flags}
    # no machine path: the run directory relative to results_dir, the code tree not at all
    assert saved["run_dir"] == run_dir.resolve().relative_to(Path(cfg.results_dir).resolve()).as_posix()
    assert "root" not in prov["code"]
    text = (run_dir / "config.yaml").read_text()
    assert str(tmp_path) not in text and str(ROOT) not in text
    sig = signature.build_signature(prov, saved["versions"])
    assert sig["threads.torch"] == 1 and sig["versions.numpy"] == saved["versions"]["numpy"]


def test_mkl_reproducibility_mode_is_read_from_mkl():
    code = "import json; from erci.run import provenance; print(json.dumps(provenance.mkl_state()))"
    env = {k: v for k, v in os.environ.items() if k != "MKL_CBWR"}
    plain = json.loads(subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                                      text=True, check=True).stdout)
    if plain["version"] is None:  # a torch build without MKL
        return
    strict = json.loads(subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                                       check=True, env={**env, "MKL_CBWR": "AVX2,STRICT"}).stdout)
    vendor = provenance._cpuinfo().get("vendor_id")
    if vendor == "GenuineIntel":
        assert (plain["cbwr"], plain["cbwr_strict"]) == ("OFF", False)
        assert (strict["cbwr"], strict["cbwr_strict"]) == ("AVX2", True)
    else:
        # MKL honours a requested branch only on Intel CPUs: on an AMD EPYC (AVX2) it reports
        # AUTO for MKL_CBWR=AVX2,STRICT. What holds everywhere: both modes read back as
        # branches MKL names, and the strict request is AVX2 or MKL's own AUTO.
        known = set(provenance.MKL_CBWR_BRANCHES.values())
        assert plain["cbwr"] in known and strict["cbwr"] in known
        assert strict["cbwr"] in ("AVX2", "AUTO")


def test_threads_come_from_the_config():
    assert resolve_threads(smoke_cfg("torch_threads=3")) == 3
    assert resolve_threads(smoke_cfg("torch_threads=0")) == provenance.usable_cpus()
    n = provenance.usable_cpus()
    assert resolve_threads(smoke_cfg("torch_threads=0", "env.async_step=true")) == max(1, n - 1)


def test_signature_diff():
    a = {"cpu.model_name": "A", "libraries.torch": "2.13.0", "mkl.cbwr": None}
    b = {"cpu.model_name": "B", "libraries.torch": "2.13.0", "mkl.cbwr": "OFF"}
    assert signature.signature_diff(a, b) == (["cpu.model_name: A != B"], ["mkl.cbwr"])
    assert signature.signature_diff(a, a) == ([], ["mkl.cbwr"])


def test_code_version_names_the_commit_and_whether_the_code_differs(tmp_path, tmp_path_factory):
    import subprocess

    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(tmp_path), *args], capture_output=True, text=True,
                              check=True).stdout.strip()

    (tmp_path / "erci").mkdir()
    (tmp_path / "erci" / "a.py").write_text("x = 1\n")
    git("init", "-q")
    git("-c", "user.email=t@t", "-c", "user.name=t", "add", "erci")
    git("-c", "user.email=t@t", "-c", "user.name=t", "commit", "-q", "-m", "c")
    head = git("rev-parse", "HEAD")
    version = provenance.package_version()  # the installed erci's, pyproject.toml's version
    assert version == tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["version"]
    assert provenance.code_version(tmp_path) == {"commit": head, "dirty": False, "version": version}
    (tmp_path / "results.csv").write_text("not code\n")
    assert provenance.code_version(tmp_path)["dirty"] is False
    (tmp_path / "erci" / "new.py").write_text("y = 1\n")  # untracked code counts
    assert provenance.code_version(tmp_path)["dirty"] is True
    (tmp_path / "erci" / "new.py").unlink()
    (tmp_path / "erci" / "a.py").write_text("x = 2\n")
    assert provenance.code_version(tmp_path) == {"commit": head, "dirty": True, "version": version}
    inner = tmp_path / "vendored"  # a tree inside another repository is not that repository's commit
    inner.mkdir()
    assert provenance.code_version(inner)["commit"] is None
    snapshot = tmp_path_factory.mktemp("snapshot")  # an exported tree: no git repository above it
    assert provenance.code_version(snapshot) == {"commit": None, "dirty": None, "version": version}


def test_code_version_finds_the_checkout_the_package_was_imported_from():
    """Without a root: the checkout holding the imported erci package (its commit), so
    every run records its commit wherever provenance.py sits inside the package."""
    import erci

    checkout = Path(erci.__file__).resolve().parents[1]
    head = subprocess.run(["git", "-C", str(checkout), "rev-parse", "HEAD"], capture_output=True, text=True)
    if head.returncode != 0:
        pytest.skip(f"erci is not imported from a git checkout ({checkout})")
    assert provenance.code_version()["commit"] == head.stdout.strip()


def _strip_script():
    return load_script("scripts/strip_machine_paths.py")


def test_no_committed_run_names_a_machine_path():
    # every committed config.yaml records run_dir relative to its results root and no code root
    assert _strip_script().main([str(ROOT / "results" / "reference"), "--check"]) == 0


def test_machine_paths_are_stripped_and_nothing_else_changes(tmp_path):
    strip = _strip_script()
    cell = tmp_path / "ref" / "paper" / "reacher" / "td3-erci" / "seed_2"
    cell.mkdir(parents=True)
    text = ("config:\n  seed: 2\nrun_dir: /somewhere/raw/paper/reacher/td3-erci/seed_2\nepisodes: 1000\n"
            "provenance:\n  code:\n    commit: abc\n    dirty: false\n    root: /somewhere/tree\n  other:\n"
            "    root: kept\n")
    (cell / "config.yaml").write_text(text)
    assert strip.main([str(tmp_path / "ref"), "--check"]) == 1
    assert (cell / "config.yaml").read_text() == text  # --check changes nothing
    assert strip.main([str(tmp_path / "ref")]) == 0
    assert (cell / "config.yaml").read_text() == (
        "config:\n  seed: 2\nrun_dir: paper/reacher/td3-erci/seed_2\nepisodes: 1000\n"
        "provenance:\n  code:\n    commit: abc\n    dirty: false\n  other:\n    root: kept\n")
    assert strip.main([str(tmp_path / "ref"), "--check"]) == 0
    # a run_dir that is not the file's own cell is refused, naming the file
    (cell / "config.yaml").write_text("run_dir: /x/paper/reacher/td3-erci/seed_3\n")
    with pytest.raises(SystemExit, match="seed_2/config.yaml: run_dir .*seed_3 is not this file's cell"):
        strip.main([str(tmp_path / "ref")])
