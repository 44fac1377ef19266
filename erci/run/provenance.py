"""What decides a run's floating-point results beyond the library versions: the processor,
the code paths its libraries pick on it, thread counts and the project's fast paths.

Two runs of one config are bit-identical only when everything here matches (same CPU
type, same library build, same thread counts; docs/reproducibility.md). ``collect`` is
what ``erci.train`` writes into each run's ``config.yaml`` under ``provenance``;
``erci.run.signature.build_signature`` picks the entries whose difference explains a float-level divergence,
for :mod:`erci.analysis.compare`.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import platform
import re
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import torch

import erci

# /proc/cpuinfo flags that select different kernels in MKL, oneDNN, ATen or LLVM (numba).
ISA_FLAGS = ("sse4_2", "avx", "avx2", "fma", "f16c", "avx512f", "avx512dq", "avx512bw", "avx512vl",
             "avx512_vnni", "avx512_bf16", "avx512_fp16", "avx_vnni", "amx_tile", "amx_bf16", "amx_int8")
# Environment variables that change thread counts or code paths of torch/MKL/OpenMP/numba.
ENV_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS",
            "OMP_DYNAMIC", "MKL_DYNAMIC", "MKL_CBWR", "MKL_ENABLE_INSTRUCTIONS", "ATEN_CPU_CAPABILITY",
            "DNNL_MAX_CPU_ISA", "ONEDNN_MAX_CPU_ISA", "NUMBA_CPU_NAME", "NUMBA_DISABLE_JIT", "KMP_AFFINITY",
            "GOMP_CPU_AFFINITY", "OMP_PROC_BIND")
# MKL's conditional-numerical-reproducibility codes (mkl_cbwr.h): which code branch its
# kernels take. OFF = MKL picks per call; AUTO = the best branch for this CPU, fixed.
MKL_CBWR_BRANCHES = {1: "OFF", 2: "AUTO", 3: "COMPATIBLE", 4: "SSE2", 6: "SSSE3", 7: "SSE4_1",
                     8: "SSE4_2", 9: "AVX", 10: "AVX2", 11: "AVX512_MIC", 12: "AVX512",
                     13: "AVX512_MIC_E1", 14: "AVX512_E1"}
MKL_CBWR_STRICT = 0x10000


def _cpuinfo(path: Path = Path("/proc/cpuinfo")) -> dict[str, str]:
    """The first processor's fields of /proc/cpuinfo ({} where there is none, e.g. macOS)."""
    out: dict[str, str] = {}
    with contextlib.suppress(OSError):
        for line in path.read_text().splitlines():
            if not line.strip():
                if out:
                    break
                continue
            key, _, value = line.partition(":")
            out.setdefault(key.strip(), value.strip())
    return out


def usable_cpus() -> int:
    """CPUs this process may run on (its affinity mask: taskset, cgroups, SLURM)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def openmp_runtimes() -> list[ctypes.CDLL]:
    """The OpenMP runtimes loaded in this process (torch's libgomp and any other, found by
    threadpoolctl), opened for calling."""
    libs: list[ctypes.CDLL] = []
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return libs
    for pool in threadpool_info():
        if pool.get("user_api") == "openmp":
            with contextlib.suppress(OSError):
                libs.append(ctypes.CDLL(pool["filepath"]))
    return libs


def omp_dynamic() -> list[bool]:
    """Whether each loaded OpenMP runtime may shrink its thread teams (``omp_get_dynamic``)."""
    out = []
    for lib in openmp_runtimes():
        with contextlib.suppress(AttributeError):
            out.append(bool(lib.omp_get_dynamic()))
    return out


def _torch_cpu_lib() -> ctypes.CDLL | None:
    path = Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"
    try:
        return ctypes.CDLL(str(path))
    except OSError:
        return None


def mkl_state() -> dict[str, Any]:
    """MKL as torch links it: version, CNR (``MKL_CBWR``) mode, the branch AUTO resolves to
    on this CPU, dynamic threading. Read through MKL's exported service functions; entries
    are None where this torch build has no MKL (ARM, macOS)."""
    out: dict[str, Any] = {"version": None, "cbwr": None, "cbwr_strict": None, "auto_branch": None,
                           "dynamic": None}
    lib = _torch_cpu_lib()
    if lib is None or not torch.backends.mkl.is_available():
        return out
    with contextlib.suppress(AttributeError):
        buf = ctypes.create_string_buffer(256)
        lib.MKL_Get_Version_String(buf, ctypes.c_int(len(buf)))
        out["version"] = buf.value.decode(errors="replace").strip()
    with contextlib.suppress(AttributeError):
        mode = int(lib.mkl_serv_cbwr_get(ctypes.c_int(-1)))  # MKL_CBWR_ALL
        branch = mode & ~MKL_CBWR_STRICT
        out["cbwr"] = MKL_CBWR_BRANCHES.get(branch, f"branch {branch}")
        out["cbwr_strict"] = bool(mode & MKL_CBWR_STRICT)
    with contextlib.suppress(AttributeError):
        auto = int(lib.mkl_serv_cbwr_get_auto_branch())
        out["auto_branch"] = MKL_CBWR_BRANCHES.get(auto, f"branch {auto}")
    with contextlib.suppress(AttributeError):
        out["dynamic"] = bool(lib.mkl_serv_get_dynamic())
    return out


def _build_line(pattern: str) -> str | None:
    m = re.search(pattern, torch.__config__.show())
    return m.group(1).strip() if m else None


def _threadpools() -> list[dict[str, Any]]:
    """Every BLAS/OpenMP thread pool loaded in this process (threadpoolctl, which
    scikit-learn brings), with its library, version and thread count."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return []
    keys = ("user_api", "internal_api", "prefix", "version", "num_threads", "threading_layer", "architecture")
    pools = [{k: p.get(k) for k in keys} for p in threadpool_info()]
    return sorted(pools, key=lambda p: str(p["prefix"]))


def _numba() -> dict[str, Any]:
    out: dict[str, Any] = {"version": None, "target": None, "threading_layer": None}
    with contextlib.suppress(ImportError):
        import llvmlite.binding as ll
        import numba

        out["version"] = numba.__version__
        # numba compiles (and caches) its kernels for this CPU name
        out["target"] = os.environ.get("NUMBA_CPU_NAME") or ll.get_host_cpu_name()
        out["threading_layer"] = str(numba.config.THREADING_LAYER)
    return out


def fast_paths(cfg: Any) -> dict[str, Any]:
    """The project's switches that pick a different (faster) implementation of the same
    computation; each is tested to give the same results, but a reader comparing runs
    across versions needs to know which ran."""
    if cfg is None:
        return {}
    return {"algo.fused_adam": bool(cfg.algo.fused_adam),  # LeanAdam over torch._fused_adam_
            "algo.batched_critics": bool(cfg.algo.batched_critics),
            "algo.manual_backward": bool(cfg.algo.manual_backward),
            "env.async_step": bool(cfg.env.async_step), "env.fast": bool(cfg.env.fast),
            "causal.dtw_impl": str(cfg.causal.dtw_impl), "causal.ticc_admm": str(cfg.causal.ticc_admm),
            "replay.sum_tree": "numba"}


# What decides a run's results in the project's own tree (results/ and docs are not code).
CODE_PATHS = ("erci", "conf", "hydra_plugins", "pyproject.toml", "requirements.lock")


def package_version() -> str | None:
    """The installed erci distribution's version (pyproject.toml's), None when erci runs from
    a tree that was never installed."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("erci")
    except PackageNotFoundError:
        return None


def code_version(root: Path | None = None) -> dict[str, Any]:
    """The installed package's version, the project's git commit and whether its code
    differs from it (``dirty``: a tracked
    code file changed or an untracked one not ignored), for the source tree this process
    imported ``erci`` from; ``None`` for both when that tree is not the top of a git
    checkout (an exported snapshot, a wheel, a copy inside another repository) or without
    git. A resumed run records the commit of its last start. The tree's path is not
    recorded: a committed run must not name the machine directory it ran in."""
    # the checkout holding the erci package (erci/__init__.py's grandparent), wherever this
    # module sits inside the package
    root = (root or Path(erci.__file__).resolve().parents[1]).resolve()
    out: dict[str, Any] = {"commit": None, "dirty": None, "version": package_version()}

    def git(*args: str) -> str:
        # --no-optional-locks: never take the index lock a developer's git command may need
        return subprocess.run(["git", "--no-optional-locks", "-C", str(root), *args], capture_output=True,
                              text=True, check=True, timeout=10).stdout.strip()

    try:
        if Path(git("rev-parse", "--show-toplevel")).resolve() != root:
            return out
        out["commit"] = git("rev-parse", "HEAD")
        out["dirty"] = bool(git("status", "--porcelain", "--", *CODE_PATHS))
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def collect(cfg: Any = None, device: torch.device | None = None) -> dict[str, Any]:
    """Everything (beyond ``versions``) that decides this process's float results, as plain
    YAML-able values. Call it after the run's thread count is set."""
    info = _cpuinfo()
    flags = set(info.get("flags", "").split())
    mkl = mkl_state()
    nb = _numba()
    pools = _threadpools()
    blas = next((p for p in pools if p["user_api"] == "blas" and "openblas" in str(p["prefix"])), None)
    dev = device or torch.device("cpu")
    out: dict[str, Any] = {
        "cpu": {"model_name": info.get("model name") or platform.processor() or platform.machine(),
                "vendor": info.get("vendor_id"), "family": info.get("cpu family"), "model": info.get("model"),
                "stepping": info.get("stepping"), "machine": platform.machine(),
                "logical_cpus": os.cpu_count(), "usable_cpus": usable_cpus(),
                "isa_flags": [f for f in ISA_FLAGS if f in flags],
                "torch_capability": torch.backends.cpu.get_cpu_capability(),
                "mkl_auto_branch": mkl["auto_branch"], "numba_target": nb["target"]},
        "libraries": {"torch": str(torch.__version__), "torch_git": torch.version.git_version,
                      "mkl": mkl["version"] or _build_line(r"Math Kernel Library Version ([^\n]+)"),
                      "mkldnn": _build_line(r"MKL-DNN (v[\d.]+)"),
                      "openmp": _build_line(r"OpenMP (\d+)"),
                      "parallel_backend": _parallel_backend(),
                      "numpy": np.__version__,
                      "numpy_blas": f"{blas['prefix']} {blas['version']} ({blas['architecture']})" if blas else None,
                      "numba": nb["version"]},
        "mkl": {"cbwr": mkl["cbwr"], "cbwr_strict": mkl["cbwr_strict"], "dynamic": mkl["dynamic"]},
        "threads": {"torch": torch.get_num_threads(), "torch_interop": torch.get_num_interop_threads(),
                    "omp_dynamic": omp_dynamic(), "numba_layer": nb["threading_layer"], "pools": pools},
        "env": {k: os.environ[k] for k in ENV_VARS if k in os.environ},
        "device": _device(dev),
        "fast_paths": fast_paths(cfg),
        "code": code_version(),
    }
    return out


def _parallel_backend() -> str | None:
    m = re.search(r"ATen parallel backend: ([^\n]+)", torch.__config__.parallel_info())
    return m.group(1).strip() if m else None


def _device(dev: torch.device) -> dict[str, Any]:
    out: dict[str, Any] = {"type": dev.type, "float32_matmul_precision": torch.get_float32_matmul_precision(),
                           "deterministic_algorithms": torch.are_deterministic_algorithms_enabled()}
    if dev.type == "cuda" and torch.cuda.is_available():
        out.update({"name": torch.cuda.get_device_name(dev), "cuda": torch.version.cuda,
                    "cudnn": torch.backends.cudnn.version(),
                    "cuda_matmul_tf32": torch.backends.cuda.matmul.allow_tf32,
                    "cudnn_tf32": torch.backends.cudnn.allow_tf32})
    return out
