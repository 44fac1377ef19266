"""A run's build signature: the entries of its recorded provenance that decide float results.

Two runs can be expected to agree bit for bit only where their signatures match (same CPU
code paths, library builds, thread count, device); ``erci.analysis.compare`` says so beside
every comparison. Torch-free: it reads what ``erci.run.provenance.collect`` recorded.
"""

from __future__ import annotations

from typing import Any

# The entries of ``collect``'s output that decide float results (dotted paths), compared by
# ``build_signature``; the rest (env vars, thread pools of other libraries) is context.
SIGNATURE_KEYS = ("cpu.model_name", "cpu.torch_capability", "cpu.mkl_auto_branch", "cpu.numba_target",
                  "libraries.torch", "libraries.torch_git", "libraries.mkl", "libraries.mkldnn",
                  "libraries.numpy", "libraries.numpy_blas", "libraries.numba", "mkl.cbwr",
                  "threads.torch", "device.type")


def _get(d: dict[str, Any], dotted: str) -> Any:
    for part in dotted.split("."):
        if not isinstance(d, dict) or part not in d:
            return None
        d = d[part]
    return d


def build_signature(prov: dict[str, Any] | None, versions: dict[str, Any] | None = None) -> dict[str, Any]:
    """The entries of a run's recorded provenance (and ``versions``) that decide float
    results, flat by dotted key; missing entries are None (old runs record no provenance)."""
    sig = {k: _get(prov or {}, k) for k in SIGNATURE_KEYS}
    for k, v in (versions or {}).items():
        if k != "env_id":
            sig[f"versions.{k}"] = v
    return sig


def signature_diff(a: dict[str, Any], b: dict[str, Any]) -> tuple[list[str], list[str]]:
    """(keys recorded on both sides that differ as 'key: a != b', keys a side lacks)."""
    differ, unknown = [], []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k), b.get(k)
        if va is None or vb is None:
            unknown.append(k)
        elif va != vb:
            differ.append(f"{k}: {va} != {vb}")
    return differ, unknown
